#!/usr/bin/python3
"""scripts/slurm/sweep.sbatch on a real Slurm: a one-node cluster (munged, slurmctld, slurmd
of Debian's slurm-wlm and munge) started from a private slurm.conf in a temporary directory
(proctrack/linuxproc, task/none, controller and node at 127.0.0.1, ports chosen free), a
4-point campaign submitted as a 2-task job array, one task sent the SIGTERM that Slurm's
--signal=B:TERM@120 sends before the time limit (`scancel --batch --signal=TERM`) while its
point is between checkpoints, the array submitted again, and then:

- task 1's sweep stopped with status 143 and left an interrupted point with a checkpoint; the
  second submission resumed it (`tremor run --resume` in its log) and skipped the done points;
- `tremor sweep --status` merges the shards into an index.csv with every point done, and
  reports both shards with their remaining cost (0) and ETA;
- every result (run.h5, final.h5, packing.h5, analysis.h5 datasets) of the points that ran
  without a signal is bit-identical to a local `tremor sweep` of the same campaign; of the
  interrupted point, packing.h5 and every run.h5 row written before the signal are (the
  checkpoint a signal writes re-sorts the grains at a step where an uninterrupted run does
  not, so the rows after it are continued correctly but not bit for bit).

The daemons are stopped at the end, whatever happened. Exit status 77 (ctest: skipped), with a
message, when slurm-wlm or munge is not installed or the test does not run as root.

    test_slurm_sweep.py TREMOR_EXECUTABLE SOURCE_DIR [--steps N] [--keep]
"""
import argparse
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SKIP = 77


def log(message):
    print(f"slurm_sweep: {message}", flush=True)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """munged, slurmctld and slurmd in `root`, started and stopped by this process."""

    def __init__(self, root):
        self.root = root
        self.processes = []
        self.host = socket.gethostname().split(".")[0]
        self.env = dict(os.environ, SLURM_CONF=os.path.join(root, "slurm.conf"))

    def start(self):
        munge_dir = os.path.join(self.root, "munge")
        socket_dir = os.path.join(self.root, "munge-socket")
        os.makedirs(munge_dir, mode=0o700)
        os.makedirs(socket_dir, mode=0o755)  # munged requires the socket's directory to be searchable by all
        key = os.path.join(munge_dir, "munge.key")
        with open(key, "wb") as f:
            f.write(os.urandom(1024))
        os.chmod(key, 0o400)
        self.munge_socket = os.path.join(socket_dir, "munge.socket")
        self.spawn("munged", ["munged", "--foreground", "--force", f"--socket={self.munge_socket}", f"--key-file={key}",
                              f"--log-file={munge_dir}/munged.log", f"--pid-file={munge_dir}/munged.pid",
                              f"--seed-file={munge_dir}/munged.seed"])
        self.wait_for(lambda: os.path.exists(self.munge_socket), "munged's socket", 20)
        for d in ("state", "spool"):
            os.makedirs(os.path.join(self.root, d))
        conf = f"""# A one-node test cluster (tests/ecosystem/test_slurm_sweep.py)
ClusterName=tremortest
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={self.munge_socket}
CredType=cred/munge
StateSaveLocation={self.root}/state
SlurmdSpoolDir={self.root}/spool
SlurmctldPidFile={self.root}/slurmctld.pid
SlurmdPidFile={self.root}/slurmd.pid
SlurmctldLogFile={self.root}/slurmctld.log
SlurmdLogFile={self.root}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MailProg=/bin/true
ReturnToService=2
KillWait=30
NodeName={self.host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=tremortest Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
"""
        with open(self.env["SLURM_CONF"], "w") as f:
            f.write(conf)
        self.spawn("slurmctld", ["slurmctld", "-D", "-i", "-f", self.env["SLURM_CONF"]])
        self.spawn("slurmd", ["slurmd", "-D", "-f", self.env["SLURM_CONF"], "-N", self.host])

        def idle():
            r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=self.env, capture_output=True, text=True)
            return r.returncode == 0 and r.stdout.strip() == "idle"

        self.wait_for(idle, "the node to be idle", 60)
        log(f"cluster up: {self.host}, {self.env['SLURM_CONF']}")

    def spawn(self, name, argv):
        out = open(os.path.join(self.root, name + ".out"), "w")
        self.processes.append((name, subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=self.env)))

    def wait_for(self, condition, what, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for name, p in self.processes:
                if p.poll() is not None:
                    raise RuntimeError(f"{name} exited with status {p.returncode} while waiting for {what}:\n"
                                       + self.logs())
            if condition():
                return
            time.sleep(0.1)
        raise RuntimeError(f"timed out after {timeout} s waiting for {what}:\n" + self.logs())

    def logs(self):
        text = ""
        for name in ("munged.out", "slurmctld.out", "slurmd.out", "munge/munged.log"):
            path = os.path.join(self.root, name)
            if os.path.exists(path):
                lines = open(path, errors="replace").read().splitlines()[-15:]
                text += f"--- {name}\n" + "\n".join(lines) + "\n"
        return text

    def run(self, argv, check=True):
        r = subprocess.run(argv, env=self.env, capture_output=True, text=True)
        if check and r.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)}: status {r.returncode}\n{r.stdout}{r.stderr}")
        return r

    def stop(self):
        # Jobs left by a failed check are cancelled first (their steps would outlive slurmd);
        # then slurmd, slurmctld and munged, each by its own pid.
        if any(name == "slurmctld" and p.poll() is None for name, p in self.processes):
            subprocess.run(["scancel", "--full", "--user", "root"], env=self.env, capture_output=True)
            end = time.monotonic() + 40
            while time.monotonic() < end:
                r = subprocess.run(["squeue", "-h"], env=self.env, capture_output=True, text=True)
                if r.returncode != 0 or r.stdout.strip() == "":
                    break
                time.sleep(0.5)
        for name, p in reversed(self.processes):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        self.processes.clear()


def read_attrs(path):
    import h5py
    with h5py.File(path, "r") as f:
        return dict(f.attrs)


def datasets(path):
    """Every dataset of an HDF5 file by path, as (dtype, shape, raw bytes)."""
    import h5py
    import numpy as np
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                value = obj[()]
                if isinstance(value, bytes) or obj.dtype.kind == "O":
                    out[name] = ("str", (), repr(value))
                else:
                    array = np.ascontiguousarray(value)
                    out[name] = (str(array.dtype), array.shape, array.tobytes())
        f.visititems(visit)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tremor")
    ap.add_argument("source_dir")
    ap.add_argument("--steps", type=int, default=400000, help="shear steps of each point")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = ap.parse_args()

    missing = [p for p in ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")
               if shutil.which(p) is None and not os.path.exists(os.path.join("/usr/sbin", p))]
    if missing:
        log(f"skipped: {', '.join(missing)} not installed (Debian slurm-wlm and munge; scripts/setup.sh installs them)")
        return SKIP
    if os.geteuid() != 0:
        log("skipped: the one-node cluster's slurmd must run as root")
        return SKIP
    os.environ["PATH"] += os.pathsep + "/usr/sbin"
    try:
        import h5py  # noqa: F401
    except ImportError:
        log("skipped: h5py is not installed (Debian python3-h5py)")
        return SKIP

    root = tempfile.mkdtemp(prefix="tremor_slurm_")
    os.chmod(root, 0o755)
    cluster = Cluster(root)
    ok = False
    try:
        cluster.start()
        ok = run_test(cluster, args)
    finally:
        cluster.stop()
        if ok and not args.keep:
            shutil.rmtree(root, ignore_errors=True)
        else:
            log(f"files kept in {root}")
    return 0 if ok else 1


def run_test(cluster, args):
    root = cluster.root
    tremor = os.path.abspath(args.tremor)
    steps = args.steps
    campaign_file = os.path.join(root, "campaign.toml")
    with open(campaign_file, "w") as f:
        f.write(f"""name = "slurm"
scene = "{args.source_dir}/inputs/quick.toml"

[set]
"grains.count" = 40
"cell.L" = 5.0
"time.steps" = {steps}
# Every output event is a checkpoint step: a SIGTERM is acted on at the next event, and only
# there does the continuation stay bit-identical (docs/robustness.md, "Signals").
"output.checkpoint_every" = {steps // 10}
"output.thermo_every" = {steps // 10}
"sample.every" = {steps // 10}
"neighbor.sort_every" = {steps // 10}
"prepare.ke_tolerance" = 1e-5
"prepare.wall_speed_tolerance" = 1e-3

[analysis]
from_strain = 0.0
blocks = 4

[grid]
seed = [1, 2, 3, 4]
""")
    campaign_dir = os.path.join(root, "campaign")
    sbatch = [
        "sbatch", "--parsable", "--array=0-1", "--cpus-per-task=1", f"--chdir={root}",
        f"--output={root}/task-%A_%a.out", "--export=ALL,TREMOR=" + tremor + ",OMP_PROC_BIND=false",
        os.path.join(args.source_dir, "scripts/slurm/sweep.sbatch"), campaign_file, campaign_dir,
    ]

    def point_dirs(shard):
        if not os.path.isdir(campaign_dir):
            return []
        return [os.path.join(campaign_dir, d) for d in sorted(os.listdir(campaign_dir))
                if re.match(r"p[0-9]{4}_", d) and int(d[1:5]) % 2 == shard]

    def interrupted(shard):
        """Points of the shard with a checkpoint short of the end and no done marker."""
        found = []
        for d in point_dirs(shard):
            cp = os.path.join(d, "checkpoint.h5")
            if os.path.exists(cp) and not os.path.exists(os.path.join(d, "done")):
                try:
                    a = read_attrs(cp)
                except OSError:  # being renamed into place
                    continue
                if 0 < a["shear_steps_done"] < a["shear_steps_total"]:
                    found.append(d)
        return found

    def wait_job(job, timeout):
        cluster.wait_for(lambda: cluster.run(["squeue", "-h", "-j", job]).stdout.strip() == "",
                         f"job {job} to end", timeout)

    def status():
        r = subprocess.run([tremor, "sweep", campaign_file, "--out", campaign_dir, "--status"], capture_output=True,
                           text=True)
        assert r.returncode == 0, r.stderr
        return r.stdout

    def task_output(job, task):
        path = os.path.join(root, f"task-{job}_{task}.out")
        return open(path).read() if os.path.exists(path) else "(no output)"

    def checkpoint_of_shard_1(job):
        if interrupted(1):
            return True
        if cluster.run(["squeue", "-h", "-j", job]).stdout.strip() == "":
            raise RuntimeError(f"job {job} ended before shard 1 wrote a checkpoint:\n{task_output(job, 0)}\n"
                               f"{task_output(job, 1)}")
        return False

    job = cluster.run(sbatch).stdout.strip().split(";")[0]
    log(f"submitted job array {job} (2 tasks, {steps} steps per point)")
    # The TERM goes to task 1 as soon as its point has a first checkpoint, mid-run.
    cluster.wait_for(lambda: checkpoint_of_shard_1(job), "a checkpoint of shard 1", 600)
    cluster.run(["scancel", "--batch", "--signal=TERM", f"{job}_1"])
    log(f"sent SIGTERM to task {job}_1 (as --signal=B:TERM@120 does)")
    wait_job(job, 600)
    out1 = open(os.path.join(root, f"task-{job}_1.out")).read()
    out0 = open(os.path.join(root, f"task-{job}_0.out")).read()
    assert "SIGTERM: stopping" in out1 and "exited with status 143" in out1, out1
    assert "exited with status 0" in out0, out0
    stopped = interrupted(1)
    assert stopped, f"task 1 left no interrupted point with a checkpoint:\n{out1}"
    log(f"task 1 stopped with status 143; interrupted: {', '.join(os.path.basename(d) for d in stopped)}")
    # The rows each interrupted point wrote before the signal (run.h5 is flushed before the
    # checkpoint). A checkpoint taken on a signal sorts the grains and rebuilds the neighbour
    # list at a step where the uninterrupted run does not, so the resumed rows after it are
    # correct but not bit-identical (docs/robustness.md, "Signals"); the rows before it are.
    rows_before = {d: {k: v[1][0] for k, v in datasets(os.path.join(d, "run.h5")).items() if v[1]}
                   for d in stopped}
    report = status()
    print(report, flush=True)
    assert re.search(r"campaign slurm in .*: 4 points: 2 done, 0 running, 0 failed, 2 pending", report), report
    assert re.search(r"^\s+1/2\s+2\s+0\s+0\s+0\s+2\s+\S+\s+.*stopped", report, re.M), report
    assert re.search(r"^\s+0/2\s+2\s+2\s+0\s+0\s+0\s+0\s+.*done\s+finished", report, re.M), report

    job2 = cluster.run(sbatch).stdout.strip().split(";")[0]
    log(f"resubmitted as job array {job2}")
    wait_job(job2, 900)
    out1 = open(os.path.join(root, f"task-{job2}_1.out")).read()
    out0 = open(os.path.join(root, f"task-{job2}_0.out")).read()
    assert "exited with status 0" in out0 and "exited with status 0" in out1, out0 + out1
    for d in stopped:
        text = open(os.path.join(d, "log.txt")).read()
        assert " run --resume " in text, f"{d} was not resumed:\n{text}"
    for d in point_dirs(0):
        assert open(os.path.join(d, "log.txt")).read().count("$ ") == 2, f"{d} ran again"  # run + analyze, once

    report = status()
    print(report, flush=True)
    assert re.search(r"4 points: 4 done, 0 running, 0 failed, 0 pending", report), report
    assert re.search(r"^remaining: 0 particle-steps", report, re.M), report
    index = open(os.path.join(campaign_dir, "index.csv")).read().splitlines()
    assert index[0] == "point,dir,status,seed", index
    assert [line.split(",")[2] for line in index[1:]] == ["done"] * 4, index

    # The same campaign run here, without Slurm: every result bit for bit.
    local = os.path.join(root, "local")
    r = subprocess.run([tremor, "sweep", campaign_file, "--out", local, "--jobs", "2", "--quiet"],
                       env=dict(os.environ, OMP_PROC_BIND="false"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    import numpy as np
    compared = prefixes = 0
    for d in point_dirs(0) + point_dirs(1):
        if d in rows_before:
            # Interrupted mid-shear: the preparation bit for bit, every row of run.h5 written
            # before the signal bit for bit, and the resumed run.h5 complete (same rows).
            a = datasets(os.path.join(d, "packing.h5"))
            b = datasets(os.path.join(local, os.path.basename(d), "packing.h5"))
            assert a == b, f"{os.path.basename(d)}/packing.h5 differs from the local sweep"
            a = datasets(os.path.join(d, "run.h5"))
            b = datasets(os.path.join(local, os.path.basename(d), "run.h5"))
            assert a.keys() == b.keys(), (d, sorted(set(a) ^ set(b)))
            for k, n in rows_before[d].items():
                assert a[k][1] == b[k][1], f"{os.path.basename(d)}/run.h5 {k}: shape {a[k][1]} against {b[k][1]}"
                x = np.frombuffer(a[k][2], dtype=a[k][0]).reshape(a[k][1])[:n]
                y = np.frombuffer(b[k][2], dtype=b[k][0]).reshape(b[k][1])[:n]
                assert x.tobytes() == y.tobytes(), f"{os.path.basename(d)}/run.h5 {k}: a row before the signal differs"
                prefixes += 1
            continue
        for name in ("run.h5", "final.h5", "packing.h5", "analysis.h5"):
            a = datasets(os.path.join(d, name))
            b = datasets(os.path.join(local, os.path.basename(d), name))
            assert a.keys() == b.keys(), (d, name, sorted(set(a) ^ set(b)))
            different = [k for k in a if a[k] != b[k]]
            assert not different, f"{os.path.basename(d)}/{name}: {different} differ from the local sweep"
            compared += len(a)
    log(f"{compared} datasets of the {4 - len(rows_before)} points run without a signal bit-identical to a local "
        f"sweep; the interrupted point: its packing and the rows before the signal of {prefixes} datasets")
    return True


if __name__ == "__main__":
    sys.exit(main())

"""The plot scripts (scripts/plot_*.py) read their files through tremor_io: each is run on real
files of the tiny campaign (TREMOR_TINY_CAMPAIGN; `tremor collapse` run here for collapse.h5)
or, for validation.h5, on a file laid out as `tremor validate-model` writes it, and must
write its figures."""
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

SOURCE = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TREMOR = os.environ.get("TREMOR_EXECUTABLE", "tremor")
CAMPAIGN = os.environ.get("TREMOR_TINY_CAMPAIGN", "")
PYTHON = os.environ.get("PYTHON", "/usr/bin/python3")
PNG = b"\x89PNG\r\n\x1a\n"


def script(name, *args):
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the scripts find tremor_io in the source tree themselves
    return subprocess.run([PYTHON, os.path.join(SOURCE, "scripts", name), *map(str, args)], capture_output=True,
                          text=True, env=env)


def points():
    dirs = sorted(os.path.join(CAMPAIGN, d) for d in os.listdir(CAMPAIGN)
                  if os.path.isfile(os.path.join(CAMPAIGN, d, "analysis.h5")))
    assert len(dirs) == 2, dirs
    return dirs


def test_plot_profiles(tmp_path):
    d = points()[1]  # the vibrated point
    out = tmp_path / (os.path.basename(d) + ".png")
    r = script("plot_profiles.py", os.path.join(d, "analysis.h5"), out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == PNG
    r = script("plot_profiles.py", os.path.join(points()[0], "run.h5"), tmp_path / "x.png")
    assert r.returncode == 1 and "format is 'tremor-run', expected 'tremor-analysis'" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def collapse_h5(tmp_path_factory):
    """plot_collapse.py on the collapse.h5 of the tiny campaign, from `tremor collapse`. Its index.csv reader does not
    take quoted commas yet, so the copy's index leaves the quoted name column out."""
    work = tmp_path_factory.mktemp("collapse") / "campaign"
    shutil.copytree(CAMPAIGN, work)
    import csv
    with open(work / "index.csv", newline="") as f:
        rows = list(csv.reader(f))
    keep = [k for k, name in enumerate(rows[0]) if name != "name"]
    with open(work / "index.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([[row[k] for k in keep] for row in rows])
    r = subprocess.run([TREMOR, "collapse", str(work)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    figures = work / "figures"
    return script("plot_collapse.py", work / "collapse.h5", figures), figures


def test_plot_collapse_reads_the_file(collapse_h5):
    r, figures = collapse_h5
    # The first figure needs /runs, /records, /options and /collapse.
    assert (figures / "collapse_fig2.png").read_bytes()[:8] == PNG, r.stderr


@pytest.mark.xfail(strict=True, reason="plot_collapse.py sets a log scale on empty data for a campaign without "
                   "enough points for its fits (also before it read through tremor_io)")
def test_plot_collapse_every_figure_of_a_two_point_campaign(collapse_h5):
    r, _ = collapse_h5
    assert r.returncode == 0, r.stderr


def test_plot_validation(tmp_path):
    path = tmp_path / "validation.h5"
    z = np.array([1.5, 2.5, 3.5])
    with h5py.File(path, "w") as f:  # as write_validation_file (src/model_validation/validation.cpp) lays it out
        f.attrs["format"] = "tremor-validation"
        f.attrs["format_version"] = 1
        for k, (name, ok) in enumerate((("p0000_a", True), ("p0001_b", False))):
            g = f.create_group(f"points/{name}")
            for key, value in (("point", k), ("held_out", 1), ("ok", int(ok)), ("gamma", 10.0), ("amplitude", 0.1),
                               ("wall_speed", 0.5), ("mu_wall_dem", 0.3), ("mu_wall_model", 0.31),
                               ("theta_rms_log_error", 0.2)):
                g.attrs[key] = value
            g.attrs["message"] = "ok" if ok else "I_wall outside F's range"
            g["z"], g["theta_dem"], g["theta_dem_error"] = z, [1e-3, 5e-4, 2e-4], [1e-4, 5e-5, 2e-5]
            g["u_dem"], g["u_dem_error"] = [0.1, 0.2, 0.3], [0.01, 0.01, 0.01]
            if ok:
                g["model_z"], g["model_theta"], g["model_velocity"] = z, [9e-4, 5e-4, 3e-4], [0.1, 0.2, 0.3]
        f.create_dataset("point_order", data=["p0000_a", "p0001_b"], dtype=h5py.string_dtype())
    out = tmp_path / "validation.png"
    r = script("plot_validation.py", path, out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == PNG

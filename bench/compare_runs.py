#!/usr/bin/python3
"""Two runs of one scene against each other: the shear phase's mean mu_wall = -F_x/F_z of the
top wall, with the standard error of 10 block means, the free grains' mean kinetic energy and
the top wall's height, and the difference of the mu_wall means in standard errors. For a change
that alters the order of floating-point operations: the two runs separate (the flow is chaotic)
but must agree in their statistics (docs/performance.md, "Throughput against N").

    bench/compare_runs.py RUN_A RUN_B [--blocks 10] [--out RESULT.json]
"""
import argparse
import json
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "python"))
import tremor_io  # noqa: E402


def summary(run_dir, blocks):
    th = tremor_io.load_run(run_dir).thermo
    shear = np.asarray(th["phase"]) == 1
    if shear.sum() < 2 * blocks:
        sys.exit(f"compare_runs.py: {run_dir}: {int(shear.sum())} shear-phase thermo rows, "
                 f"fewer than 2 per block ({blocks} blocks)")
    f = np.asarray(th["force_top"])[shear]
    mu = -f[:, 0] / f[:, 2]
    means = np.array([b.mean() for b in np.array_split(mu, blocks)])
    return dict(run=str(run_dir), rows=int(shear.sum()), mu_wall=float(mu.mean()),
                mu_wall_error=float(means.std(ddof=1) / np.sqrt(blocks)),
                ke_translational=float(np.asarray(th["ke_translational"])[shear].mean()),
                z_top=float(np.asarray(th["z_top"])[shear].mean()))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", help="run directory A (the reference)")
    ap.add_argument("b", help="run directory B")
    ap.add_argument("--blocks", type=int, default=10, help="block means for the errors (default %(default)s)")
    ap.add_argument("--out", help="write the result as JSON here")
    args = ap.parse_args()
    a, b = summary(args.a, args.blocks), summary(args.b, args.blocks)
    d = b["mu_wall"] - a["mu_wall"]
    se = float(np.hypot(a["mu_wall_error"], b["mu_wall_error"]))
    out = dict(a=a, b=b, mu_wall_difference=d, mu_wall_difference_in_errors=d / se if se > 0 else float("nan"),
               ke_relative_difference=b["ke_translational"] / a["ke_translational"] - 1)
    text = json.dumps(out, indent=1)
    if args.out:
        pathlib.Path(args.out).write_text(text + "\n")
    print(f"mu_wall {a['mu_wall']:.4f} +- {a['mu_wall_error']:.4f} (A) against {b['mu_wall']:.4f} +- "
          f"{b['mu_wall_error']:.4f} (B): {d:+.4f}, {out['mu_wall_difference_in_errors']:+.2f} errors; "
          f"KE {100 * out['ke_relative_difference']:+.2f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())

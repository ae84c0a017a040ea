#!/usr/bin/env python3
"""Where a run's steady state starts: mu_wall, the wall gap and Theta in a few layers, in bins
of strain, from run.h5's layer samples (/samples; read through python/tremor_io).

    scripts/steady_window.py RUN_DIR [RUN_DIR ...] [--bin 0.25] [--layers 1,3,5,8]

mu_wall = -<F_x>/<F_z> of the top wall and Theta = <T_yy>/p (the imposed p) are averaged over
the samples of each bin. A run is steady from the strain where these stop drifting; that is
the --from-strain to give `tremor analyze` (or `[analysis] from_strain` of a campaign).
"""
import argparse
import os
import sys

import numpy as np


from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--bin", type=float, default=0.25, help="strain per bin (default 0.25)")
    parser.add_argument("--layers", default="1,3,5,8", help="layer centres z [d] to show (default 1,3,5,8)")
    args = parser.parse_args()
    wanted = [float(v) for v in args.layers.split(",")]
    tremor_io = import_tremor_io()
    for run in args.runs:
        r = tremor_io.load_run(run)
        pressure = float(r.parameters["drive"]["pressure"])
        o = r.samples
        strain = np.asarray(o["strain"])
        force = np.asarray(o["walls/force_top"])
        gap = np.asarray(o["walls/z_top"]) - np.asarray(o["walls/z_bottom"])
        T = np.asarray(o["layers/temperature"].component("yy"))
        z = np.asarray(o["layers/z"])
        columns = [int(np.argmin(np.abs(z - w))) for w in wanted]
        print(f"{run}: p = {pressure:g}, {len(strain)} samples to strain {strain.max():.3f}")
        print(f"{'strain':>13} {'mu_wall':>8} {'gap':>7} " + " ".join(f"{f'Theta z={z[k]:g}':>12}" for k in columns))
        edges = np.arange(0.0, strain.max() + args.bin, args.bin)
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = (strain >= lo) & (strain < hi)
            if not m.any():
                continue
            mu = -force[m, 0].mean() / force[m, 2].mean()
            theta = T[m].mean(axis=0) / pressure
            print(f"{lo:6.2f}-{hi:<6.2f} {mu:>8.3f} {gap[m].mean():>7.3f} " +
                  " ".join(f"{theta[k]:>12.3e}" for k in columns))


if __name__ == "__main__":
    main()

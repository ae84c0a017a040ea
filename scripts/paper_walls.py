#!/usr/bin/env python3
"""The vibrating wall's temperature in every vibrated run of a campaign, three ways.

    scripts/paper_walls.py CAMPAIGN_DIR [--json OUT.json]

For each finished vibrated point (index.csv, status done) it reads analysis.h5 and gives
  - Theta0 and z0 of `tremor analyze`'s fit Theta = Theta0 exp(-z/z0) over the bulk layers
    (an extrapolation to the wall surface z = 0);
  - Theta measured in the layer next to the wall (the first occupied layer inside the gap,
    centred at z = 0 for the layers of the paper scene) and in the next one;
  - the same fit over other ranges of layer centres (z in [1, 3], [2, 5], [2, 8], [3, 8] d),
    weighted by the block errors like `tremor analyze`, to show how much Theta0 and z0 depend
    on the range; and T0 = Theta0 p / rho next to the paper's reference (A 2 pi f)^2.
Prints a table; --json writes every number (docs/validation.md quotes them).
"""
import argparse
import json
import math
import os
import sys

import h5py
import numpy as np

RANGES = [(1.0, 3.0), (2.0, 5.0), (2.0, 8.0), (3.0, 8.0)]


from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


def exponential_fit(z, theta, error):
    """Weighted line through ln Theta = ln Theta0 - z / z0; None with fewer than 3 layers."""
    ok = (theta > 0) & np.isfinite(theta) & (error > 0)
    if ok.sum() < 3:
        return None
    z, y, s = z[ok], np.log(theta[ok]), error[ok] / theta[ok]
    w = 1.0 / s**2
    A = np.vstack([np.ones_like(z), z]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    a, b = cov @ (A.T @ (w * y))
    return {"Theta0": math.exp(a), "z0": -1.0 / b, "layers": int(ok.sum())}


def point_walls(path):
    with h5py.File(os.path.join(path, "analysis.h5"), "r") as f:
        g = f["global"].attrs
        gamma, amplitude, frequency = float(g["vibration_gamma"]), float(g["amplitude"]), float(g["frequency"])
        if not (gamma > 0 and amplitude > 0 and frequency > 0):
            return None
        p = f["profiles"]
        z, theta, error, count = p["z"][()], p["Theta"][()], p["Theta_error"][()], p["count"][()]
        bulk = p["bulk"][()] > 0
        gap = float(g["gap"])
        fe = f["fits/exponential"].attrs
        out = {
            "gamma": gamma, "amplitude": amplitude, "pressure": float(g["pressure"]),
            "mu_wall": float(g["mu_wall"]),
            "T0_reference": (2 * math.pi * frequency * amplitude) ** 2,
            "fit_ok": bool(fe["ok"]), "Theta0_fit": float(fe["Theta0"]), "z0_fit": float(fe["z0"]),
            "bulk_z": [float(v) for v in z[bulk]],
        }
    inside = np.where((z >= -1e-9) & (z <= gap + 1e-9) & (count > 0))[0]
    if len(inside) >= 2:
        k0, k1 = inside[0], inside[1]
        out["wall_layer_z"], out["Theta_wall_layer"] = float(z[k0]), float(theta[k0])
        out["next_layer_z"], out["Theta_next_layer"] = float(z[k1]), float(theta[k1])
    for lo, hi in RANGES:
        sel = (z >= lo - 1e-9) & (z <= hi + 1e-9) & (z <= gap - 0.5 + 1e-9)
        fit = exponential_fit(z[sel], theta[sel], error[sel])
        out[f"fit_{lo:g}_{hi:g}"] = fit
    out["T0_fit"] = out["Theta0_fit"] * out["pressure"]
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("campaign")
    parser.add_argument("--json")
    args = parser.parse_args()
    tremor_io = import_tremor_io()
    try:
        campaign = tremor_io.load_campaign(args.campaign)  # index.csv, RFC 4180 (quoted names)
    except (OSError, tremor_io.TremorFileError) as e:
        sys.exit(f"paper_walls.py: {e}")
    rows = []
    for point in campaign.done:
        w = point_walls(point.dir)
        if w is not None:
            rows.append({"point": str(point.index), "dir": os.path.relpath(point.dir, campaign.dir), **w})
    head = f"{'point':<36} {'Gamma':>6} {'A~':>6} {'p~':>7} {'Theta0 fit':>10} {'z0':>5} {'wall layer':>10} {'next':>9}"
    for lo, hi in RANGES:
        head += f" {f'Th0,z0 [{lo:g},{hi:g}]':>16}"
    print(head)
    for r in rows:
        line = (f"{r['dir'][:36]:<36} {r['gamma']:>6.3g} {r['amplitude']:>6.3g} {r['pressure']:>7.0e} "
                f"{r['Theta0_fit']:>10.3e} {r['z0_fit']:>5.2f} {r.get('Theta_wall_layer', float('nan')):>10.3e} "
                f"{r.get('Theta_next_layer', float('nan')):>9.2e}")
        for lo, hi in RANGES:
            fit = r[f"fit_{lo:g}_{hi:g}"]
            line += f" {fit['Theta0']:>9.2e},{fit['z0']:>5.2f}" if fit else f" {'-':>16}"
        print(line)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"campaign": args.campaign, "ranges": RANGES, "points": rows}, f, indent=1)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

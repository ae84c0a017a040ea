#!/usr/bin/python3
"""Model against DEM: Theta(z) and u_x(z) of every point of a validation.h5.

    scripts/plot_validation.py VALIDATION.h5 [OUT.png]

validation.h5 is written by `tremor validate-model --out DIR` (or --plot). One row of two
panels per point (at most 12 rows): Theta(z) on a log scale and u_x(z)/v, DEM layers
with their block errors as symbols, the closure as a line. Exit status 3 when numpy,
h5py or matplotlib is missing (so the caller can print a note), 2 for bad arguments.
"""
import os
import sys

def import_tremor_io():
    """tremor_io: the copy shipped with this script (the source tree's python/, or
    share/tremor/python of an installed Tremor), else an installed package."""
    here = os.path.dirname(os.path.abspath(__file__))
    for candidate in (os.path.join(here, "..", "python"), os.path.join(here, "python")):
        if os.path.isfile(os.path.join(candidate, "tremor_io", "__init__.py")):
            sys.path.insert(0, os.path.abspath(candidate))
            break
    import tremor_io
    return tremor_io


try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np  # noqa: F401
    tremor_io = import_tremor_io()
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"plot_validation.py: {e}", file=sys.stderr)
    sys.exit(3)

MAX_ROWS = 12


def attr(group, name, default=float("nan")):
    return group.attrs.get(name, default)


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    path = argv[1]
    out = argv[2] if len(argv) == 3 else path.rsplit(".", 1)[0] + ".png"
    try:
        validation = tremor_io.load_validation(path)
    except (OSError, tremor_io.TremorFileError) as e:
        print(f"plot_validation.py: {e}", file=sys.stderr)
        return 2
    with validation as f:
        order = list(f["point_order"])
        shown = order[:MAX_ROWS]
        fig, axes = plt.subplots(len(shown), 2, figsize=(9, 2.6 * max(1, len(shown))), squeeze=False)
        for row, name in enumerate(shown):
            g = f["points"][name]
            z = g["z"][()]
            ax_t, ax_u = axes[row]
            theta, theta_e = g["theta_dem"][()], g["theta_dem_error"][()]
            ax_t.errorbar(z, theta, yerr=theta_e, fmt="o", ms=4, label="DEM")
            v = attr(g, "wall_speed")
            ax_u.errorbar(z, g["u_dem"][()] / v, yerr=g["u_dem_error"][()] / v, fmt="o", ms=4, label="DEM")
            title = (f"{name}: Gamma {attr(g, 'gamma'):.3g}, A {attr(g, 'amplitude'):.3g}"
                     f"{' (held out)' if attr(g, 'held_out', 0) else ''}")
            if attr(g, "ok", 0):
                ax_t.plot(g["model_z"][()], g["model_theta"][()], "-", label="closure")
                ax_u.plot(g["model_z"][()], g["model_velocity"][()] / v, "-", label="closure")
                title += (f"\nmu_wall DEM {attr(g, 'mu_wall_dem'):.3f}, model {attr(g, 'mu_wall_model'):.3f}; "
                          f"rms ln Theta err {attr(g, 'theta_rms_log_error'):.2f}")
            else:
                title += "\nclosure not solved: " + attr(g, "message", "")[:60]
            ax_t.set_yscale("log")
            ax_t.set_ylabel("Theta")
            ax_u.set_ylabel("u_x / v")
            ax_t.set_title(title, fontsize=8)
            for ax in (ax_t, ax_u):
                ax.set_xlabel("z / d")
                ax.legend(fontsize=7)
        if len(order) > MAX_ROWS:
            fig.suptitle(f"first {MAX_ROWS} of {len(order)} points", fontsize=9)
        fig.tight_layout()
        fig.savefig(out, dpi=90)
    # the caller (tremor validate-model --plot) reports the file
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/python3
"""Model against DEM: Theta(z) and u_x(z) of every point of a validation.h5.

    scripts/plot_validation.py VALIDATION.h5 [OUT.png]

validation.h5 is written by `tremor validate-model --out DIR` (or --plot). One row of two
panels per point (at most 12 rows): Theta(z) on a log scale and u_x(z)/v, the DEM's bulk
layers (inside the gap, off the walls) with their block errors as symbols, the closure as a
line, the walls as grey lines; mathtext symbols, log ticks as powers of ten. Exit status 3 when numpy,
h5py or matplotlib is missing (so the caller can print a note), 2 for bad arguments.
"""
import os
import sys

from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import figure_style as style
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
    style.use()
    with validation as f:
        order = list(f["point_order"])
        shown = order[:MAX_ROWS]
        fig, axes = plt.subplots(len(shown), 2, figsize=(11, 3.3 * max(1, len(shown))), squeeze=False)
        for row, name in enumerate(shown):
            g = f["points"][name]
            z = g["z"][()]  # the bulk layers only: inside the gap, off the walls
            ax_t, ax_u = axes[row]
            gap = attr(g, "gap")
            theta, theta_e = g["theta_dem"][()], g["theta_dem_error"][()]
            ax_t.errorbar(z, theta, yerr=theta_e, fmt="o", ms=5, label="DEM, bulk layers")
            v = attr(g, "wall_speed")
            ax_u.errorbar(z, g["u_dem"][()] / v, yerr=g["u_dem_error"][()] / v, fmt="o", ms=5,
                          label="DEM, bulk layers")
            held_out = " (held out)" if attr(g, "held_out", 0) else ""
            ax_t.set_title(rf"{name}{held_out}: $\Gamma$ = {style.num(attr(g, 'gamma'))}, "
                           rf"$A$ = {style.num(attr(g, 'amplitude'))} $d$", fontsize=10, loc="left")
            if attr(g, "ok", 0):
                ax_t.plot(g["model_z"][()], g["model_theta"][()], "-", color="C1", label="closure")
                ax_u.plot(g["model_z"][()], g["model_velocity"][()] / v, "-", color="C1", label="closure")
                ax_u.set_title(rf"$\mu_w$: DEM {attr(g, 'mu_wall_dem'):.3f}, closure {attr(g, 'mu_wall_model'):.3f};  "
                               rf"rms error of $\ln\Theta$: {attr(g, 'theta_rms_log_error'):.2f}", fontsize=10,
                               loc="left")
            else:
                ax_u.set_title("closure not solved: " + attr(g, "message", "")[:60], fontsize=10, loc="left")
            if np.all(np.isfinite(theta) & (theta > 0)):
                style.log_axis(ax_t)
            ax_t.set_ylabel(style.THETA_DEF)
            ax_u.set_ylabel(r"$u_x/v$ ($v$: top-wall speed)")
            for ax in (ax_t, ax_u):
                ax.set_xlabel(style.Z)
                if np.isfinite(gap):
                    ax.axvline(0, color="0.6", lw=1.0)
                    ax.axvline(gap, color="0.6", lw=1.0)
        # One key for every panel, above them.
        handles = axes[0, 0].get_legend_handles_labels()[0] + style.marker_key(walls=r"walls: $z$ = 0 and the gap $H$")
        top = 1 - 0.5 / fig.get_figheight()
        fig.legend(handles=handles, loc="upper center", ncol=3, frameon=False)
        if len(order) > MAX_ROWS:
            fig.text(0.99, 0.995, f"first {MAX_ROWS} of {len(order)} points", ha="right", va="top", fontsize=9)
        fig.tight_layout(rect=(0, 0, 1, top))
        fig.savefig(out, dpi=100)
    # the caller (tremor validate-model --plot) reports the file
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

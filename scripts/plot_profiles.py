#!/usr/bin/python3
"""Plot the layer profiles of a `tremor analyze` result (docs/analysis.md).

    /usr/bin/python3 scripts/plot_profiles.py RUN_DIR/analysis.h5 [RUN_DIR/profiles.png]

Draws the paper's Fig. 1b kind of panel -- Theta(z) on a log scale with the exponential
fits, and I(z) -- plus mu(z) with the stress-fabric estimate, u_x(z), sigma_zz/p and
sigma_xz/(mu_wall p), with mathtext symbols and log ticks as powers of ten. Only the layers
that lie fully inside the gap are shown (the analysis's own range, docs/analysis.md): bulk
layers (the ones the fits use) filled, the layer next to each wall open; a key under the
panels says so. Exit status 3 if numpy, h5py or
matplotlib is missing, 2 for bad arguments, 1 for other errors.
"""
import os
import sys


def main(argv):
    if len(argv) not in (2, 3) or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        import numpy as np
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import figure_style as style
        tremor_io = import_tremor_io()
    except ImportError as e:
        print(f"plot_profiles.py: {e}", file=sys.stderr)
        return 3

    source = argv[1]
    out = argv[2] if len(argv) == 3 else os.path.join(os.path.dirname(os.path.abspath(source)), "profiles.png")

    try:
        analysis = tremor_io.load_analysis(source)
    except (OSError, tremor_io.TremorFileError) as e:
        print(f"plot_profiles.py: {e}", file=sys.stderr)
        return 1
    prof = analysis.profiles
    glob = analysis.global_
    window = analysis.window
    fits = analysis.fits

    z = prof["z"]
    bulk = prof["bulk"].astype(bool)
    gap = float(glob["gap"])
    # Those cut by a wall are left out; of the rest, the bulk layers are the ones the fits
    # use, the first and the last lie next to a wall.
    inside = style.inside_gap(z, glob.get("layer_thickness", 1.0), gap)
    mu_wall = float(glob["mu_wall"])

    style.use()
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.2))
    vibrated = glob.get("vibration_gamma", 0) > 0 and glob["amplitude"] > 0
    drive = (rf"$\Gamma$ = {style.num(glob['vibration_gamma'])}, $A$ = {style.num(glob['amplitude'])} $d$, "
             rf"$f$ = {style.num(glob['frequency'])} $\tau^{{-1}}$" if vibrated else "no vibration")
    periods = f", {style.num(window['vibration_periods'])} periods" if vibrated else ""
    title = (rf"{drive};  strain {window['strain_first']:.3g} to {window['strain_last']:.3g} "
             rf"({int(window['samples'])} samples{periods});  $\mu_w$ = {mu_wall:.4g} $\pm$ "
             rf"{glob['mu_wall_error']:.2g}")
    fig.suptitle(title)

    def draw(ax, name, label, color="C0", scale=1.0):
        y = prof[name] * scale
        e = prof[name + "_error"] * scale
        for mask, face in ((inside & bulk, color), (inside & ~bulk, "none")):
            if mask.any():
                ax.errorbar(z[mask], y[mask], yerr=np.nan_to_num(e[mask]), fmt="o", color=color, mfc=face,
                            label=label if face != "none" else None)
        ax.set_xlabel(style.Z)
        ax.axvline(0, color="0.6", lw=1.0)
        ax.axvline(gap, color="0.6", lw=1.0)
        ax.set_xlim(-0.04 * gap, 1.04 * gap)
        return y

    # Theta(z) with the fits.
    ax = axes[0, 0]
    draw(ax, "Theta", style.THETA)
    zz = np.linspace(0, gap, 200)
    exp_fit, plateau = fits.get("exponential", {}), fits.get("exponential_plateau", {})
    if exp_fit.get("ok", 0):
        ax.plot(zz, exp_fit["Theta0"] * np.exp(-zz / exp_fit["z0"]), "k-", lw=1.2,
                label=rf"$\Theta_0 e^{{-z/z_0}}$: $z_0$ = {exp_fit['z0']:.3g} $\pm$ {exp_fit['z0_error']:.2g} $d$")
    if plateau.get("ok", 0):
        ax.plot(zz, plateau["Theta0"] * np.exp(-zz / plateau["z0"]) + plateau["Theta_inf"], "k--", lw=1.2,
                label=rf"$+\,\Theta_\infty$: $z_0$ = {plateau['z0']:.3g} $d$, "
                      rf"$\Theta_\infty$ = {style.num(plateau['Theta_inf'], 2)}")
    if np.all(theta_positive(prof["Theta"][inside])):
        ax.set_yscale("log")
        low, high = ax.get_ylim()
        ax.set_ylim(low / 5, high)  # room for the key below the profile, which falls from the left
        style.log_axis(ax)
    ax.set_ylabel(style.THETA_DEF)
    style.legend(ax, loc="lower left")

    # I(z).
    ax = axes[0, 1]
    i_in = prof["I"][inside]
    draw(ax, "I", style.I, color="C1")
    if bool(np.all(theta_positive(i_in))) and np.nanmax(i_in) > 3 * np.nanmin(i_in):
        style.log_axis(ax)
    else:
        style.linear_axis(ax)
    ax.set_ylabel(style.I_DEF)

    # mu(z) and the stress-fabric estimate.
    ax = axes[0, 2]
    draw(ax, "mu", style.MU_DEF, color="C2")
    draw(ax, "mu_fabric", style.MU_FABRIC, color="C4")
    ax.axhline(mu_wall, color="k", lw=1.0, ls=":", label=r"$\mu_w$ (wall stresses)")
    style.linear_axis(ax)
    ax.set_ylabel(style.MU)
    style.legend(ax, loc="best")

    # u_x(z).
    ax = axes[1, 0]
    draw(ax, "u_x", r"$u_x$", color="C3")
    style.linear_axis(ax)
    ax.set_ylabel(style.U_X)

    # Stress consistency.
    ax = axes[1, 1]
    draw(ax, "sigma_zz_over_p", r"$\sigma_{zz}/p$", color="C0")
    ax.axhline(1, color="k", lw=1.0, ls=":")
    style.linear_axis(ax)
    ax.set_ylabel(r"$\sigma_{zz}/p$")
    ax = axes[1, 2]
    draw(ax, "sigma_xz_over_mu_wall_p", r"$\sigma_{xz}/(\mu_w p)$", color="C5")
    ax.axhline(1, color="k", lw=1.0, ls=":")
    style.linear_axis(ax)
    ax.set_ylabel(r"$\sigma_{xz}/(\mu_w\,p)$")

    fig.legend(handles=style.marker_key("bulk layer (used by the fits)", "layer next to a wall",
                                        rf"walls: $z$ = 0 and the gap $H$ = {gap:.3g} $d$"),
               loc="lower center", ncol=3, frameon=False)
    fig.tight_layout(rect=(0, 0.045, 1, 1))
    fig.savefig(out)
    print(f"plot_profiles.py: wrote {out}", file=sys.stderr)
    return 0


from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


def theta_positive(values):
    import numpy as np

    values = np.asarray(values)
    return np.isfinite(values) & (values > 0) if values.size else np.array([False])


if __name__ == "__main__":
    sys.exit(main(sys.argv))

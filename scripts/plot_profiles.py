#!/usr/bin/python3
"""Plot the layer profiles of a `tremor analyze` result (docs/analysis.md).

    /usr/bin/python3 scripts/plot_profiles.py RUN_DIR/analysis.h5 [RUN_DIR/profiles.png]

Draws the paper's Fig. 1b kind of panel -- Theta(z) on a log scale with the exponential
fits, and I(z) -- plus mu(z) with the stress-fabric estimate, u_x(z), sigma_zz/p and
sigma_xz/(mu_wall p). Layers whose centre lies inside the gap are shown; bulk layers
(the ones the fits use) are filled, the others open. Exit status 3 if numpy, h5py or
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
    inside = (z >= 0) & (z <= gap)
    mu_wall = float(glob["mu_wall"])

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), constrained_layout=True)
    title = (f"Gamma = {glob.get('vibration_gamma', 0):.3g}, A = {glob['amplitude']:.3g}, "
             f"f = {glob['frequency']:.3g}; strain {window['strain_first']:.3g}..{window['strain_last']:.3g}, "
             f"{int(window['samples'])} samples, {window['vibration_periods']:.3g} periods, "
             f"mu_wall = {mu_wall:.4g} +- {glob['mu_wall_error']:.2g}")
    fig.suptitle(title, fontsize=10)

    def draw(ax, name, label, logy=False, color="C0", scale=1.0):
        y = prof[name] * scale
        e = prof[name + "_error"] * scale
        for mask, face in ((inside & bulk, color), (inside & ~bulk, "none")):
            if mask.any():
                ax.errorbar(z[mask], y[mask], yerr=np.nan_to_num(e[mask]), fmt="o", ms=5, color=color,
                            mfc=face, capsize=2, label=label if face != "none" else None)
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel("z / d")
        ax.axvline(0, color="0.7", lw=0.8)
        ax.axvline(gap, color="0.7", lw=0.8)
        return y

    # Theta(z) with the fits.
    ax = axes[0, 0]
    draw(ax, "Theta", "Theta", logy=np.all(theta_positive(prof["Theta"][inside])))
    zz = np.linspace(0, gap, 200)
    exp_fit, plateau = fits.get("exponential", {}), fits.get("exponential_plateau", {})
    if exp_fit.get("ok", 0):
        ax.plot(zz, exp_fit["Theta0"] * np.exp(-zz / exp_fit["z0"]), "k-", lw=1,
                label=f"Theta0 e^(-z/z0): z0 = {exp_fit['z0']:.3g} +- {exp_fit['z0_error']:.2g}")
    if plateau.get("ok", 0):
        ax.plot(zz, plateau["Theta0"] * np.exp(-zz / plateau["z0"]) + plateau["Theta_inf"], "k--", lw=1,
                label=f"+ Theta_inf: z0 = {plateau['z0']:.3g}, Theta_inf = {plateau['Theta_inf']:.2g}")
    ax.set_ylabel("Theta = rho T_yy / sigma_zz")
    ax.legend(fontsize=7)

    # I(z).
    ax = axes[0, 1]
    i_in = prof["I"][inside]
    i_log = bool(np.all(theta_positive(i_in))) and np.nanmax(i_in) > 10 * np.nanmin(i_in)
    draw(ax, "I", "I", logy=i_log, color="C1")
    ax.set_ylabel("I = gammadot d sqrt(rho / sigma_zz)")

    # mu(z) and the stress-fabric estimate.
    ax = axes[0, 2]
    draw(ax, "mu", "mu = <sigma_xz / sigma_zz>", color="C2")
    draw(ax, "mu_fabric", "(2/5)(a_c + a_n + 3/2 a_t)", color="C4")
    ax.axhline(mu_wall, color="k", lw=0.8, ls=":", label="mu_wall")
    ax.set_ylabel("mu")
    ax.legend(fontsize=7)

    # u_x(z).
    ax = axes[1, 0]
    draw(ax, "u_x", "u_x", color="C3")
    ax.set_ylabel("u_x [d / tau]")

    # Stress consistency.
    ax = axes[1, 1]
    draw(ax, "sigma_zz_over_p", "sigma_zz / p", color="C0")
    ax.axhline(1, color="k", lw=0.8, ls=":")
    ax.set_ylabel("sigma_zz / p")
    ax = axes[1, 2]
    draw(ax, "sigma_xz_over_mu_wall_p", "sigma_xz / (mu_wall p)", color="C5")
    ax.axhline(1, color="k", lw=0.8, ls=":")
    ax.set_ylabel("sigma_xz / (mu_wall p)")

    fig.savefig(out, dpi=120)
    print(f"plot_profiles.py: wrote {out}", file=sys.stderr)
    return 0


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


def theta_positive(values):
    import numpy as np

    values = np.asarray(values)
    return np.isfinite(values) & (values > 0) if values.size else np.array([False])


if __name__ == "__main__":
    sys.exit(main(sys.argv))

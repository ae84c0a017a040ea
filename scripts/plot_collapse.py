#!/usr/bin/python3
"""Figures of `tremor collapse` (docs/collapse.md) in the spirit of the paper's Figs 1b-5.

    scripts/plot_collapse.py COLLAPSE.h5 OUTDIR

writes OUTDIR/collapse_fig1b.png (Theta(z) and I(z) of every vibrated run, coloured by
Gamma), collapse_fig2.png (mu vs I coloured by Theta; mu Theta^alpha vs I with F),
collapse_fig3.png (Theta vs I without vibration, with Theta = c I^b per mu_g),
collapse_fig4.png (T0 vs (A 2 pi f)^2 with the reference line and the fit; z0 vs Gamma) and
collapse_fig5.png (a_c, a_n, a_t vs Theta near the fabric I; mu vs (2/5)(a_c + a_n + 3/2 a_t)).
Symbols are set in mathtext, log ticks read as powers of ten, and each figure's key says what
its markers and colours are; only the layers the fits use are shown (the bulk layers inside
the gap, or those of collapse.h5's `layers` choice).
Exit status 3 if numpy, h5py or matplotlib is missing; 2 for a bad command line.
"""
import os
import sys

from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    import figure_style as style
    tremor_io = import_tremor_io()
except ImportError as error:  # the caller reports exit status 3 as "modules missing"
    print(f"plot_collapse.py: {error}", file=sys.stderr)
    sys.exit(3)


def attrs(group):
    return dict(group.attrs)


def ok(group):
    return int(group.attrs.get("ok", 0)) == 1


def log_quadratic(coefficients, I):
    x = np.log(I)
    return np.exp(coefficients[0] + coefficients[1] * x + coefficients[2] * x * x)


def main(argv):
    if len(argv) != 3:
        print("usage: plot_collapse.py COLLAPSE.h5 OUTDIR", file=sys.stderr)
        return 2
    path, outdir = argv[1], argv[2]
    os.makedirs(outdir, exist_ok=True)
    try:
        collapse = tremor_io.load_collapse(path)
    except (OSError, tremor_io.TremorFileError) as e:
        print(f"plot_collapse.py: {e}", file=sys.stderr)
        return 2
    style.use()
    with collapse as f:
        runs = {k: f["runs"][k][()] for k in f["runs"]}
        rec = {k: f["records"][k][()] for k in f["records"]}
        friction = float(f.attrs["friction"])
        run_of = rec["run"].astype(int)
        selected = rec["selected"].astype(bool)
        used = rec["in_collapse"].astype(bool)
        vibrated = runs["vibrated"].astype(bool)
        written = []

        # ---- Fig 2: mu vs I, raw and collapsed -------------------------------------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12.5, 5))
        m = selected & (rec["mu"] > 0) & (rec["I"] > 0) & (rec["Theta"] > 0)
        mu_min = float(f["options"].attrs["mu_min"])
        norm = None
        if m.any():
            norm = LogNorm(vmin=rec["Theta"][m].min(), vmax=max(rec["Theta"][m].max(), rec["Theta"][m].min() * 1.01))
            kept = m & (rec["mu"] >= mu_min)
            sc = ax1.scatter(rec["I"][kept], rec["mu"][kept], c=rec["Theta"][kept], norm=norm, s=16, cmap="viridis",
                             label=r"layer of a run (colour: $\Theta$)")
            if (m & ~kept).any():
                ax1.scatter(rec["I"][m & ~kept], rec["mu"][m & ~kept], s=16, marker="x", c="0.5",
                            label=r"$\mu < \mu_{min}$: left out of the collapse")
            style.log_colorbar(fig.colorbar(sc, ax=ax1, label=style.THETA))
        ax1.axhline(mu_min, color="grey", lw=1.0, ls=":", label=rf"$\mu_{{min}}$ = {mu_min:g}")
        ax1.set(xlabel=style.I, ylabel=style.MU, title=rf"raw ($\mu_g$ = {friction:g})")
        if m.any():
            style.log_axis(ax1, "x")
        style.legend(ax1, loc="best")
        col = f["collapse"]
        if ok(col) and used.any() and norm is not None:
            alpha = float(col.attrs["alpha"])
            y = rec["mu"][used] * rec["Theta"][used] ** alpha
            sc = ax2.scatter(rec["I"][used], y, c=rec["Theta"][used], norm=norm, s=16, cmap="viridis",
                             label=r"layer in the collapse (colour: $\Theta$)")
            style.log_colorbar(fig.colorbar(sc, ax=ax2, label=style.THETA))
            I = np.geomspace(rec["I"][used].min(), rec["I"][used].max(), 200)
            ax2.plot(I, log_quadratic(col["F_coefficients"][()], I), "k-", label=r"fit $F(I)$")
            ax2.set_title(rf"$\alpha$ = {alpha:.3f} $\pm$ {float(col.attrs['alpha_error']):.3f};  scatter "
                          rf"{float(col.attrs['scatter_before']):.3g} $\to$ {float(col.attrs['scatter_after']):.3g}")
            ax2.set(xlabel=style.I, ylabel=rf"$\mu\,\Theta^{{{alpha:.3f}}}$")
            style.log_axis(ax2, "x")
            style.log_axis(ax2, "y")
            style.legend(ax2, loc="upper left")
        else:
            ax2.set_title("collapse not fitted: " + attrs(col).get("message", "")[:60], fontsize=8)
            ax2.set(xscale="log", yscale="log", xlabel=style.I, ylabel=r"$\mu\,\Theta^\alpha$")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig2.png"))
        fig.savefig(written[-1])
        plt.close(fig)

        # ---- Fig 3: Theta vs I without vibration ------------------------------------------
        fig, ax = plt.subplots(figsize=(6.5, 5))
        nv = f["no_vibration"]
        drawn = False
        for i, name in enumerate(sorted(nv)):
            g = nv[name]
            mu_g = float(g.attrs["friction"])
            m = (~vibrated[run_of]) & np.isclose(runs["friction"][run_of], mu_g) & (rec["Theta"] > 0) & (rec["I"] > 0)
            if f.attrs["layers"] == "bulk":
                m &= rec["bulk"].astype(bool)
            elif f.attrs["layers"] == "paper":
                m &= rec["paper"].astype(bool)
            colour = f"C{i}"
            ax.errorbar(rec["I"][m], rec["Theta"][m], xerr=rec["I_error"][m], yerr=rec["Theta_error"][m], fmt="o",
                        ms=4, color=colour, label=rf"layers, $\mu_g$ = {mu_g:g}")
            drawn |= bool(m.any())
            t = g["theta_power"]
            if ok(t) and m.any():
                I = np.geomspace(rec["I"][m].min(), rec["I"][m].max(), 100)
                c, b = float(t.attrs["c"]), float(t.attrs["b"])
                ax.plot(I, c * I ** b, "-", color=colour,
                        label=rf"$c\,I^b$: $c$ = {c:.3g}, $b$ = {b:.3f} $\pm$ {float(t.attrs['b_error']):.3f}")
        ax.set(xlabel=style.I, ylabel=style.THETA, title="no vibration")
        if drawn:
            style.log_axis(ax, "x")
            style.log_axis(ax, "y")
        style.legend(ax, loc="upper left")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig3.png"))
        fig.savefig(written[-1])
        plt.close(fig)

        # ---- Fig 4: T0 vs (A 2 pi f)^2 and z0 vs Gamma -----------------------------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12.5, 5))
        w = vibrated & runs["selected"].astype(bool) & runs["exponential_ok"].astype(bool)
        x, T0 = runs["T0_reference"][w], runs["T0"][w]
        good = (x > 0) & (T0 > 0)
        if good.any():
            ax1.errorbar(x[good], T0[good], yerr=runs["T0_error"][w][good], fmt="o", ms=5,
                         label=r"vibrated run ($\Theta_0$ of its exponential fit)")
            xs = np.geomspace(x[good].min(), x[good].max(), 50)
            ax1.plot(xs, xs, "k--", label=r"$T_0 = A^2 (2\pi f)^2$")
            t = f["walls/T0"]
            if ok(t):
                k, s = float(t.attrs["prefactor"]), float(t.attrs["exponent"])
                ax1.plot(xs, k * xs ** s, "r-", label=rf"fit: {style.num(k)} $x^{{{s:.3f}}}$")
            style.legend(ax1, loc="upper left")
        ax1.set(xlabel=r"$x = A^2 (2\pi f)^2$", ylabel=r"$T_0 = \Theta_0\,p/\rho$")
        if good.any():
            style.log_axis(ax1, "x")
            style.log_axis(ax1, "y")
        g = runs["gamma"][w]
        z0 = runs["z0"][w]
        if len(z0):
            gamma_min = float(f["options"].attrs.get("gamma_min", 0))
            mean_set = g >= gamma_min
            for mask, face, label in ((mean_set, "C0", rf"vibrated run, $\Gamma \geq$ {gamma_min:g} (in the mean)"),
                                      (~mean_set, "none", rf"vibrated run, $\Gamma <$ {gamma_min:g}")):
                if mask.any():
                    ax2.errorbar(g[mask], z0[mask], yerr=runs["z0_error"][w][mask], fmt="o", ms=5, color="C0",
                                 mfc=face, label=label)
            zg = f["walls/z0"]
            if ok(zg):
                mean, err = float(zg.attrs["mean"]), float(zg.attrs["mean_error"])
                ax2.axhline(mean, color="r", label=rf"mean $z_0$ = {mean:.3g} $\pm$ {err:.2g} $d$")
            style.legend(ax2, loc="upper right")
            if (g > 0).all():
                style.log_axis(ax2, "x")
        ax2.set(xlabel=style.GAMMA, ylabel=r"$z_0/d$")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig4.png"))
        fig.savefig(written[-1])
        plt.close(fig)

        # ---- Fig 5: fabric ----------------------------------------------------------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12.5, 5))
        opts = f["options"].attrs
        I0, window = float(opts["fabric_I"]), float(opts["fabric_window"])
        near = selected & (np.abs(rec["I"] / I0 - 1) <= window) & (rec["Theta"] > 0)
        drawn = False
        for i, name in enumerate(["a_c", "a_n", "a_t"]):
            m = near & (rec[name] > 0)
            if not m.any():
                continue
            drawn = True
            symbol = rf"$a_{name[-1]}$"
            ax1.errorbar(rec["Theta"][m], rec[name][m], yerr=rec[name + "_error"][m], fmt="o", ms=4, color=f"C{i}",
                         label=symbol)
            v = f[f"fabric/{name}/vs_theta"]
            if ok(v):
                th = np.geomspace(rec["Theta"][m].min(), rec["Theta"][m].max(), 50)
                b = float(v.attrs["b"])
                ax1.plot(th, float(v.attrs["c"]) * th ** b, "-", color=f"C{i}",
                         label=rf"{symbol} $\propto \Theta^{{{b:.3f}}}$ (paper {float(v.attrs['paper_exponent']):.3f})")
        ax1.set(xlabel=style.THETA, ylabel="anisotropy",
                title=rf"layers at $I$ = {style.num(I0)} $\pm$ {100 * window:g}%")
        if drawn:
            style.log_axis(ax1, "x")
            style.log_axis(ax1, "y")
        style.legend(ax1, loc="best", fontsize=8.5)
        theta_max = float(opts["theta_max"])
        m = selected & np.isfinite(rec["mu_fabric"]) & (rec["mu"] > 0)
        low = m & (rec["Theta"] < theta_max)
        ax2.scatter(rec["mu"][m & ~low], rec["mu_fabric"][m & ~low], s=14, c="grey",
                    label=rf"layer, $\Theta \geq$ {theta_max:g} (not in the check)")
        ax2.scatter(rec["mu"][low], rec["mu_fabric"][low], s=14, c="C0", label=rf"layer, $\Theta <$ {theta_max:g}")
        if m.any():
            lim = [0, max(rec["mu"][m].max(), rec["mu_fabric"][m].max()) * 1.05]
            ax2.plot(lim, lim, "k--", lw=1.0, label="equality")
        sf = f["fabric/stress_fabric"]
        title = "stress-fabric law"
        if ok(sf):
            title += rf": mean relative deviation {float(sf.attrs['mean_relative_deviation']):.3g}"
        ax2.set(xlabel=style.MU_DEF, ylabel=style.MU_FABRIC, title=title)
        style.legend(ax2, loc="upper left")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig5.png"))
        fig.savefig(written[-1])
        plt.close(fig)

        # ---- Fig 1b: Theta(z) and I(z) of the vibrated runs, one line per run ------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12.5, 5))
        layer = rec["bulk"].astype(bool) & selected  # the bulk layers: inside the gap, off the walls
        gammas = runs["gamma"][vibrated] if vibrated.any() else np.array([1.0])
        gnorm = LogNorm(vmin=max(gammas.min(), 1e-3), vmax=max(gammas.max(), gammas.min() * 1.01, 1e-3))
        cmap = plt.get_cmap("plasma")
        drawn = False
        for r in np.flatnonzero(vibrated):
            m = layer & (run_of == r) & (rec["Theta"] > 0)
            if m.sum() < 2:
                continue
            drawn = True
            order = np.argsort(rec["z"][m])
            colour = cmap(gnorm(max(runs["gamma"][r], 1e-3)))
            ax1.plot(rec["z"][m][order], rec["Theta"][m][order], "-o", ms=4, lw=1.2, color=colour)
            ax2.plot(rec["z"][m][order], rec["I"][m][order], "-o", ms=4, lw=1.2, color=colour)
        quiet = False
        for r in np.flatnonzero(~vibrated):
            m = layer & (run_of == r) & (rec["Theta"] > 0)
            if m.sum() >= 2:
                quiet = drawn = True
                order = np.argsort(rec["z"][m])
                ax1.plot(rec["z"][m][order], rec["Theta"][m][order], ":", lw=1.2, color="grey")
        sm = plt.cm.ScalarMappable(norm=gnorm, cmap=cmap)
        style.log_colorbar(fig.colorbar(sm, ax=ax2, label=style.GAMMA))
        key = [plt.Line2D([], [], color=cmap(0.5), marker="o", ms=4, label=r"vibrated run (colour: $\Gamma$)")]
        if quiet:
            key.append(plt.Line2D([], [], color="grey", ls=":", label="run without vibration"))
        ax1.legend(handles=key, loc="upper right")
        ax1.set(xlabel=style.Z, ylabel=style.THETA, title=r"$\Theta(z)$ of the bulk layers")
        ax2.set(xlabel=style.Z, ylabel=style.I, title=r"$I(z)$ of the bulk layers")
        if drawn:
            style.log_axis(ax1, "y")
            style.log_axis(ax2, "y")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig1b.png"))
        fig.savefig(written[-1])
        plt.close(fig)
    for p in written:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

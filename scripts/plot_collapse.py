#!/usr/bin/python3
"""Figures of `tremor collapse` (docs/collapse.md) in the spirit of the paper's Figs 1b-5.

    scripts/plot_collapse.py COLLAPSE.h5 OUTDIR

writes OUTDIR/collapse_fig1b.png (Theta(z) and I(z) of every vibrated run, coloured by
Gamma), collapse_fig2.png (mu vs I coloured by Theta; mu Theta^alpha vs I with F),
collapse_fig3.png (Theta vs I without vibration, with Theta = c I^b per mu_g),
collapse_fig4.png (T0 vs (A 2 pi f)^2 with the reference line and the fit; z0 vs Gamma) and
collapse_fig5.png (a_c, a_n, a_t vs Theta near the fabric I; mu vs (2/5)(a_c + a_n + 3/2 a_t)).
Exit status 3 if numpy, h5py or matplotlib is missing; 2 for a bad command line.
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
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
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
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        m = selected & (rec["mu"] > 0) & (rec["I"] > 0) & (rec["Theta"] > 0)
        if m.any():
            norm = LogNorm(vmin=rec["Theta"][m].min(), vmax=max(rec["Theta"][m].max(), rec["Theta"][m].min() * 1.01))
            sc = ax1.scatter(rec["I"][m], rec["mu"][m], c=rec["Theta"][m], norm=norm, s=12, cmap="viridis")
            fig.colorbar(sc, ax=ax1, label=r"$\Theta$")
        mu_min = float(f["options"].attrs["mu_min"])
        ax1.axhline(mu_min, color="grey", lw=0.8, ls=":")
        ax1.set(xscale="log", xlabel="$I$", ylabel=r"$\mu$", title=rf"raw ($\mu_g$ = {friction:g})")
        col = f["collapse"]
        if ok(col) and used.any():
            alpha = float(col.attrs["alpha"])
            y = rec["mu"][used] * rec["Theta"][used] ** alpha
            sc = ax2.scatter(rec["I"][used], y, c=rec["Theta"][used], norm=norm, s=12, cmap="viridis")
            I = np.geomspace(rec["I"][used].min(), rec["I"][used].max(), 200)
            ax2.plot(I, log_quadratic(col["F_coefficients"][()], I), "k-", label="$F(I)$")
            ax2.set_title(rf"$\alpha$ = {alpha:.3f} $\pm$ {float(col.attrs['alpha_error']):.3f}; scatter "
                          rf"{float(col.attrs['scatter_before']):.3g} $\to$ {float(col.attrs['scatter_after']):.3g}")
            ax2.legend()
        else:
            ax2.set_title("collapse not fitted: " + attrs(col).get("message", "")[:60], fontsize=8)
        ax2.set(xscale="log", yscale="log", xlabel="$I$", ylabel=r"$\mu\,\Theta^\alpha$")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig2.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        # ---- Fig 3: Theta vs I without vibration ------------------------------------------
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        nv = f["no_vibration"]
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
                        ms=3, color=colour, label=rf"$\mu_g$ = {mu_g:g}")
            t = g["theta_power"]
            if ok(t) and m.any():
                I = np.geomspace(rec["I"][m].min(), rec["I"][m].max(), 100)
                c, b = float(t.attrs["c"]), float(t.attrs["b"])
                ax.plot(I, c * I ** b, "-", color=colour,
                        label=rf"$c I^b$: c = {c:.3g}, b = {b:.3f} $\pm$ {float(t.attrs['b_error']):.3f}")
        ax.set(xscale="log", yscale="log", xlabel="$I$", ylabel=r"$\Theta$", title="no vibration")
        ax.legend(fontsize=8)
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig3.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        # ---- Fig 4: T0 vs (A 2 pi f)^2 and z0 vs Gamma -----------------------------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        w = vibrated & runs["selected"].astype(bool) & runs["exponential_ok"].astype(bool)
        x, T0 = runs["T0_reference"][w], runs["T0"][w]
        good = (x > 0) & (T0 > 0)
        if good.any():
            ax1.errorbar(x[good], T0[good], yerr=runs["T0_error"][w][good], fmt="o", ms=4, label="runs")
            xs = np.geomspace(x[good].min(), x[good].max(), 50)
            ax1.plot(xs, xs, "k--", label=r"$T_0 = A^2 (2\pi f)^2$")
            t = f["walls/T0"]
            if ok(t):
                k, s = float(t.attrs["prefactor"]), float(t.attrs["exponent"])
                ax1.plot(xs, k * xs ** s, "r-", label=rf"fit: {k:.3g} $x^{{{s:.3f}}}$")
            ax1.legend(fontsize=8)
        ax1.set(xscale="log", yscale="log", xlabel=r"$A^2 (2\pi f)^2$", ylabel=r"$T_0 = \Theta_0 p/\rho$")
        g = runs["gamma"][w]
        z0 = runs["z0"][w]
        if len(z0):
            ax2.errorbar(g, z0, yerr=runs["z0_error"][w], fmt="o", ms=4, label="runs")
            zg = f["walls/z0"]
            if ok(zg):
                mean, err = float(zg.attrs["mean"]), float(zg.attrs["mean_error"])
                ax2.axhline(mean, color="r", label=rf"mean {mean:.3g} $\pm$ {err:.2g} ({attrs(zg)['set']})")
            ax2.legend(fontsize=8)
        ax2.set(xscale="log", xlabel=r"$\Gamma$", ylabel="$z_0$ [d]")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig4.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        # ---- Fig 5: fabric ----------------------------------------------------------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        opts = f["options"].attrs
        I0, window = float(opts["fabric_I"]), float(opts["fabric_window"])
        near = selected & (np.abs(rec["I"] / I0 - 1) <= window) & (rec["Theta"] > 0)
        for i, name in enumerate(["a_c", "a_n", "a_t"]):
            m = near & (rec[name] > 0)
            if not m.any():
                continue
            ax1.errorbar(rec["Theta"][m], rec[name][m], yerr=rec[name + "_error"][m], fmt="o", ms=3, color=f"C{i}",
                         label=name)
            v = f[f"fabric/{name}/vs_theta"]
            if ok(v):
                th = np.geomspace(rec["Theta"][m].min(), rec["Theta"][m].max(), 50)
                b = float(v.attrs["b"])
                ax1.plot(th, float(v.attrs["c"]) * th ** b, "-", color=f"C{i}",
                         label=rf"{name} $\propto \Theta^{{{b:.3f}}}$ (paper {float(v.attrs['paper_exponent']):.3f})")
        ax1.set(xscale="log", yscale="log", xlabel=r"$\Theta$", ylabel="anisotropy",
                title=rf"$I$ = {I0:g} $\pm$ {100 * window:g}%")
        ax1.legend(fontsize=7)
        theta_max = float(opts["theta_max"])
        m = selected & np.isfinite(rec["mu_fabric"]) & (rec["mu"] > 0)
        low = m & (rec["Theta"] < theta_max)
        ax2.scatter(rec["mu"][m & ~low], rec["mu_fabric"][m & ~low], s=10, c="grey", label=rf"$\Theta \geq$ {theta_max:g}")
        ax2.scatter(rec["mu"][low], rec["mu_fabric"][low], s=10, c="C0", label=rf"$\Theta <$ {theta_max:g}")
        if m.any():
            lim = [0, max(rec["mu"][m].max(), rec["mu_fabric"][m].max()) * 1.05]
            ax2.plot(lim, lim, "k--", lw=0.8)
        sf = f["fabric/stress_fabric"]
        title = "stress-fabric law"
        if ok(sf):
            title += rf": mean relative deviation {float(sf.attrs['mean_relative_deviation']):.3g}"
        ax2.set(xlabel=r"$\mu$", ylabel=r"$\frac{2}{5}(a_c + a_n + \frac{3}{2} a_t)$", title=title)
        ax2.legend(fontsize=8)
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig5.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        # ---- Fig 1b: Theta(z) and I(z) of the vibrated runs, one line per run ------------
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        layer = rec["bulk"].astype(bool) & selected
        gammas = runs["gamma"][vibrated] if vibrated.any() else np.array([1.0])
        gnorm = LogNorm(vmin=max(gammas.min(), 1e-3), vmax=max(gammas.max(), gammas.min() * 1.01, 1e-3))
        cmap = plt.get_cmap("plasma")
        for r in np.flatnonzero(vibrated):
            m = layer & (run_of == r) & (rec["Theta"] > 0)
            if m.sum() < 2:
                continue
            order = np.argsort(rec["z"][m])
            colour = cmap(gnorm(max(runs["gamma"][r], 1e-3)))
            ax1.plot(rec["z"][m][order], rec["Theta"][m][order], "-o", ms=3, lw=1, color=colour)
            ax2.plot(rec["z"][m][order], rec["I"][m][order], "-o", ms=3, lw=1, color=colour)
        for r in np.flatnonzero(~vibrated):
            m = layer & (run_of == r) & (rec["Theta"] > 0)
            if m.sum() >= 2:
                order = np.argsort(rec["z"][m])
                ax1.plot(rec["z"][m][order], rec["Theta"][m][order], ":", lw=1, color="grey")
        sm = plt.cm.ScalarMappable(norm=gnorm, cmap=cmap)
        fig.colorbar(sm, ax=ax2, label=r"$\Gamma$")
        ax1.set(yscale="log", xlabel="$z/d$", ylabel=r"$\Theta$",
                title=r"$\Theta(z)$ of the bulk layers (grey dotted: no vibration)")
        ax2.set(yscale="log", xlabel="$z/d$", ylabel="$I$", title="$I(z)$")
        fig.tight_layout()
        written.append(os.path.join(outdir, "collapse_fig1b.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)
    for p in written:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/python3
"""The paper's Figs. 1b to 5 (Irmer, Brodsky, Clark, PRL 2025) from a campaign, by one command.

    scripts/paper_figures.py CAMPAIGN_DIR [--out docs/figures] [--prefix paper]
                             [--tremor build/openmp/tremor] [--no-collapse] [COLLAPSE OPTIONS...]

runs `tremor collapse CAMPAIGN_DIR COLLAPSE OPTIONS...` (which writes CAMPAIGN_DIR/collapse.h5;
--no-collapse reads the one already there), then draws from collapse.h5 and the points'
analysis.h5 and run.h5 (read with tremor_io):

  PREFIX_fig1b.png  Theta(z) and I(z) at the campaign's most common wall speed: every vibrated
                    run of the analysed friction, p~ and e_n, coloured by A~, and the runs without
                    vibration in black (the paper's Fig. 1b)
  PREFIX_fig2.png   mu, Theta, mu Theta^(1/6) and mu Theta^alpha against I, black without
                    vibration, coloured by A~; the mu = mu_min line; F of the collapse (Fig. 2)
  PREFIX_fig3.png   T0 = Theta0 p / rho against (A 2 pi f)^2 with T0 = (A 2 pi f)^2, circles
                    p~ = 1e-4 and e_n = 0.5, squares e_n = 0.2, stars p~ = 1e-5; open symbols:
                    the layer next to the wall; z0 against (A 2 pi f)^2, inset z0 against Gamma (Fig. 3)
  PREFIX_fig4.png   (2/5)(a_c + a_n + 3/2 a_t) against mu for Theta < theta_max; both against
                    strain in the layer nearest z = 4 d of a weakly, a moderately and a strongly
                    vibrated run (Fig. 4)
  PREFIX_fig5.png   a_c, a_n, a_t against Theta and against mu at I = fabric_I +- window, with the
                    paper's power laws; against I; a Theta^alpha against I with the paper's alpha (Fig. 5)

Exit status: 0; 1 if tremor collapse fails; 2 for a bad command line or an unreadable campaign;
3 if numpy, h5py or matplotlib is missing.
"""
import argparse
import os
import subprocess
import sys


from tremor_io_path import import_tremor_io  # noqa: E402  (beside this script)


try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    from matplotlib.colors import LogNorm
    tremor_io = import_tremor_io()
except ImportError as error:
    print(f"paper_figures.py: {error}", file=sys.stderr)
    sys.exit(3)

AMPLITUDE_CMAP = "cool"  # blue (small A~) to pink (large A~), as the paper


def same(a, b):
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b))


class Data:
    """collapse.h5 (runs, records, fits) and each run's point directory."""

    def __init__(self, campaign_dir):
        self.dir = os.path.abspath(campaign_dir)
        with tremor_io.load_collapse(os.path.join(self.dir, "collapse.h5")) as f:
            self.friction = float(f.attrs["friction"])
            self.runs = {k: np.asarray(f["runs"][k][()]) for k in f["runs"]}
            self.rec = {k: np.asarray(f["records"][k][()]) for k in f["records"]}
            self.options = dict(f["options"].attrs)
            self.collapse = dict(f["collapse"].attrs)
            self.F = np.asarray(f["collapse/F_coefficients"][()]) if "F_coefficients" in f["collapse"] else None
            self.T0_fit = dict(f["walls/T0"].attrs)
            self.z0_fit = dict(f["walls/z0"].attrs)
        self.runs["dir"] = np.array([d.decode() if isinstance(d, bytes) else str(d) for d in self.runs["dir"]])
        self.n = len(self.runs["dir"])
        self.vibrated = self.runs["vibrated"].astype(bool)
        sqrt_p = np.sqrt(self.runs["pressure"] / self.runs["density"])
        self.I_wall = np.full(self.n, np.nan)
        for i in range(self.n):
            a = self.analysis(i)
            gap = a.global_.get("gap", np.nan)
            self.I_wall[i] = self.runs["wall_speed"][i] / (gap * sqrt_p[i]) if gap and gap > 0 else np.nan
        # The reference set: the analysed friction at the most common p~ and e_n.
        sel = self.runs["selected"].astype(bool)
        self.reference = sel.copy()
        for key in ("pressure", "restitution"):
            values, counts = np.unique(self.runs[key][sel], return_counts=True)
            if len(values):
                common = values[np.argmax(counts)]
                self.reference &= np.array([same(v, common) for v in self.runs[key]])

    def analysis(self, i):
        return tremor_io.load_analysis(os.path.join(self.dir, self.runs["dir"][i]))

    def run(self, i):
        return tremor_io.load_run(os.path.join(self.dir, self.runs["dir"][i]))


def amplitude_colours(data, indices):
    amplitudes = data.runs["amplitude"][indices]
    amplitudes = amplitudes[amplitudes > 0]
    if len(amplitudes) == 0:
        return None
    lo, hi = amplitudes.min(), amplitudes.max()
    return LogNorm(vmin=lo, vmax=hi if hi > lo else lo * 1.01)


def colour_of(data, i, norm):
    if not data.vibrated[i] or norm is None:
        return "k"
    return plt.get_cmap(AMPLITUDE_CMAP)(norm(data.runs["amplitude"][i]))


def fig1b(data, path):
    # The most common wall speed (I_wall to 2 digits) among the reference set's vibrated runs.
    vib = np.where(data.reference & data.vibrated)[0]
    if len(vib) == 0:
        return "no vibrated run"
    rounded = np.round(np.log10(data.I_wall[vib]), 1)
    values, counts = np.unique(rounded, return_counts=True)
    target = values[np.argmax(counts)]
    chosen = [i for i in np.where(data.reference)[0] if np.isfinite(data.I_wall[i]) and
              np.round(np.log10(data.I_wall[i]), 1) == target]
    norm = amplitude_colours(data, chosen)
    gammas = sorted({float(data.runs["gamma"][i]) for i in chosen if data.vibrated[i]})
    markers = dict(zip(gammas, "osD^vp*h"))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    for i in sorted(chosen, key=lambda i: (data.vibrated[i], data.runs["gamma"][i], data.runs["amplitude"][i])):
        a = data.analysis(i)
        z = np.asarray(a.z)
        count = np.asarray(a.profile("count")[0])
        theta = np.asarray(a.profile("Theta")[0])
        I = np.asarray(a.profile("I")[0])
        inside = (z >= 0) & (z <= a.global_["gap"]) & (count > 0.5) & (theta > 0) & (I > 0)
        if data.vibrated[i]:
            g = float(data.runs["gamma"][i])
            label = f"$\\Gamma$ = {g:g}, $\\tilde A$ = {data.runs['amplitude'][i]:g}"
            style = dict(marker=markers.get(g, "o"), ms=4, lw=1)
        else:
            label = "no vibration"
            style = dict(marker="o", ms=4, lw=2, mfc="none")
        c = colour_of(data, i, norm)
        ax1.semilogx(theta[inside], z[inside], color=c, label=label, **style)
        ax2.semilogx(I[inside], z[inside], color=c, **style)
    ax1.set_xlabel(r"$\Theta$")
    ax2.set_xlabel(r"$I$")
    ax1.set_ylabel(r"$z/d$")
    ax1.legend(fontsize=6, loc="upper right")
    fig.suptitle(f"Fig. 1b: profiles at $I_{{wall}}$ = {10 ** target:.2g} ($\\mu_g$ = {data.friction:g}, "
                 f"{len(chosen)} runs; marker: $\\Gamma$, colour: $\\tilde A$)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return None


def record_masks(data):
    run_of = data.rec["run"].astype(int)
    sel = data.rec["selected"].astype(bool) & data.reference[run_of]
    ok = sel & (data.rec["mu"] > 0) & (data.rec["I"] > 0) & (data.rec["Theta"] > 0)
    return run_of, sel, ok


def scatter_by_amplitude(ax, data, x, y, mask, run_of, norm, **kw):
    vib = mask & data.vibrated[run_of]
    still = mask & ~data.vibrated[run_of]
    ax.scatter(x[still], y[still], c="k", s=10, label="no vibration", **kw)
    if vib.any():
        return ax.scatter(x[vib], y[vib], c=data.runs["amplitude"][run_of[vib]], norm=norm, cmap=AMPLITUDE_CMAP,
                          s=10, **kw)
    return None


def fig2(data, path):
    run_of, sel, ok = record_masks(data)
    if not ok.any():
        return "no records"
    norm = amplitude_colours(data, np.unique(run_of[ok]))
    rec = data.rec
    mu_min = float(data.options.get("mu_min", 0.1))
    # constrained layout: the colour bar spans both rows without covering the right-hand axis labels
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), sharex=True, constrained_layout=True)
    ax = axes[0, 0]
    sc = scatter_by_amplitude(ax, data, rec["I"], rec["mu"], ok, run_of, norm)
    ax.axhline(mu_min, color="k", ls="--", lw=1)
    ax.set_ylabel(r"$\mu$")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    scatter_by_amplitude(ax, data, rec["I"], rec["Theta"], ok, run_of, norm)
    ax.set_yscale("log")
    ax.set_ylabel(r"$\Theta$")
    used = ok & (rec["mu"] >= mu_min)
    I_line = np.geomspace(rec["I"][used].min(), rec["I"][used].max(), 100) if used.any() else None
    for ax, alpha, title in ((axes[1, 0], 1.0 / 6.0, r"$\mu\,\Theta^{1/6}$ (the paper's $\alpha$)"),
                             (axes[1, 1], float(data.collapse.get("alpha", np.nan)), None)):
        if not np.isfinite(alpha):
            ax.text(0.5, 0.5, "collapse not fitted", transform=ax.transAxes, ha="center")
            continue
        y = rec["mu"] * rec["Theta"] ** alpha
        scatter_by_amplitude(ax, data, rec["I"], y, used, run_of, norm)
        if used.sum() >= 4:
            lnI, lny = np.log(rec["I"][used]), np.log(y[used])
            coef = np.polyfit(lnI, lny, 2)
            scatter = np.sqrt(np.mean((lny - np.polyval(coef, lnI)) ** 2))
            if title is None and data.F is not None and np.all(np.isfinite(data.F)):
                x = np.log(I_line)
                ax.plot(I_line, np.exp(data.F[0] + data.F[1] * x + data.F[2] * x * x), "k-", lw=1.5,
                        label=f"F of the collapse, $\\alpha$ = {alpha:.3f}")
                title = rf"$\mu\,\Theta^{{\alpha}}$, fitted $\alpha$ = {alpha:.3f}"
            else:
                ax.plot(I_line, np.exp(np.polyval(coef, np.log(I_line))), "k-", lw=1.5,
                        label="log-quadratic at this $\\alpha$")
            ax.text(0.03, 0.92, f"rms of ln about the line: {scatter:.3f}", transform=ax.transAxes, fontsize=8)
            ax.legend(fontsize=7, loc="lower right")
        ax.set_ylabel(title)
        ax.set_xlabel(r"$I$")
    for ax in axes.flat:
        ax.set_xscale("log")
    if sc is not None:
        fig.colorbar(sc, ax=axes, label=r"$\tilde A$", shrink=0.6)
    fig.suptitle(f"Fig. 2: local rheology ($\\mu_g$ = {data.friction:g}; {int(ok.sum())} layer records, "
                 f"{int(used.sum())} with $\\mu \\geq$ {mu_min:g})", fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return None


def fig3(data, path):
    runs = data.runs
    vib = np.where(data.vibrated & data.runs["selected"].astype(bool) & (runs["T0"] > 0))[0]
    if len(vib) == 0:
        return "no vibrated run with a wall fit"
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    x = runs["T0_reference"]

    def marker(i):
        if not same(runs["restitution"][i], 0.5):
            return "s"
        return "*" if runs["pressure"][i] < 0.5e-4 else "o"

    labels = {"o": "e_n = 0.5, p~ = 1e-4", "s": "e_n = 0.2", "*": "p~ = 1e-5"}
    seen = set()
    for i in vib:
        m = marker(i)
        label = labels[m] if m not in seen else None
        seen.add(m)
        ax1.loglog(x[i], runs["T0"][i], m, color="C0", ms=8 if m == "*" else 6, label=label)
        wall = runs["Theta_wall_layer"][i] * runs["pressure"][i] / runs["density"][i] if "Theta_wall_layer" in runs else np.nan
        if np.isfinite(wall) and wall > 0:
            ax1.loglog(x[i], wall, m, mfc="none", color="C3", ms=8 if m == "*" else 6,
                       label="layer next to the wall" if i == vib[0] else None)
        ax2.semilogx(x[i], runs["z0"][i], m, color="C0", ms=8 if m == "*" else 6)
    xs = np.geomspace(x[vib].min() / 2, x[vib].max() * 2, 50)
    ax1.loglog(xs, xs, "k-", lw=1, label=r"$T_0 = A^2(2\pi f)^2$")
    if int(data.T0_fit.get("ok", 0)) == 1:
        k, s = data.T0_fit["prefactor"], data.T0_fit["exponent"]
        ax1.loglog(xs, k * xs ** s, "k--", lw=1, label=f"fit: s = {s:.2f} +- {data.T0_fit.get('exponent_error', np.nan):.2f}")
    ax1.set_xlabel(r"$A^2(2\pi f)^2$")
    ax1.set_ylabel(r"$T_0 = \Theta_0 p/\rho$")
    ax1.legend(fontsize=7)
    ax2.set_xlabel(r"$A^2(2\pi f)^2$")
    ax2.set_ylabel(r"$z_0/d$")
    inset = ax2.inset_axes([0.6, 0.6, 0.37, 0.37])
    gammas = np.unique(runs["gamma"][vib])
    means = [np.mean(runs["z0"][vib][np.isclose(runs["gamma"][vib], g)]) for g in gammas]
    inset.semilogx(gammas, means, "ko-", ms=4)
    inset.set_xlabel(r"$\Gamma$", fontsize=7)
    inset.set_ylabel(r"$\langle z_0\rangle$", fontsize=7)
    inset.tick_params(labelsize=6)
    fig.suptitle(f"Fig. 3: wall temperature and decay length ({len(vib)} vibrated runs, "
                 f"$\\mu_g$ = {data.friction:g})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return None


def anisotropy(sym6, f0=None, kind="c"):
    """|a| = sqrt(a:a/2) of the deviatoric anisotropy of symmetric tensors [..., 6] (xx yy zz xy xz yz)."""
    t = np.asarray(sym6, dtype=float)
    tr = t[..., 0] + t[..., 1] + t[..., 2]
    dev = t.copy()
    for j in range(3):
        dev[..., j] -= tr / 3
    if kind == "c":
        scale = 7.5
    elif kind == "n":
        scale = 7.5 / f0
    else:
        scale = 5.0 / f0
    dev = dev * (scale[..., None] if np.ndim(scale) else scale)
    aa = dev[..., 0] ** 2 + dev[..., 1] ** 2 + dev[..., 2] ** 2 + 2 * (dev[..., 3] ** 2 + dev[..., 4] ** 2 + dev[..., 5] ** 2)
    return np.sqrt(aa / 2)


def strain_series(data, i, strain_window):
    """mu and (2/5)(a_c + a_n + 3/2 a_t) against strain in the layer nearest z = 4 d, from averages
    of the tensors over windows of `strain_window` strain (from the steady window on)."""
    a = data.analysis(i)
    z = np.asarray(a.z)
    k = int(np.argmin(np.abs(z - 4.0)))
    run = data.run(i)
    obs = run.observables
    strain = np.asarray(obs["strain"])
    keep = strain >= float(a.window.get("from_strain", 0.0))
    sc = np.asarray(obs["layers/stress_contact"])[keep, k, :]
    sk = np.asarray(obs["layers/stress_kinetic"])[keep, k, :]
    phi = np.asarray(obs["layers/fabric_contact"])[keep, k, :]
    N = np.asarray(obs["layers/fabric_normal"])[keep, k, :]
    T = np.asarray(obs["layers/fabric_tangential_lammps"])[keep, k, :]
    s = strain[keep]
    if len(s) < 4:
        return None
    window = max(1, int(round(strain_window / np.median(np.diff(s)))))
    n = len(s) // window
    if n < 2:
        return None
    def blocks(v):
        return v[: n * window].reshape(n, window, *v.shape[1:]).mean(axis=1)
    sc, sk, phi, N, T, s = blocks(sc), blocks(sk), blocks(phi), blocks(N), blocks(T), blocks(s)
    # sigma_xz := -(kinetic xz + contact zx) (docs/analysis.md), sigma_zz = kinetic zz + contact zz.
    mu = -(sk[:, 4] + sc[:, 6]) / (sk[:, 2] + sc[:, 8])
    f0 = N[:, 0] + N[:, 1] + N[:, 2]
    proxy = 0.4 * (anisotropy(phi, kind="c") + anisotropy(N, f0, "n") + 1.5 * anisotropy(T, f0, "t"))
    return s, mu, proxy, z[k]


def fig4(data, path):
    run_of, sel, ok = record_masks(data)
    theta_max = float(data.options.get("theta_max", 0.1))
    m = ok & (data.rec["Theta"] < theta_max) & np.isfinite(data.rec["mu_fabric"])
    if not m.any():
        return "no records with a fabric"
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    sc = ax1.scatter(data.rec["mu"][m], data.rec["mu_fabric"][m], c=data.rec["Theta"][m], norm=LogNorm(), s=10,
                     cmap="viridis")
    lim = [0, max(data.rec["mu"][m].max(), data.rec["mu_fabric"][m].max()) * 1.05]
    ax1.plot(lim, lim, "k-", lw=1)
    ax1.set_xlabel(r"$\mu$")
    ax1.set_ylabel(r"$\frac{2}{5}(a_c + a_n + \frac{3}{2} a_t)$")
    fig.colorbar(sc, ax=ax1, label=r"$\Theta$")
    # Weak, moderate and strong vibration: the reference set's vibrated runs by Theta0.
    vib = [i for i in np.where(data.reference & data.vibrated)[0] if np.isfinite(data.runs["Theta0"][i])]
    vib.sort(key=lambda i: data.runs["Theta0"][i])
    picks = [vib[0], vib[len(vib) // 2], vib[-1]] if len(vib) >= 3 else vib
    for colour, i in zip(("tab:blue", "tab:purple", "tab:pink"), picks):
        series = strain_series(data, i, strain_window=0.25)
        if series is None:
            continue
        s, mu, proxy, zk = series
        label = f"$\\Gamma$ = {data.runs['gamma'][i]:g}, $\\tilde A$ = {data.runs['amplitude'][i]:g} (z = {zk:g} d)"
        ax2.plot(s, mu, "-", color=colour, lw=1, label=label + r": $\mu$")
        ax2.plot(s, proxy, "--", color=colour, lw=1, label="fabric")
    ax2.set_xlabel(r"strain $\gamma$")
    ax2.set_ylabel(r"$\mu$ (solid), $\frac{2}{5}(a_c + a_n + \frac{3}{2} a_t)$ (dashed)")
    ax2.legend(fontsize=6)
    fig.suptitle(f"Fig. 4: stress and fabric ({int(m.sum())} records with $\\Theta$ < {theta_max:g}; "
                 "right: windows of strain 0.25)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return None


def fig5(data, path):
    run_of, sel, ok = record_masks(data)
    rec = data.rec
    I_f = float(data.options.get("fabric_I", 1e-4))
    window = float(data.options.get("fabric_window", 0.2))
    near = ok & (np.abs(rec["I"] / I_f - 1) <= window)
    used = ok & (rec["mu"] >= float(data.options.get("mu_min", 0.1))) & data.vibrated[run_of]
    names = (("a_c", "x", "tab:red", 1.0 / 6.0), ("a_n", "o", "k", 0.4), ("a_t", "s", "tab:blue", 0.4))
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for name, mk, colour, alpha in names:
        style = dict(marker=mk, color=colour, ls="none", ms=4, mfc="none" if mk != "x" else colour)
        if near.any():
            th = rec["Theta"][near]
            axes[0, 0].loglog(th, rec[name][near], label=name, **style)
            axes[0, 1].semilogy(rec["mu"][near], rec[name][near], **style)
            t = np.geomspace(th.min(), th.max(), 20)
            anchor = np.exp(np.mean(np.log(rec[name][near]) + alpha * np.log(th)))
            axes[0, 0].loglog(t, anchor * t ** (-alpha), "-", color=colour, lw=1)
        if used.any():
            axes[1, 0].loglog(rec["I"][used], rec[name][used], **style)
            axes[1, 1].loglog(rec["I"][used], rec[name][used] * rec["Theta"][used] ** alpha,
                              label=f"{name} $\\Theta^{{{alpha:.3g}}}$", **style)
    if not near.any():
        axes[0, 0].text(0.5, 0.5, f"no record at I = {I_f:g} +- {100 * window:g}%", transform=axes[0, 0].transAxes,
                        ha="center")
    axes[0, 0].set_xlabel(r"$\Theta$")
    axes[0, 0].set_title(f"I = {I_f:g} +- {100 * window:g}% ({int(near.sum())} records); lines: "
                         r"$\Theta^{-1/6}$, $\Theta^{-2/5}$", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].set_xlabel(r"$\mu$")
    axes[1, 0].set_xlabel(r"$I$")
    axes[1, 1].set_xlabel(r"$I$")
    axes[1, 1].legend(fontsize=7)
    for ax in axes.flat:
        ax.set_ylabel("anisotropy")
    lo, hi = axes[0, 0].get_xlim()
    if lo > 0 and hi / lo < 10:  # Theta within a decade: a few plain labels, not overlapping minor-tick labels
        axes[0, 0].xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
        axes[0, 0].xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%.3g"))
        axes[0, 0].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0, 1].xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    fig.suptitle(f"Fig. 5: fabric anisotropies ($\\mu_g$ = {data.friction:g}; bottom: vibrated records with "
                 r"$\mu \geq \mu_{min}$)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return None


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaign", help="campaign directory (index.csv and the points)")
    parser.add_argument("--out", default="docs/figures", help="directory of the figures (default docs/figures)")
    parser.add_argument("--prefix", default="paper", help="file names PREFIX_fig*.png (default paper)")
    parser.add_argument("--tremor", default=None, help="tremor binary (default: build/openmp/tremor, else PATH)")
    parser.add_argument("--no-collapse", action="store_true", help="use the campaign's collapse.h5 as it is")
    args, collapse_options = parser.parse_known_args(argv[1:])
    if not os.path.isdir(args.campaign):
        print(f"paper_figures.py: {args.campaign}: no such campaign directory", file=sys.stderr)
        return 2
    if not args.no_collapse:
        here = os.path.dirname(os.path.abspath(__file__))
        tremor = args.tremor or next((p for p in (os.path.join(here, "..", "build", "openmp", "tremor"),)
                                      if os.path.isfile(p)), "tremor")
        command = [tremor, "collapse", args.campaign, "--json"] + collapse_options
        result = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if result.returncode != 0:
            print(f"paper_figures.py: {' '.join(command)} failed ({result.returncode}):\n{result.stderr}",
                  file=sys.stderr)
            return 1
    elif collapse_options:
        print(f"paper_figures.py: options {collapse_options} need tremor collapse (without --no-collapse)",
              file=sys.stderr)
        return 2
    try:
        data = Data(args.campaign)
    except (OSError, KeyError, tremor_io.TremorFileError) as e:
        print(f"paper_figures.py: {e}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    for name, draw in (("fig1b", fig1b), ("fig2", fig2), ("fig3", fig3), ("fig4", fig4), ("fig5", fig5)):
        path = os.path.join(args.out, f"{args.prefix}_{name}.png")
        why = draw(data, path)
        print(f"{path}: " + ("written" if why is None else f"not drawn: {why}"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

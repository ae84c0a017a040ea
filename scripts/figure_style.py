"""The look shared by Tremor's figures (scripts/plot_*.py): sizes that read on a projector,
symbols as matplotlib mathtext, and log axes whose ticks read as powers of ten.

Imported by the plot scripts from their own directory (the source tree's scripts/, or
share/tremor/ of an installed Tremor); needs matplotlib and numpy only.
"""
import matplotlib
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import (FuncFormatter, LogFormatterMathtext, LogLocator, MaxNLocator, NullFormatter,
                               NullLocator, ScalarFormatter)

# Mathtext for the quantities the figures show; one spelling for every script.
THETA = r"$\Theta$"
THETA_DEF = r"$\Theta = \rho\,T_{yy}/\sigma_{zz}$"
I = r"$I$"
I_DEF = r"$I = \dot{\gamma}\,d\,\sqrt{\rho/\sigma_{zz}}$"
MU = r"$\mu$"
MU_DEF = r"$\mu = \langle\sigma_{xz}/\sigma_{zz}\rangle$"
MU_FABRIC = r"$\frac{2}{5}(a_c + a_n + \frac{3}{2}a_t)$"
MU_WALL = r"$\mu_w$"
Z = r"$z/d$"
U_X = r"$u_x$ [$d/\tau$]"
GAMMA = r"$\Gamma$"


def inside_gap(z, layer_thickness, gap):
    """The layers that `tremor analyze` counts as inside the gap (docs/analysis.md, "Layers"):
    those lying fully within [0, H]; a layer cut by a wall is left out of the figures."""
    z = np.asarray(z, dtype=float)
    h = float(layer_thickness)
    return (z - 0.5 * h >= -1e-9 * h) & (z + 0.5 * h <= gap + 1e-9 * h)


def use():
    """Font and line sizes for slides (about 1.3 times matplotlib's defaults)."""
    matplotlib.rcParams.update({
        "font.size": 12, "axes.titlesize": 12, "axes.labelsize": 13, "legend.fontsize": 9.5,
        "xtick.labelsize": 11, "ytick.labelsize": 11, "lines.linewidth": 1.6, "lines.markersize": 6,
        "errorbar.capsize": 2, "legend.framealpha": 0.85, "savefig.dpi": 150,
    })


def log_axis(ax, which="y"):
    """Puts `which` ("x" or "y") of `ax` on a log scale with readable ticks. Call it once the
    data are drawn. Over two decades or more: powers of ten, 10^k in mathtext
    (LogFormatterMathtext); over less, 2 and 5 x 10^k labelled too (1.5, 2, 3, 5, 7 x 10^k
    below 0.7 decades), so that an axis never shows a single label; below 0.3 decades, evenly
    spaced ticks with one common factor 10^k. Where the whole axis lies within 0.01 .. 10^4,
    the labels are plain numbers (20, not 2 x 10^1)."""
    (ax.set_yscale if which == "y" else ax.set_xscale)("log")
    lo, hi = ax.get_ylim() if which == "y" else ax.get_xlim()
    log_ticks(ax.yaxis if which == "y" else ax.xaxis, lo, hi)


def log_colorbar(colorbar):
    """The ticks of log_axis on a colorbar of a LogNorm."""
    log_ticks(colorbar.ax.yaxis, colorbar.norm.vmin, colorbar.norm.vmax)


def log_ticks(axis, lo, hi):
    """Locators and formatters of log_axis for an axis that shows lo .. hi."""
    decades = np.log10(hi / lo) if lo > 0 and hi > lo else np.inf
    plain = lo >= 0.01 and hi <= 1e4
    label = FuncFormatter(plain_number if plain else power_of_ten)
    if decades < 0.3:
        axis.set_major_locator(MaxNLocator(5))
        formatter = ScalarFormatter(useMathText=True)
        formatter.set_powerlimits((-2, 4))
        axis.set_major_formatter(formatter)
        axis.set_minor_locator(NullLocator())
        return
    if decades < 0.7:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 1.5, 2.0, 3.0, 5.0, 7.0)))
        axis.set_major_formatter(label)
    elif decades < 2:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(label)
    else:
        axis.set_major_locator(LogLocator(base=10, numticks=10))
        axis.set_major_formatter(label if plain else LogFormatterMathtext())
    axis.set_minor_locator(LogLocator(base=10, subs=np.arange(2.0, 10.0), numticks=100))
    axis.set_minor_formatter(NullFormatter())


def plain_number(value, _position=None):
    """A log tick as a plain number (0.05, 20, 100)."""
    return f"{value:g}" if value > 0 else ""


def power_of_ten(value, _position=None):
    """A log tick as mathtext: 10^k, or m x 10^k between powers of ten (matplotlib's own
    formatter writes those as 10^{-2.30})."""
    if not value > 0:
        return ""
    exponent = int(np.floor(np.log10(value) + 1e-9))
    mantissa = value / 10.0**exponent
    if abs(mantissa - round(mantissa)) < 1e-6:
        mantissa = round(mantissa)
    if mantissa == 1:
        return rf"$10^{{{exponent}}}$"
    return rf"${mantissa:g}\times10^{{{exponent}}}$"


def linear_axis(ax, which="y"):
    """Tick labels of a linear axis as the values themselves: no offset ("+1" over labels of
    0.0005), and a common factor 10^k shown once at the axis end (mathtext) when the values are
    below 10^-2 or above 10^4."""
    ax.ticklabel_format(axis=which, style="sci", scilimits=(-2, 4), useMathText=True, useOffset=False)


def legend(ax, **options):
    """ax.legend(**options) when something in `ax` has a label (matplotlib warns otherwise)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**options)


def marker_key(filled=None, open_=None, walls=None, color="0.25"):
    """Legend handles that say what the symbols mean: a filled circle (`filled`), an open one
    (`open_`) and the grey lines of the walls (`walls`); None leaves one out."""
    handles = []
    if filled:
        handles.append(Line2D([], [], ls="none", marker="o", color=color, mfc=color, label=filled))
    if open_:
        handles.append(Line2D([], [], ls="none", marker="o", color=color, mfc="none", label=open_))
    if walls:
        handles.append(Line2D([], [], color="0.6", lw=1.0, label=walls))
    return handles


def num(value, digits=3):
    """A number for a label: `digits` significant digits; below 10^-3 or from 10^5 on, as
    m x 10^k in mathtext (1.2e-05 -> 1.2 x 10^-5, 0.0001 -> 10^-4)."""
    value = float(value)
    if value == 0 or not np.isfinite(value) or 1e-3 <= abs(value) < 1e5:
        text = f"{value:.{digits}g}"
        return f"{float(text):.0f}" if "e" in text else text  # 2.26e+03 -> 2260
    mantissa, exponent = f"{value:.{digits - 1}e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    power = rf"10^{{{int(exponent)}}}"
    return rf"${power}$" if mantissa == "1" else rf"${mantissa}\times{power}$"

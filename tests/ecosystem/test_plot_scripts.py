"""The plot scripts (scripts/plot_*.py) read their files through tremor_io: each is run on real
files of the tiny campaign (TREMOR_TINY_CAMPAIGN; `tremor collapse` run here for collapse.h5)
or, for validation.h5, on a file laid out as `tremor validate-model` writes it, and must
write its figures."""
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

SOURCE = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TREMOR = os.environ.get("TREMOR_EXECUTABLE", "tremor")
CAMPAIGN = os.environ.get("TREMOR_TINY_CAMPAIGN", "")
PYTHON = os.environ.get("PYTHON", "/usr/bin/python3")
PNG = b"\x89PNG\r\n\x1a\n"


def script(name, *args):
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the scripts find tremor_io in the source tree themselves
    return subprocess.run([PYTHON, os.path.join(SOURCE, "scripts", name), *map(str, args)], capture_output=True,
                          text=True, env=env)


def points():
    dirs = sorted(os.path.join(CAMPAIGN, d) for d in os.listdir(CAMPAIGN)
                  if os.path.isfile(os.path.join(CAMPAIGN, d, "analysis.h5")))
    assert len(dirs) == 2, dirs
    return dirs


def test_plot_profiles(tmp_path):
    d = points()[1]  # the vibrated point
    out = tmp_path / (os.path.basename(d) + ".png")
    r = script("plot_profiles.py", os.path.join(d, "analysis.h5"), out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == PNG
    r = script("plot_profiles.py", os.path.join(points()[0], "run.h5"), tmp_path / "x.png")
    assert r.returncode == 1 and "format is 'tremor-run', expected 'tremor-analysis'" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def collapse_h5(tmp_path_factory):
    """plot_collapse.py on the collapse.h5 of the tiny campaign, from `tremor collapse` (which reads
    its index.csv, whose point names hold a quoted comma and doubled quotes)."""
    work = tmp_path_factory.mktemp("collapse") / "campaign"
    shutil.copytree(CAMPAIGN, work)
    assert '"""tiny, one"""' in (work / "index.csv").read_text()
    r = subprocess.run([TREMOR, "collapse", str(work)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    figures = work / "figures"
    return script("plot_collapse.py", work / "collapse.h5", figures), figures


def test_plot_collapse_reads_the_file(collapse_h5):
    r, figures = collapse_h5
    # The first figure needs /runs, /records, /options and /collapse.
    assert (figures / "collapse_fig2.png").read_bytes()[:8] == PNG, r.stderr


def test_plot_collapse_every_figure_of_a_two_point_campaign(collapse_h5):
    # Too few points for most fits: the figures are still drawn, without the fits (and without
    # log scales on axes that have no data).
    r, figures = collapse_h5
    assert r.returncode == 0, r.stderr
    for name in ("1b", "2", "3", "4", "5"):
        assert (figures / f"collapse_fig{name}.png").read_bytes()[:8] == PNG, name


def figure_style():
    import sys
    sys.path.insert(0, os.path.join(SOURCE, "scripts"))
    import figure_style as style
    return style


def test_log_ticks_are_readable():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    style = figure_style()

    def labels(lo, hi, which="y"):
        fig, ax = plt.subplots()
        ax.plot([1, 2], [lo, hi]) if which == "y" else ax.plot([lo, hi], [1, 2])
        style.log_axis(ax, which)
        fig.canvas.draw()
        text = [t.get_text() for t in (ax.get_yticklabels() if which == "y" else ax.get_xticklabels())]
        lim = ax.get_ylim() if which == "y" else ax.get_xlim()
        plt.close(fig)
        return [t for t, v in zip(text, (ax.get_yticks() if which == "y" else ax.get_xticks()))
                if t and lim[0] <= v <= lim[1]]

    # Three decades: powers of ten only. One decade: 2 and 5 x 10^k too, never 10^{-2.30}.
    assert labels(2e-6, 3e-3) == [r"$\mathdefault{10^{-5}}$", r"$\mathdefault{10^{-4}}$", r"$\mathdefault{10^{-3}}$"]
    one = labels(1.5e-3, 1.4e-2)
    assert r"$2\times10^{-3}$" in one and r"$5\times10^{-3}$" in one and r"$10^{-2}$" in one, one
    assert not any("." in t.split("^")[-1] for t in one), one
    # Within 0.01 .. 10^4, plain numbers; a narrow range still gets several labels.
    assert labels(10, 100, "x") == ["10", "20", "50", "100"]
    assert len(labels(0.03, 0.08)) >= 2
    assert style.num(1e-4) == "$10^{-4}$" and style.num(3.58e-5) == r"$3.58\times10^{-5}$"
    assert style.num(2260) == "2260" and style.num(0.0503) == "0.0503"


def test_the_figures_leave_out_layers_cut_by_a_wall():
    style = figure_style()
    z = np.arange(-2.0, 12.0)  # layer centres, h = 1, gap 9.77: z = 1 .. 9 lie fully inside
    np.testing.assert_array_equal(np.flatnonzero(style.inside_gap(z, 1.0, 9.77)), np.arange(3, 12))
    # The analysis's bulk layers are those inside the gap but the first and last.
    for d in points():
        with h5py.File(os.path.join(d, "analysis.h5"), "r") as f:
            zz, bulk = f["profiles/z"][()], f["profiles/bulk"][()].astype(bool)
            g = f["global"].attrs
            inside = np.flatnonzero(style.inside_gap(zz, g["layer_thickness"], g["gap"]))
        np.testing.assert_array_equal(np.flatnonzero(bulk), inside[1:-1] if len(inside) > 2 else [])


def test_plot_validation(tmp_path):
    path = tmp_path / "validation.h5"
    z = np.array([1.5, 2.5, 3.5])
    with h5py.File(path, "w") as f:  # as write_validation_file (src/model_validation/validation.cpp) lays it out
        f.attrs["format"] = "tremor-validation"
        f.attrs["format_version"] = 1
        for k, (name, ok) in enumerate((("p0000_a", True), ("p0001_b", False))):
            g = f.create_group(f"points/{name}")
            for key, value in (("point", k), ("held_out", 1), ("ok", int(ok)), ("gamma", 10.0), ("amplitude", 0.1),
                               ("wall_speed", 0.5), ("mu_wall_dem", 0.3), ("mu_wall_model", 0.31),
                               ("theta_rms_log_error", 0.2)):
                g.attrs[key] = value
            g.attrs["message"] = "ok" if ok else "I_wall outside F's range"
            g["z"], g["theta_dem"], g["theta_dem_error"] = z, [1e-3, 5e-4, 2e-4], [1e-4, 5e-5, 2e-5]
            g["u_dem"], g["u_dem_error"] = [0.1, 0.2, 0.3], [0.01, 0.01, 0.01]
            if ok:
                g["model_z"], g["model_theta"], g["model_velocity"] = z, [9e-4, 5e-4, 3e-4], [0.1, 0.2, 0.3]
        f.create_dataset("point_order", data=["p0000_a", "p0001_b"], dtype=h5py.string_dtype())
    out = tmp_path / "validation.png"
    r = script("plot_validation.py", path, out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == PNG

"""tremor_io against real Tremor files (a tiny campaign run by the tremor executable: the
eco_tiny_campaign ctest fixture, TREMOR_TINY_CAMPAIGN) and against damaged or hand-made
ones. Every value tremor_io returns is compared with what h5py reads from the same file.

    TREMOR_TINY_CAMPAIGN=DIR python3 -m pytest python/tests
"""
import os
import re

import h5py
import numpy as np
import pytest

import tremor_io
from tremor_io import FULL, SYMMETRIC, VECTOR, Quantity, TremorFileError

CAMPAIGN = os.environ.get("TREMOR_TINY_CAMPAIGN", "")


def text(value):
    """An attribute as h5py gives it (bytes for a fixed-length string) as str."""
    return value.decode() if isinstance(value, bytes) else value


@pytest.fixture(scope="module")
def campaign():
    if not os.path.isfile(os.path.join(CAMPAIGN, "index.csv")):
        pytest.fail(f"TREMOR_TINY_CAMPAIGN={CAMPAIGN!r} holds no index.csv (the eco_tiny_campaign fixture makes it)")
    return tremor_io.load_campaign(CAMPAIGN)


@pytest.fixture(scope="module")
def point_dir(campaign):
    return campaign[1].dir  # the vibrated point


def test_version_matches_the_project():
    expected = os.environ.get("TREMOR_VERSION")
    if expected:
        assert tremor_io.__version__ == expected
    pyproject = os.path.join(os.path.dirname(__file__), "..", "pyproject.toml")
    if os.path.isfile(pyproject):
        assert re.search(r'^version = "([^"]+)"', open(pyproject).read(), re.M).group(1) == tremor_io.__version__


def test_quantity_keeps_metadata_only_on_the_whole_array():
    q = Quantity(np.arange(6.0).reshape(2, 3), unit="kn d", components=VECTOR, name="/thermo/force_top")
    assert q.unit == "kn d" and q.components == VECTOR
    np.testing.assert_array_equal(q.component("z"), [2.0, 5.0])
    for derived in (q * 2, q + q, q[0], q[:, 1], np.sqrt(q), q.sum(axis=0)):
        assert type(derived) is np.ndarray  # a unit would be wrong after arithmetic
    assert isinstance(q.mean(), float)
    with pytest.raises(KeyError, match="no component 'w'; it has x, y, z"):
        q.component("w")
    with pytest.raises(KeyError, match="has no components"):
        Quantity([1.0, 2.0], name="t").component("x")


def test_load_run_thermo_and_parameters(point_dir):
    run = tremor_io.load_run(point_dir)
    with h5py.File(os.path.join(point_dir, "run.h5"), "r") as f:
        assert run.attrs["format"] == "tremor-run"
        assert run.format_version == f.attrs["format_version"]
        assert set(run.thermo) == set(f["thermo"])
        for name, ds in f["thermo"].items():
            np.testing.assert_array_equal(run.thermo[name], ds[()])
            assert run.thermo[name].unit == text(ds.attrs["unit"])
            assert run.thermo[name].description == ds.attrs["description"]
        assert run.parameters_toml == f["parameters/toml"].asstr()[()]
    assert run.thermo["time"].unit == "tau"
    assert run.thermo["force_top"].components == VECTOR
    assert run.thermo["mu_wall"].components is None
    np.testing.assert_array_equal(run.thermo["force_top"].component("x"), np.asarray(run.thermo["force_top"])[:, 0])
    assert run.parameters["grains"]["count"] == 40
    assert run.parameters["drive"]["gamma"] == 10.0
    assert run.shear.any() and not run.shear.all()
    assert np.all(np.asarray(run.thermo["phase"])[run.shear] == 1)


def test_load_run_observables(point_dir):
    run = tremor_io.load_run(point_dir)
    o = run.samples
    with h5py.File(os.path.join(point_dir, "run.h5"), "r") as f:
        for path in ("layers/velocity", "layers/stress_contact", "bulk/temperature", "walls/force_top", "time",
                     "layers/z", "layers/count"):
            np.testing.assert_array_equal(o[path], f["samples/" + path][()])
            assert o[path].unit == text(f["samples/" + path].attrs["unit"])
        assert o.attrs["layers"] == f["samples"].attrs["layers"]
        assert "observables" not in f  # H5MD's reserved name
    assert run.observables is o  # the name of format 1
    assert o["layers/velocity"].unit == "d tau-1"
    assert o["layers/velocity"].components == VECTOR
    assert o["layers/temperature"].components == SYMMETRIC
    assert o["layers/stress_contact"].components == FULL
    assert o["layers"]["stress_contact"].component("zx").shape == o["layers/count"].shape
    assert o["layers/count"].components is None
    with pytest.raises(KeyError, match="has no 'nothing'"):
        o["nothing"]


def test_load_run_snapshots(point_dir):
    run = tremor_io.load_run(point_dir)
    snaps = run.snapshots
    assert len(snaps) == 5
    start_step, start_time = run.shear_start
    assert start_step > 0 and start_time > 0  # the preparation came first, on the same clock
    np.testing.assert_array_equal(snaps.step, start_step + np.array([0, 100, 200, 300, 400]))
    assert snaps.boundary == ["periodic", "periodic", "none"]
    last = snaps.frame(-1)
    with h5py.File(os.path.join(point_dir, "run.h5"), "r") as f:
        p = f["particles/all"]
        for name in ("position", "velocity", "omega", "radius", "id", "species"):
            np.testing.assert_array_equal(last[name], p[name + "/value"][4])
        assert last["position"].unit == text(p["position/value"].attrs["unit"])
    assert last["position"].components == VECTOR and last["step"] == start_step + 400
    assert np.all(np.diff(snaps.ids) > 0)
    assert set(np.unique(snaps.species)) == {0, 1, 2}
    with pytest.raises(IndexError, match="snapshot 5 of 5"):
        snaps.frame(5)


def test_load_run_contacts(point_dir):
    contacts = tremor_io.load_run(point_dir).contacts
    assert len(contacts) == 3  # shear steps 0, 200, 400 (output.contacts_every = 200)
    last = contacts.frame(-1)
    with h5py.File(os.path.join(point_dir, "run.h5"), "r") as f:
        n = int(f["contacts/count/value"][2])
        np.testing.assert_array_equal(last["pair"], f["connectivity/contacts/value"][2, :n])
        np.testing.assert_array_equal(last["branch"], f["contacts/branch/value"][2, :n])
        assert last["step"] == f["connectivity/contacts/step"][2]
    assert last["force_normal"].unit == "kn d" and last["force_normal"].components == VECTOR
    assert last["overlap"].shape == (n,) and np.all(np.asarray(last["overlap"]) > 0)
    with pytest.raises(IndexError, match="contact frame 3 of 3"):
        contacts.frame(3)


def test_one_step_and_one_clock(point_dir):
    run = tremor_io.load_run(point_dir)
    assert run.format_version >= 2
    step, time = np.asarray(run.thermo["step"]), np.asarray(run.thermo["time"])
    assert np.all(np.diff(step) > 0) and np.all(np.diff(time) > 0)
    last_prep = np.flatnonzero(~run.shear)[-1]
    assert run.shear_start == (step[last_prep], time[last_prep])
    on_thermo = dict(zip(step.tolist(), time.tolist()))
    for s, t in zip(np.asarray(run.observables["step"]), np.asarray(run.observables["time"])):
        if s in on_thermo:
            assert t == on_thermo[s]


# The source tree's tests/fixtures (TREMOR_FIXTURES where the tests run from a copy).
FORMAT1 = os.path.join(os.environ.get("TREMOR_FIXTURES") or os.path.join(os.path.dirname(__file__), "..", "..",
                                                                         "tests", "fixtures"), "run_format1")


def test_format1_file_is_read_on_one_clock():
    # Written by Tremor before format 2: its samples and snapshots counted from the shear start.
    run = tremor_io.load_run(FORMAT1)
    assert run.format_version == 1
    with h5py.File(os.path.join(FORMAT1, "run.h5"), "r") as f:
        phase = f["thermo/phase"][()]
        last_prep = np.flatnonzero(phase == 0)[-1]
        start = (int(f["thermo/step"][last_prep]), float(f["thermo/time"][last_prep]))
        assert run.shear_start == start
        np.testing.assert_array_equal(run.observables["step"], f["observables/step"][()] + start[0])
        np.testing.assert_array_equal(run.observables["time"], f["observables/time"][()] + start[1])
        np.testing.assert_array_equal(run.snapshots.step, f["particles/all/position/step"][()] + start[0])
        np.testing.assert_array_equal(run.thermo["time"][phase == 1], f["thermo/time"][()][phase == 1] + start[1])
    assert np.all(np.diff(np.asarray(run.thermo["time"])) > 0)
    assert np.all(np.diff(np.asarray(run.snapshots.time)) > 0)
    assert run.observables["time"].unit == "tau"


def test_packing_and_final(point_dir):
    run = tremor_io.load_run(point_dir)
    for packing in (run.packing(), run.final(), tremor_io.load_packing(os.path.join(point_dir, "final.h5"))):
        assert packing.L == 5.0
        assert len(packing.grains["id"]) == run.snapshots.grains
        assert packing.grains["position"].components == VECTOR
        assert packing.free.sum() == 40
        assert "z_top" in packing.walls


def test_load_analysis(point_dir):
    a = tremor_io.load_analysis(point_dir)
    with h5py.File(os.path.join(point_dir, "analysis.h5"), "r") as f:
        theta, theta_error = a.profile("Theta")
        np.testing.assert_array_equal(theta, f["profiles/Theta"][()])
        np.testing.assert_array_equal(theta_error, f["profiles/Theta_error"][()])
        assert theta.unit == text(f["profiles/Theta"].attrs["unit"])
        assert a.global_["mu_wall"] == f["global"].attrs["mu_wall"]
        assert a.window["samples"] == f["window"].attrs["samples"]
        np.testing.assert_array_equal(a.z, f["profiles/z"][()])
        np.testing.assert_array_equal(a.bulk, f["profiles/bulk"][()].astype(bool))
        assert set(a.fits) == set(f["fits"])
    assert a.profile("u_x")[0].unit == "d/tau"
    temperature, _ = a.profile("temperature")
    assert temperature.components == SYMMETRIC
    assert a.profile("stress_contact")[0].components == FULL
    with pytest.raises(KeyError, match="no profile 'nope'"):
        a.profile("nope")


def test_load_campaign(campaign):
    assert campaign.keys == ["name", "drive.gamma", "drive.amplitude"]
    assert len(campaign) == 2 and campaign.counts()["done"] == 2
    # index.csv quotes these names (a comma, double quotes): RFC 4180 read back exactly.
    assert campaign[0].values == {"name": "tiny, one", "drive.gamma": 0.0, "drive.amplitude": 0.0}
    assert campaign[1].values["name"] == 'tiny "two"'
    assert campaign[1].text["drive.amplitude"] == "0.05"
    np.testing.assert_array_equal(campaign.values("drive.gamma"), [0.0, 10.0])
    mu = campaign.global_values("mu_wall")
    assert mu.shape == (2,)
    assert mu[1] == tremor_io.load_analysis(campaign[1].dir).global_["mu_wall"]
    assert campaign[0].run().parameters["drive"]["gamma"] == 0.0
    assert "tiny" in campaign.campaign_toml


def test_bad_files_are_refused_with_the_path(tmp_path):
    with pytest.raises(FileNotFoundError, match=re.escape(str(tmp_path / "run.h5"))):
        tremor_io.load_run(tmp_path)
    (tmp_path / "run.h5").write_text("not HDF5\n")
    with pytest.raises(TremorFileError, match="run.h5: not an HDF5 file"):
        tremor_io.load_run(tmp_path)
    with h5py.File(tmp_path / "analysis.h5", "w") as f:
        f.attrs["format"] = "tremor-run"
    with pytest.raises(TremorFileError, match="format is 'tremor-run', expected 'tremor-analysis'"):
        tremor_io.load_analysis(tmp_path)
    with pytest.raises(FileNotFoundError, match="index.csv: no such file"):
        tremor_io.load_campaign(tmp_path)


def test_index_csv_rfc4180(tmp_path):
    # A quoted comma, doubled quotes, and a line break inside a quoted field (a TOML array).
    good = 'point,dir,status,name,drive.gamma\r\n0,p0,done,"""a, b""",3.0\n1,p1,pending,"[""x"",\n""y""]",10\n'
    (tmp_path / "index.csv").write_text(good, newline="")
    c = tremor_io.load_campaign(tmp_path)
    assert [p.values["name"] for p in c] == ["a, b", ["x", "y"]]
    assert [p.values["drive.gamma"] for p in c] == [3.0, 10]
    assert c.counts() == {"pending": 1, "running": 0, "done": 1, "failed": 0}
    assert c.done == [c[0]]
    (tmp_path / "index.csv").write_text("point,dir,status,name\n0,p0,done,a,b\n")
    with pytest.raises(TremorFileError, match="index.csv: line 2: 5 fields, the header has 4"):
        tremor_io.load_campaign(tmp_path)
    (tmp_path / "index.csv").write_text("point,dir,status\n0,p0,finished\n")
    with pytest.raises(TremorFileError, match="status 'finished' is not one of"):
        tremor_io.load_campaign(tmp_path)
    (tmp_path / "index.csv").write_text("point,dir,status,seed\n0,p0,done,[1\n")
    with pytest.raises(TremorFileError, match="point row 1, seed: not valid TOML"):
        tremor_io.load_campaign(tmp_path)

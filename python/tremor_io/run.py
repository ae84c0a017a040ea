"""run.h5 (thermo, layer samples, H5MD snapshots), packing.h5 and final.h5 (docs/output.md)."""
import os

import numpy as np

from ._arrays import Quantity, VECTOR
from ._h5 import Group, TremorFileError, attributes, decode, open_file, quantity, read_group

try:
    import tomllib as _toml
except ImportError:  # Python < 3.11
    try:
        import tomli as _toml
    except ImportError:
        _toml = None

GRAIN_TYPES = {0: "bottom wall", 1: "top wall", 2: "free"}


def _file_in(path, name):
    """`path` itself if it is a file, else path/name."""
    path = os.fspath(path)
    return path if os.path.isfile(path) else os.path.join(path, name)


def parse_toml(text, source):
    if _toml is None:
        raise RuntimeError(f"{source}: reading TOML needs Python >= 3.11 (tomllib) or the tomli module")
    try:
        return _toml.loads(text)
    except Exception as e:  # tomllib.TOMLDecodeError
        raise TremorFileError(f"{source}: not valid TOML: {e}") from None


class Snapshots:
    """The H5MD particle snapshots of a run.h5 (/particles/all), read one at a time.

    ``step``, ``time`` [S] and ``edges`` [S][3] (L, L, gap) are in memory; ``frame(k)`` reads
    snapshot k (negative from the end) as a dict of Quantity: position, velocity, omega [N][3],
    radius, id, species [N] (0 bottom wall, 1 top wall, 2 free)."""

    ELEMENTS = ("position", "velocity", "omega", "radius", "id", "species")

    def __init__(self, path, h5, clock=(0, 0.0)):
        self.path = path
        p = h5["particles/all"]
        # clock: what a format-1 file's shear-phase steps and times lack (Run._shear_start).
        self.step = _shifted(quantity(p["position/step"], "step"), clock[0])
        self.time = _shifted(quantity(p["position/time"], "time"), clock[1])
        self.edges = quantity(p["box/edges/value"], "edges")
        self.boundary = decode(p["box"].attrs["boundary"])
        self.grains = int(p["position/value"].shape[1])
        self.ids = p["id/value"][0] if len(self.step) else np.zeros(0, dtype=np.int32)
        self.species = p["species/value"][0] if len(self.step) else np.zeros(0, dtype=np.int32)

    def __len__(self):
        return len(self.step)

    def frame(self, k):
        n = len(self)
        index = k + n if k < 0 else k
        if not 0 <= index < n:
            raise IndexError(f"{self.path}: snapshot {k} of {n}")
        with open_file(self.path) as f:
            p = f["particles/all"]
            out = {}
            for name in self.ELEMENTS:
                d = p[name + "/value"]
                out[name] = Quantity(d[index], unit=decode(d.attrs.get("unit", "")),
                                     components=VECTOR if d.ndim == 3 else None,
                                     description=decode(d.attrs.get("description", "")), name=d.name)
            out["step"] = int(self.step[index])
            out["time"] = float(self.time[index])
            out["edges"] = self.edges[index]
            return out

    def __repr__(self):
        return f"Snapshots({len(self)} of {self.grains} grains in {self.path})"


def _shifted(q, offset):
    """Quantity `q` plus `offset`, keeping its metadata (q itself when offset is 0)."""
    if not offset:
        return q
    return Quantity(np.asarray(q) + offset, unit=q.unit, components=q.components, description=q.description,
                    name=q.name)


class Contacts:
    """The per-contact frames of a run.h5 (output.contacts_every: /connectivity/contacts and
    /contacts), read one at a time. ``step``, ``time`` and ``count`` [F] are in memory;
    ``frame(k)`` reads frame k (negative from the end) as a dict of Quantity, each of the
    frame's count rows: pair [n][2] (permanent ids, lower first), force_normal,
    force_tangential, branch [n][3] and overlap [n]."""

    ELEMENTS = ("force_normal", "force_tangential", "branch", "overlap")

    def __init__(self, path, h5):
        self.path = path
        self.step = quantity(h5["connectivity/contacts/step"], "step")
        self.time = quantity(h5["connectivity/contacts/time"], "time")
        self.count = quantity(h5["contacts/count/value"], "count")

    def __len__(self):
        return len(self.step)

    def frame(self, k):
        n = len(self)
        index = k + n if k < 0 else k
        if not 0 <= index < n:
            raise IndexError(f"{self.path}: contact frame {k} of {n}")
        rows = int(self.count[index])
        with open_file(self.path) as f:
            pairs = f["connectivity/contacts/value"]
            out = {"pair": Quantity(pairs[index, :rows], description=decode(pairs.attrs.get("description", "")),
                                    name=pairs.name)}
            for name in self.ELEMENTS:
                d = f["contacts/" + name + "/value"]
                stored = d.attrs.get("components")
                out[name] = Quantity(d[index, :rows], unit=decode(d.attrs.get("unit", "")),
                                     components=None if stored is None else decode(stored),
                                     description=decode(d.attrs.get("description", "")), name=d.name)
            out["step"] = int(self.step[index])
            out["time"] = float(self.time[index])
            return out

    def __repr__(self):
        return f"Contacts({len(self)} frames in {self.path})"


class Run:
    """A run directory's run.h5, read into memory (snapshots stay on disk until asked for).

    ``thermo`` and ``samples`` (the layer samples of /samples, /observables in format 1;
    also ``observables``) are Groups of Quantity (each with ``unit`` and, for vectors and
    tensors, ``components``); ``parameters`` is the resolved scene as a dict, and
    ``parameters_toml`` its text; ``snapshots`` is a Snapshots or None, ``contacts`` a
    Contacts (output.contacts_every) or None.

    Every ``step`` counts from the start of the run and every ``time`` is the run's one clock
    (docs/output.md); ``shear_start`` is the (step, time) at which the shear started, None
    before it. A file of format 1, whose samples, snapshots and shear-phase thermo times
    counted from the shear start, is read in the same terms: its shear start is its last
    preparation row."""

    def __init__(self, path):
        self.path = _file_in(path, "run.h5")
        self.dir = os.path.dirname(os.path.abspath(self.path))
        with open_file(self.path, "tremor-run") as f:
            self.attrs = attributes(f)
            self.format_version = int(self.attrs.get("format_version", 0))
            if "parameters/toml" not in f:
                raise TremorFileError(f"{self.path}: missing dataset /parameters/toml")
            self.parameters_toml = f["parameters/toml"].asstr()[()]
            self.thermo = read_group(f["thermo"]) if "thermo" in f else Group(name="/thermo")
            self.shear_start = self._shear_start()
            # Format 1: the samples, snapshots and shear-phase thermo times lack the shear start.
            clock = self.shear_start if self.format_version < 2 and self.shear_start is not None else (0, 0.0)
            if clock != (0, 0.0) and "time" in self.thermo and "phase" in self.thermo:
                shear = np.asarray(self.thermo["phase"]) == 1
                t = self.thermo["time"]
                self.thermo["time"] = Quantity(np.where(shear, np.asarray(t) + clock[1], t), unit=t.unit,
                                               description=t.description, name=t.name)
            # The layer samples: /samples, called /observables in format 1.
            group = "samples" if self.format_version >= 2 else "observables"
            self.samples = read_group(f[group]) if group in f else None
            if self.samples is not None:
                for name, offset in (("step", clock[0]), ("time", clock[1])):
                    if name in self.samples:
                        self.samples[name] = _shifted(self.samples[name], offset)
            self.snapshots = Snapshots(self.path, f, clock) if "particles/all/position/value" in f else None
            self.contacts = Contacts(self.path, f) if "connectivity/contacts/step" in f else None
        self._parameters = None

    @property
    def observables(self):
        """The layer samples (``samples``), by their name in format 1."""
        return self.samples

    def _shear_start(self):
        """(step, time) of the shear start: the root attributes (format 2 on), else the last
        preparation row of /thermo; None before the shear."""
        if "shear_start_step" in self.attrs and "shear_start_time" in self.attrs:
            return int(self.attrs["shear_start_step"]), float(self.attrs["shear_start_time"])
        if self.format_version >= 2 or not {"phase", "step", "time"} <= set(self.thermo):
            return None
        phase = np.asarray(self.thermo["phase"])
        prep = np.flatnonzero(phase == 0)
        if len(prep) == 0 or not np.any(phase == 1):
            return None
        last = prep[-1]
        return int(np.asarray(self.thermo["step"])[last]), float(np.asarray(self.thermo["time"])[last])

    @property
    def parameters(self):
        if self._parameters is None:
            self._parameters = parse_toml(self.parameters_toml, self.path + ":/parameters/toml")
        return self._parameters

    @property
    def shear(self):
        """Boolean mask of the thermo rows of the shear phase (phase == 1)."""
        return np.asarray(self.thermo["phase"]) == 1

    def packing(self):
        return load_packing(os.path.join(self.dir, "packing.h5"))

    def final(self):
        return load_packing(os.path.join(self.dir, "final.h5"))

    def analysis(self):
        from .analysis import load_analysis
        return load_analysis(self.dir)

    def __repr__(self):
        n = len(self.thermo.get("step", ()))
        samples = len(self.samples["time"]) if self.samples is not None and "time" in self.samples else 0
        return (f"Run({self.path}: {n} thermo rows, {samples} samples, "
                f"{len(self.snapshots) if self.snapshots else 0} snapshots)")


def load_run(path):
    """Reads RUN_DIR/run.h5 (or the run.h5 given)."""
    return Run(path)


class Packing:
    """packing.h5, final.h5 or a checkpoint's /packing: ``grains`` (id, type, radius, mass,
    position, velocity, omega, force, torque), ``walls`` (the wall state as a dict),
    ``contacts`` (pair, shear) and the root attributes (L, density, top_mass, ...)."""

    def __init__(self, path, group="/"):
        self.path = os.fspath(path)
        with open_file(self.path) as f:
            g = f[group]
            fmt = decode(g.attrs.get("format", ""))
            if fmt != "tremor-packing":
                raise TremorFileError(f"{self.path}: format of {group} is {fmt!r}, expected 'tremor-packing'")
            self.attrs = attributes(g)
            self.grains = read_group(g["grains"])
            self.walls = attributes(g["walls"])
            self.contacts = read_group(g["contacts"]) if "contacts" in g else Group(name="contacts")
        self.L = float(self.attrs["L"])

    @property
    def free(self):
        return np.asarray(self.grains["type"]) == 2

    def __repr__(self):
        return f"Packing({self.path}: {len(self.grains['id'])} grains, L = {self.L:g})"


def load_packing(path):
    """Reads packing.h5 or final.h5 (a file, or a run directory's packing.h5)."""
    return Packing(_file_in(path, "packing.h5"))

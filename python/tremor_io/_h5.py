"""Opening Tremor's HDF5 files and reading their groups into memory."""
import os

import numpy as np

try:
    import h5py
except ImportError as e:  # not a declared dependency (see pyproject.toml)
    raise ImportError("tremor_io needs h5py: apt install python3-h5py (Debian), or pip install h5py") from e

from ._arrays import Quantity, labels_for


class TremorFileError(ValueError):
    """A file that is not the Tremor file it should be (wrong format, missing object)."""


def decode(value):
    """An attribute value as plain Python: str for strings (fixed or variable length),
    int/float/bool for scalars, lists of those for small arrays, numpy arrays otherwise."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "SO":
            return [decode(v) for v in value.tolist()]
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def attributes(obj):
    return {name: decode(value) for name, value in obj.attrs.items()}


def open_file(path, expected_format=None):
    """Opens `path` read-only; a missing file, a file that is not HDF5 and a file of another
    `format` are refused with the path in the message."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if not h5py.is_hdf5(path):
        raise TremorFileError(f"{path}: not an HDF5 file")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise TremorFileError(f"{path}: cannot be opened (damaged or truncated, or still open for writing: "
                              f"see HDF5_USE_FILE_LOCKING in docs/output.md): {e}") from None
    if expected_format is not None:
        found = decode(f.attrs.get("format", ""))
        if found != expected_format:
            f.close()
            raise TremorFileError(f"{path}: format is {found!r}, expected {expected_format!r}")
    return f


def quantity(dataset, name=None):
    """A dataset as a Quantity: unit and description from its attributes, components from its
    `components` attribute or Tremor's documented order."""
    name = name or dataset.name.rsplit("/", 1)[-1]
    values = dataset[()]
    if isinstance(values, (bytes, str)):
        return decode(values)
    if isinstance(values, np.ndarray) and values.dtype.kind in "SOU":  # strings: a numpy array of str
        return np.array(decode(values) if values.dtype.kind != "U" else values, dtype=str)
    stored = dataset.attrs.get("components")
    return Quantity(values, unit=decode(dataset.attrs.get("unit", "")),
                    components=labels_for(name, np.shape(values), None if stored is None else decode(stored)),
                    description=decode(dataset.attrs.get("description", "")), name=dataset.name)


class Group(dict):
    """An HDF5 group read into memory: name -> Quantity (datasets), str (string datasets) or
    Group (subgroups), with the group's attributes in ``attrs``. Keys also work as paths
    ("layers/velocity")."""

    def __init__(self, items=(), attrs=None, name=""):
        super().__init__(items)
        self.attrs = attrs or {}
        self.name = name

    def __getitem__(self, key):
        if isinstance(key, str) and "/" in key.strip("/"):
            head, rest = key.strip("/").split("/", 1)
            return super().__getitem__(head)[rest]
        return super().__getitem__(key.strip("/") if isinstance(key, str) else key)

    def __missing__(self, key):
        raise KeyError(f"{self.name or '/'} has no {key!r}; it has {', '.join(sorted(self)) or 'nothing'}")

    def __repr__(self):
        return f"Group({self.name or '/'}: {', '.join(sorted(self))})"

    # In memory already; `with` is accepted so that code written for h5py.File reads a Group
    # unchanged.
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def read_group(group, skip=()):
    """The whole of an h5py group, recursively (hard links read once per name)."""
    items = {}
    for name, obj in group.items():
        if name in skip:
            continue
        if isinstance(obj, h5py.Group):
            items[name] = read_group(obj)
        elif isinstance(obj, h5py.Dataset):
            items[name] = quantity(obj, name)
    return Group(items, attributes(group), group.name)

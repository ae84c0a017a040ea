"""Arrays that carry what the file says about them: unit, component labels, description."""
import numpy as np

VECTOR = ("x", "y", "z")
SYMMETRIC = ("xx", "yy", "zz", "xy", "xz", "yz")
FULL = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")

# Datasets whose last axis holds components (by dataset name). Tremor stores symmetric
# tensors as 6 components and full tensors as 9, row-major (docs/output.md).
_COMPONENT_DATASETS = {
    "force_top", "force_bottom", "velocity", "position", "omega", "edges", "force", "torque", "shear",
    "temperature", "stress_kinetic", "stress_contact", "fabric_contact", "fabric_normal",
    "fabric_tangential_lammps", "fabric_tangential_vector", "a_c", "a_n", "a_t", "a_t_vector",
    "virial_layers", "virial_bulk", "virial_difference",
}


def labels_for(name, shape, stored=None):
    """The component labels of dataset `name` with `shape`: the file's own `components`
    attribute when it has one, else Tremor's documented order for a known vector or tensor."""
    if stored is not None:
        labels = tuple(str(s) for s in stored)
        return labels if shape and shape[-1] == len(labels) else None
    base = name[:-len("_error")] if name.endswith("_error") else name
    if base not in _COMPONENT_DATASETS or not shape:
        return None
    return {3: VECTOR, 6: SYMMETRIC, 9: FULL}.get(shape[-1])


class Quantity(np.ndarray):
    """A numpy array read from a Tremor file, with

    - ``unit``: its unit as the file writes it ("d", "kn d", "d/tau", "1", ...; "" if none),
    - ``components``: labels of the last axis (("x", "y", "z"), ("xx", "yy", ...)) or None,
    - ``description`` and ``name`` (the dataset's path in the file).

    Arithmetic, reductions and indexing give plain numpy arrays (a unit would no longer be
    right after them); ``component("zz")`` picks one component by label.
    """

    def __new__(cls, values, unit="", components=None, description="", name=""):
        obj = np.asarray(values).view(cls)
        obj.unit = unit
        obj.components = tuple(components) if components is not None else None
        obj.description = description
        obj.name = name
        return obj

    def __array_finalize__(self, obj):
        self.unit = getattr(obj, "unit", "")
        self.components = getattr(obj, "components", None)
        self.description = getattr(obj, "description", "")
        self.name = getattr(obj, "name", "")

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        def plain(x):
            return x.view(np.ndarray) if isinstance(x, Quantity) else x

        if "out" in kwargs:
            kwargs["out"] = tuple(plain(x) for x in kwargs["out"])
        return getattr(ufunc, method)(*(plain(x) for x in inputs), **kwargs)

    def __getitem__(self, key):
        item = self.view(np.ndarray)[key]
        return item

    def __reduce__(self):  # pickles as a plain array
        return np.asarray(self).__reduce__()

    def component(self, label):
        """The values of one component (last axis), by label, as a plain array."""
        if self.components is None:
            raise KeyError(f"{self.name or 'this array'} has no components")
        try:
            k = self.components.index(label)
        except ValueError:
            raise KeyError(f"{self.name or 'this array'} has no component {label!r}; it has "
                           f"{', '.join(self.components)}") from None
        return self.view(np.ndarray)[..., k]

    @property
    def values(self):
        """The data as a plain numpy array (no copy)."""
        return self.view(np.ndarray)

    def __repr__(self):
        extra = f", unit={self.unit!r}" if self.unit else ""
        if self.components is not None:
            extra += f", components={self.components!r}"
        return f"Quantity({np.array2string(self.view(np.ndarray), threshold=20)}{extra})"

"""analysis.h5 of `tremor analyze` (docs/analysis.md)."""
import os

import numpy as np

from ._h5 import attributes, open_file, read_group


class Analysis:
    """A run's analysis.h5, in memory.

    ``profiles`` and ``tensors`` are Groups of Quantity per layer ([K], [K][6] or [K][9], each
    with ``unit``; tensors with ``components``) with their ``*_error`` block errors;
    ``window``, ``global_``, ``diagnostics`` the attribute dicts of those groups; ``fits`` maps
    "exponential" and "exponential_plateau" to their attributes and covariance."""

    def __init__(self, path):
        path = os.fspath(path)
        self.path = path if os.path.isfile(path) else os.path.join(path, "analysis.h5")
        self.dir = os.path.dirname(os.path.abspath(self.path))
        with open_file(self.path, "tremor-analysis") as f:
            self.attrs = attributes(f)
            self.groups = read_group(f)
        g = self.groups
        self.profiles = g["profiles"]
        self.tensors = g["tensors"] if "tensors" in g else None
        self.window = dict(g["window"].attrs)
        self.global_ = dict(g["global"].attrs)
        self.diagnostics = g["diagnostics"] if "diagnostics" in g else None
        self.fits = {}
        if "fits" in g:
            for name, fit in g["fits"].items():
                if hasattr(fit, "attrs"):
                    entry = dict(fit.attrs)
                    if "covariance" in fit:
                        entry["covariance"] = np.asarray(fit["covariance"])
                    self.fits[name] = entry
        self.T0_reference = g["fits"].attrs.get("T0_reference") if "fits" in g else None

    @property
    def z(self):
        """Layer centres above the mean bottom-wall surface [d]."""
        return self.profiles["z"]

    @property
    def bulk(self):
        """Boolean mask of the bulk layers (the ones the fits use)."""
        return np.asarray(self.profiles["bulk"]).astype(bool)

    def profile(self, name):
        """(value, error) of a profile ("Theta", "mu", "u_x", ...) or tensor, as Quantity."""
        group = self.profiles if name in self.profiles else self.tensors
        if group is None or name not in group:
            raise KeyError(f"{self.path} has no profile {name!r}; profiles: {', '.join(sorted(self.profiles))}")
        return group[name], group[name + "_error"]

    def __repr__(self):
        return f"Analysis({self.path}: {len(self.z)} layers, mu_wall = {self.global_.get('mu_wall', float('nan')):.4g})"


def load_analysis(path):
    """Reads RUN_DIR/analysis.h5 (or the analysis.h5 given)."""
    return Analysis(path)

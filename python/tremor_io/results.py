"""The campaign-level files: collapse.h5 (`tremor collapse`, docs/collapse.md) and
validation.h5 (`tremor validate-model`, docs/model.md)."""
import os

from ._h5 import open_file, read_group


def _file_in(path, name):
    path = os.fspath(path)
    return path if os.path.isfile(path) else os.path.join(path, name)


def load_collapse(path):
    """CAMPAIGN_DIR/collapse.h5 (or the file given) as a Group: ``runs`` and ``records`` hold
    per-run and per-record arrays, the fit groups their attributes (``ok``, values,
    ``*_error``) in ``attrs``; the root attributes in ``attrs``."""
    path = _file_in(path, "collapse.h5")
    with open_file(path, "tremor-collapse") as f:
        group = read_group(f)
    group.path = path
    return group


def load_validation(path):
    """validation.h5 of `tremor validate-model` as a Group: ``point_order`` (names), and
    ``points/<name>`` with the DEM and model profiles and the errors in ``attrs``."""
    path = _file_in(path, "validation.h5")
    with open_file(path, "tremor-validation") as f:
        group = read_group(f)
    group.path = path
    return group

"""tremor_io: Tremor's files as numpy arrays with units and component labels (docs/python.md).

    import tremor_io
    run = tremor_io.load_run("runs/quick")             # run.h5
    mu = run.thermo["mu_wall"][run.shear]              # shear-phase rows
    f = run.thermo["force_top"]; f.unit, f.components  # 'kn d', ('x', 'y', 'z')
    a = tremor_io.load_analysis("runs/quick")          # analysis.h5
    theta, theta_err = a.profile("Theta")
    c = tremor_io.load_campaign("campaigns/quick")     # index.csv + the points
    mu_wall = c.global_values("mu_wall")               # over the done points
"""
from ._arrays import FULL, SYMMETRIC, VECTOR, Quantity
from ._h5 import Group, TremorFileError
from .analysis import Analysis, load_analysis
from .campaign import Campaign, Point, load_campaign, read_index
from .dump_local import LocalFrame, read_dump_local
from .results import load_collapse, load_validation
from .run import GRAIN_TYPES, Contacts, Packing, Run, Snapshots, load_packing, load_run

__version__ = "0.1.0"

__all__ = [
    "Analysis", "Campaign", "Contacts", "FULL", "GRAIN_TYPES", "Group", "LocalFrame", "Packing", "Point", "Quantity",
    "Run", "SYMMETRIC", "Snapshots", "TremorFileError", "VECTOR", "__version__", "load_analysis", "load_campaign",
    "load_collapse", "load_packing", "load_run", "load_validation", "read_dump_local", "read_index",
]

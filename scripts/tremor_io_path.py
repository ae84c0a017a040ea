"""tremor_io for the scripts beside this file: the copy shipped with them (the source tree's
python/, or share/tremor/python of an installed Tremor), else an installed package."""
import os
import sys


def import_tremor_io():
    here = os.path.dirname(os.path.abspath(__file__))
    for candidate in (os.path.join(here, "..", "python"), os.path.join(here, "python")):
        if os.path.isfile(os.path.join(candidate, "tremor_io", "__init__.py")):
            sys.path.insert(0, os.path.abspath(candidate))
            break
    import tremor_io
    return tremor_io

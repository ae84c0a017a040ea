#!/usr/bin/env python3
"""scripts/module_graph.py --check on small made-up trees: it passes a clean one and names
each broken rule (a cycle between modules, a host module reaching a Kokkos header, kernels/
including src/, a module including src/cli)."""
import pathlib
import subprocess
import sys
import tempfile

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "module_graph.py"


def check(files):
    with tempfile.TemporaryDirectory() as root:
        for path, text in files.items():
            p = pathlib.Path(root) / path
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
        r = subprocess.run([sys.executable, str(SCRIPT), "--check", "--root", root], capture_output=True, text=True)
        return r.returncode, r.stderr


clean = {
    "kernels/types.hpp": "#include <Kokkos_Core.hpp>\n",
    "kernels/plain.hpp": "#include <cmath>\n",
    "src/io/file.cpp": '#include "kernels/plain.hpp"\n#include "src/config/config.hpp"\n',
    "src/config/config.hpp": "#include <string>\n",
    "src/engine/run.cpp": '#include "kernels/types.hpp"\n#include "src/io/file.cpp"\n',
    "src/cli/main.cpp": '#include "src/engine/run.cpp"\n',
}
status, err = check(clean)
assert status == 0, err

cases = [
    ({"src/config/config.hpp": '#include "src/io/file.cpp"\n'}, "include cycle between modules config, io"),
    ({"src/io/file.cpp": '#include "kernels/types.hpp"\n'}, "src/io/file.cpp (module io, built without Kokkos) reaches"),
    ({"kernels/plain.hpp": '#include "src/config/config.hpp"\n'}, "kernels/ includes config"),
    ({"src/engine/run.cpp": '#include "src/cli/main.cpp"\n'}, "engine includes cli"),
]
for change, expected in cases:
    status, err = check({**clean, **change})
    assert status == 1 and expected in err, (change, expected, err)
print(f"module_graph.py: a clean tree passes, {len(cases)} broken ones are refused with the reason")

#!/usr/bin/env bash
# `pip install ./python` offline (no index, no build isolation: the setuptools and wheel
# already on the machine build it) into a fresh virtual environment that sees the system's
# numpy, h5py and pytest, then the package's tests against the installed copy.
#   pip_install.sh SOURCE_DIR CAMPAIGN_DIR
set -euo pipefail
source_dir=$1
campaign=$2
python=${PYTHON:-/usr/bin/python3}
unset PYTHONPATH  # only the installed copy may be found
work=$(mktemp -d "${TMPDIR:-/tmp}/tremor_pip.XXXXXX")
trap 'rm -rf "$work"' EXIT
# pip builds in the directory it is given: a copy keeps build/ and *.egg-info out of the tree.
cp -r "$source_dir/python" "$work/src"
rm -rf "$work/src/build" "$work/src"/*.egg-info
# Without its own pip (faster): the system pip installs into it (pip --python).
"$python" -m venv --without-pip --system-site-packages "$work/venv"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1 PIP_NO_CACHE_DIR=1
"$python" -m pip --python "$work/venv/bin/python" install --quiet --no-build-isolation --no-index "$work/src"
"$python" -m pip --python "$work/venv/bin/python" show tremor-io | grep -E "^(Name|Version|Location):"
# The tests must import the installed package, not the copy they sit next to.
rm -rf "$work/src/tremor_io"
cd "$work"
"$work/venv/bin/python" -c "import tremor_io, sys; assert tremor_io.__file__.startswith('$work/venv/'), tremor_io.__file__; print('imported', tremor_io.__file__)"
TREMOR_TINY_CAMPAIGN=$campaign TREMOR_FIXTURES=$source_dir/tests/fixtures "$work/venv/bin/python" -m pytest -q -p no:cacheprovider "$work/src/tests"

#!/usr/bin/env bash
# ctest python.module: pytest on the built module (test_module.py).
# usage: run_pytest.sh PYTHON MODULE_DIR CLI WORK_DIR; exit 77 (skip) when the
# module was not built (pybind11 missing) or pytest is missing.
set -euo pipefail
python=$1 moddir=$2 cli=$3 work=$4
[ -n "$moddir" ] || { echo "the Python module was not built (apt-get install pybind11-dev python3-pybind11): skipped"; exit 77; }
"$python" -c 'import pytest' 2>/dev/null || { echo "pytest missing (apt-get install python3-pytest): skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work"
export PYTHONPATH=$moddir CLOUDSDF_CLI=$cli
exec "$python" -m pytest -q -p no:cacheprovider --basetemp="$work" "$(dirname "$0")/test_module.py"

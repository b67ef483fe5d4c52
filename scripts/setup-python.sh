#!/usr/bin/env bash
# Creates the project-local Python environment `.venv` used by the tests and benchmark scripts
# (NumPy for the reference implementations, pypatchworkpp for the ground-segmentation
# agreement test). Idempotent: re-running only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
if ! .venv/bin/python -c "import numpy, pypatchworkpp" >/dev/null 2>&1; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt
fi
.venv/bin/python -c "import numpy, pypatchworkpp; print('python env ready: numpy', numpy.__version__)"

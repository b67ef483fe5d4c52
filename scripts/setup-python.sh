#!/usr/bin/env bash
# Creates the project-local Python environment `.venv` used by the tests, the benchmark scripts
# and the training package: NumPy for the reference implementations, pypatchworkpp for the
# ground-segmentation agreement test (requirements-dev.txt), and PyTorch, onnx, onnxruntime,
# tqdm, matplotlib, pytest plus the `radar_ogm_train` package itself (training/requirements.txt,
# installed editable from training/). Idempotent: a package whose pinned version is already
# installed is not reinstalled, so a second run takes a second or two. pip's cache is used.
# The first run downloads about 3.1 GB (torch and the CUDA runtime wheels it links against,
# see training/README.md "Install") and takes about 3 minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
pinned_ok() {
  # Exit 0 iff every `name==version` line of the given requirement files is installed.
  .venv/bin/python - "$@" <<'PYEOF'
import sys
from importlib import metadata
for path in sys.argv[1:]:
    for line in open(path):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, _, version = line.partition("==")
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            sys.exit(1)
        if version and have.split("+")[0] != version:
            sys.exit(1)
PYEOF
}
PIP=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
if ! pinned_ok requirements-dev.txt; then
  "${PIP[@]}" -r requirements-dev.txt
fi
if ! pinned_ok training/requirements.txt; then
  "${PIP[@]}" -r training/requirements.txt
fi
if ! .venv/bin/python -c "import radar_ogm_train" >/dev/null 2>&1; then
  "${PIP[@]}" --no-deps --no-build-isolation -e training
fi
.venv/bin/python -c "import numpy, pypatchworkpp, torch, onnx, onnxruntime, radar_ogm_train; print('python env ready: numpy', numpy.__version__, '| torch', torch.__version__, '| onnxruntime', onnxruntime.__version__)"

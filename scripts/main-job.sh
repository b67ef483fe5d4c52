#!/usr/bin/env bash
# The README's main job: every estimator side by side on the project's synthetic world
# (`radar-ogm compare`, issue 14). Needs only the Rust toolchain and python3: installs the one
# Python package the comparison needs, ONNX Runtime (onnxruntime==1.31.1, pinned; numpy comes
# with it) into the project-local .venv — skipped when that version is already there; torch is
# not needed — then builds and runs the comparison. The first run generates the compact test
# scene 6 (and the shuffled-radar donor scene 2) under data/main-job/ (cached); the shipped
# models/ are used. Output: the tables on stdout, out/compare/{report.md,report.json,*.png}.
# Extra arguments go to `radar-ogm compare` (e.g. --frames 100, --estimators cfar-ism,first-return).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
ORT_VERSION=1.31.1
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
if ! .venv/bin/python -c "import sys, onnxruntime; sys.exit(onnxruntime.__version__ != '$ORT_VERSION')" >/dev/null 2>&1; then
  if ! .venv/bin/python -m pip install --quiet --disable-pip-version-check "onnxruntime==$ORT_VERSION"; then
    echo "warning: could not install onnxruntime==$ORT_VERSION; the learned rows will be listed as skipped" >&2
  fi
fi
cargo run --release -p radar-ogm-cli -- compare --out out/compare "$@"

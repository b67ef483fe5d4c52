#!/usr/bin/env bash
# Runs every test of the project on a fresh machine (Rust toolchain + python3 only):
# sets up .venv, then the Rust workspace tests (unit, integration, property, doc tests),
# the Python training package's pytest suite (after the Rust tests, which write the metric
# fixtures it compares against), clippy with warnings as errors, and a stable-toolchain check of
# the fuzz targets.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-python.sh
export RADAR_OGM_PYTHON="$PWD/.venv/bin/python"
export RADAR_OGM_METRICS_FIXTURES="$PWD/target/metrics-fixtures"
cargo test --workspace --all-features
(cd training && nice -n 10 ../.venv/bin/python -m pytest -q -p no:cacheprovider tests)
cargo clippy --workspace --all-targets --all-features -- -D warnings
(cd fuzz && cargo check --quiet)
echo "all tests passed"

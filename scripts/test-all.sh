#!/usr/bin/env bash
# Runs every test of the project on a fresh machine (Rust toolchain + python3 only):
# sets up .venv, then the Rust workspace tests (unit, integration, property, doc tests),
# clippy with warnings as errors, and a stable-toolchain check of the fuzz targets.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-python.sh
export RADAR_OGM_PYTHON="$PWD/.venv/bin/python"
cargo test --workspace --all-features
cargo clippy --workspace --all-targets --all-features -- -D warnings
(cd fuzz && cargo check --quiet)
echo "all tests passed"

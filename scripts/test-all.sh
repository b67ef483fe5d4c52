#!/usr/bin/env bash
# Runs every test of the project on a fresh machine (Rust toolchain + python3 only):
# sets up .venv, then the Rust workspace tests (unit, integration, property, doc tests),
# the independent references that live outside `cargo test` (NumPy OS-CFAR and NumPy frontend
# chain against the Rust binary), the Python training package's pytest suite (after the Rust
# tests, which write the metric fixtures it compares against), clippy with warnings as errors,
# and a stable-toolchain build of the fuzz targets that replays their regression inputs.
#
# CI=true is exported always: this script is the CI entry point (`.ci/run`) and the README's
# "run everything" command, so a check whose prerequisite is missing (the KITTI scans, the
# .venv's pypatchworkpp, ONNX Runtime, NumPy, the built binary) fails instead of skipping
# (`radar_ogm::testkit::prerequisite_missing`; the two Python scripts read the same variable).
# A plain `cargo test` outside CI still skips such checks, loudly, naming what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
export CI=true
# A cold run needs about 25 GB on the build disk (target/ ≈ 17 GB with the fuzz build, .venv
# ≈ 6 GB with PyTorch's wheels); with less, pip or rustc fail midway with an I/O error that does
# not say why. Say it first (a warning: a warm checkout needs far less).
avail_kb=$(df -Pk . | awk 'NR == 2 { print $4 }')
if [ -n "$avail_kb" ] && [ "$avail_kb" -lt $((25 * 1024 * 1024)) ]; then
  echo "warning: $((avail_kb / 1024 / 1024)) GB free on the build disk ($(df -P . | awk 'NR == 2 { print $6 }')); a cold run needs about 25 GB" >&2
fi
./scripts/setup-python.sh
export RADAR_OGM_PYTHON="$PWD/.venv/bin/python"
export RADAR_OGM_METRICS_FIXTURES="$PWD/target/metrics-fixtures"
cargo test --workspace --all-features

# Independent references run through the CLI binary the tests just built (debug profile: these
# are correctness checks, the timings they print are not benchmarks). About a minute together.
BIN="$PWD/target/debug/radar-ogm"
REF_TMP="$(mktemp -d)"
trap 'rm -rf "$REF_TMP"' EXIT
# 2-D OS-CFAR (symmetric edge padding) against a sliding-window NumPy implementation on the
# 500 × 240 RaDelft map: exit 1 unless the masks are identical.
"$RADAR_OGM_PYTHON" scripts/cfar_numpy_bench.py --rust-bin "$BIN" --repeat 3 --numpy-repeat 1
# The RaDelft cascade chain against the NumPy chain on one seeded RaDelft frame (targets over
# noise): measured 2.4e-5 of the peak (float32 on both sides); exit 1 above 6e-5.
"$RADAR_OGM_PYTHON" scripts/frontend_numpy_bench.py --write-adc "$REF_TMP/adc.npy"
"$BIN" frontend --sensor radelft --adc "$REF_TMP/adc.npy" --out "$REF_TMP/cube.npy"
"$RADAR_OGM_PYTHON" scripts/frontend_numpy_bench.py --adc "$REF_TMP/adc.npy" --runs 1 \
  --compare "$REF_TMP/cube.npy" --max-rel-error 6e-5
# (The naive direct-DFT chain on the full-size radelft sensor is a cargo test:
# plugins/frontend/tests/frontend/reference.rs, `radelft_matches_naive_on_sampled_rows`.)

(cd training && nice -n 10 ../.venv/bin/python -m pytest -q -p no:cacheprovider tests)
cargo clippy --workspace --all-targets --all-features -- -D warnings
# The fuzz targets build on stable (without instrumentation: libFuzzer's main then just runs the
# inputs it is given), and each replays the inputs that once crashed it (fuzz/regressions/TARGET/).
(cd fuzz && cargo build --quiet && for d in regressions/*/; do
    t=$(basename "$d")
    ./target/debug/"$t" "$d"* >"target/regression-$t.log" 2>&1 || { cat "target/regression-$t.log"; exit 1; }
done)
echo "all tests passed"

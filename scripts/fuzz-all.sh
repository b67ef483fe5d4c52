#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for SECONDS each (default 300) and prints, per target,
# the executions libFuzzer reports and whether it found a crash (the crashing input is kept
# under fuzz/artifacts/TARGET/). Needs a nightly toolchain and cargo-fuzz:
#   rustup toolchain install nightly && cargo install cargo-fuzz
# Seeds: fuzz/corpus/TARGET/ (created empty if missing; `RADAR_OGM_BAD_INPUTS_DIR=DIR cargo test
# -p radar-ogm-cli --test bad_inputs` writes the bad-input corpus, useful as seeds).
set -uo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-300}"
targets=$(cargo +nightly fuzz list)
mkdir -p logs
printf '%-20s %14s %8s  %s\n' target executions crashes log
failed=0
for t in $targets; do
    mkdir -p "corpus/$t"
    log="logs/$t.log"
    cargo +nightly fuzz run "$t" "corpus/$t" -- -max_total_time="$seconds" -print_final_stats=1 >"$log" 2>&1
    rc=$?
    execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' | tail -1)
    crashes=0
    if [ $rc -ne 0 ] || grep -qE 'SUMMARY: |panicked at|deadly signal' "$log"; then
        crashes=1
        failed=1
    fi
    printf '%-20s %14s %8s  %s\n' "$t" "${execs:-?}" "$crashes" "fuzz/$log"
done
exit $failed

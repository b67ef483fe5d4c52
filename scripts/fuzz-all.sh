#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for SECONDS each (default 300) and prints, per target,
# the executions libFuzzer reports and whether it found a crash (the crashing input is kept
# under fuzz/artifacts/TARGET/). Needs a nightly toolchain and cargo-fuzz:
#   rustup toolchain install nightly && cargo install cargo-fuzz
# Usage: scripts/fuzz-all.sh [SECONDS] [JOBS] [TARGET…]   (JOBS targets at a time, default 1; each
# uses one core; TARGETs default to every target of `cargo fuzz list`)
# Seeds: fuzz/corpus/TARGET/; when a target's folder is empty, fuzz/make_seeds.py (run with the
# project's .venv: NumPy, SciPy) writes valid inputs of each format first. The corpus grows
# across runs (libFuzzer adds inputs that reach new code); it is not committed.
# Each run: -rss_limit_mb=2048 (an allocation beyond that is a crash: the readers must check
# sizes before allocating), -timeout=20 (an input that takes longer is a crash: no unbounded work).
# The summary is also written to fuzz/logs/summary.txt with the commit that was fuzzed.
set -uo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-300}"
jobs="${2:-1}"
python="${RADAR_OGM_PYTHON:-../.venv/bin/python}"
shift $(( $# < 2 ? $# : 2 ))
targets="${*:-$(cargo +nightly fuzz list)}"
mkdir -p logs
need_seeds=0
for t in $targets; do
    [ -n "$(ls -A "corpus/$t" 2>/dev/null)" ] || need_seeds=1
done
if [ $need_seeds = 1 ]; then
    "$python" make_seeds.py || { echo "fuzz/make_seeds.py failed (run ./scripts/setup-python.sh first)"; exit 2; }
fi
# Build every target once, up front (the runs then start at once).
fuzzed="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- .. || echo ' (with uncommitted changes)')"
cargo +nightly fuzz build -O >logs/build.log 2>&1 || { echo "cargo fuzz build failed: fuzz/logs/build.log"; exit 2; }

# The binaries built above are run directly (not through `cargo fuzz run`, which would rebuild
# when a source changes mid-campaign): every target fuzzes the same code, the commit below.
bin_dir="target/$(rustc +nightly -vV | sed -n 's/^host: //p')/release"
run_one() {
    local t=$1 log="logs/$1.log"
    mkdir -p "corpus/$t" "artifacts/$t"
    "$bin_dir/$t" -artifact_prefix="artifacts/$t/" -max_total_time="$seconds" -print_final_stats=1 \
        -rss_limit_mb=2048 -timeout=20 "corpus/$t" >"$log" 2>&1
    echo $? >"logs/$t.rc"
}
running=0
for t in $targets; do
    run_one "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
        wait -n
        running=$((running - 1))
    fi
done
wait

summary=logs/summary.txt
{
    echo "commit $fuzzed, $seconds s per target, $jobs at a time, finished $(date -u +%FT%TZ)"
    printf '%-16s %14s %10s %8s %8s  %s\n' target executions exec/s corpus crashes log
} >"$summary"
failed=0
for t in $targets; do
    log="logs/$t.log"
    rc=$(cat "logs/$t.rc" 2>/dev/null || echo 1)
    execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' | tail -1)
    rate=$(grep -E '^stat::average_exec_per_sec' "$log" | awk '{print $2}' | tail -1)
    corpus=$(ls "corpus/$t" | wc -l)
    crashes=0
    if [ "$rc" -ne 0 ] || grep -qE 'SUMMARY: |panicked at|deadly signal|out-of-memory|timeout after' "$log"; then
        crashes=1
        failed=1
    fi
    printf '%-16s %14s %10s %8s %8s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "$corpus" "$crashes" "fuzz/$log" >>"$summary"
done
cat "$summary"
exit $failed

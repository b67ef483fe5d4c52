#!/usr/bin/env python3
"""NumPy vs Rust: the 2-D OS-CFAR stage on the RaDelft grid (500 x 240), timed in one script.

Needs: Python 3.8+, numpy (>= 1.20 for sliding_window_view), and the release build of the CLI
(`cargo build --release -p radar-ogm-cli`, binary `target/release/radar-ogm`, or pass --rust-bin).
Without numpy or the binary the script says so and exits 0 (nothing is timed) — or 1 when the
environment variable CI is `true` or `1` (scripts/test-all.sh sets it: in CI a check that cannot
run fails). Exit code 1 also when the two masks differ.

The NumPy detector is the straightforward implementation of the devkit's 2-D stage: symmetric
padding by 10, `sliding_window_view` of 21 x 21 windows, the centre (CUT) removed, `np.partition`
for the k-th smallest (k = 300 of N = 440), detection where CUT > alpha * X_(k) in float32, alpha
from P_FA = prod_{i<k} (N-i)/(N-i+alpha) by bisection. It is processed in row chunks to bound
memory. The Rust figure is the median in-process time of `radar-ogm detect --power-map ...
--repeat N` (file I/O excluded), i.e. `OsCfar2d::detect_into`. Both run on the same seeded map;
the script also checks that the two masks are identical.

Usage: scripts/cfar_numpy_bench.py [--rust-bin PATH] [--repeat 20] [--numpy-repeat 3]
"""

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

IN_CI = os.environ.get("CI", "").lower() in ("true", "1")

try:
    import numpy as np
except ImportError:  # pragma: no cover
    print("numpy is not installed: nothing to compare (pip install numpy)")
    sys.exit(1 if IN_CI else 0)


def threshold_factor(n: int, k: int, pfa: float) -> float:
    def log_pfa(a: float) -> float:
        i = np.arange(k, dtype=np.float64)
        return float(np.sum(np.log(n - i) - np.log(n - i + a)))

    lo, hi = 0.0, 1.0
    while log_pfa(hi) > math.log(pfa):
        hi *= 2.0
    for _ in range(2000):
        mid = 0.5 * (lo + hi)
        if log_pfa(mid) > math.log(pfa):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-13 * hi:
            break
    return 0.5 * (lo + hi)


def os_cfar_2d_numpy(power: np.ndarray, train: int = 10, rank: int = 300, pfa: float = 1e-2,
                     chunk_rows: int = 50) -> np.ndarray:
    win = 2 * train + 1
    n = win * win - 1
    alpha = np.float32(threshold_factor(n, rank, pfa))
    padded = np.pad(power, train, mode="symmetric")
    windows = np.lib.stride_tricks.sliding_window_view(padded, (win, win))  # (R, A, win, win)
    keep = np.ones(win * win, dtype=bool)
    keep[(win * win) // 2] = False  # the CUT
    out = np.empty(power.shape, dtype=bool)
    for r0 in range(0, power.shape[0], chunk_rows):
        r1 = min(r0 + chunk_rows, power.shape[0])
        w = windows[r0:r1].reshape(r1 - r0, power.shape[1], win * win)[..., keep]
        xk = np.partition(w, rank - 1, axis=-1)[..., rank - 1]
        out[r0:r1] = power[r0:r1] > alpha * xk
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--rust-bin", default=os.path.join(root, "target", "release", "radar-ogm"))
    ap.add_argument("--repeat", type=int, default=20, help="Rust runs (median reported)")
    ap.add_argument("--numpy-repeat", type=int, default=3, help="NumPy runs (median reported)")
    args = ap.parse_args()

    rng = np.random.default_rng(1)
    power = rng.exponential(1.0, size=(500, 240)).astype(np.float32)
    idx = rng.integers(0, power.size, size=300)
    power.flat[idx] *= 100.0

    times = []
    for _ in range(args.numpy_repeat):
        t0 = time.perf_counter()
        mask_np = os_cfar_2d_numpy(power)
        times.append(time.perf_counter() - t0)
    numpy_ms = sorted(times)[len(times) // 2] * 1e3
    print(f"NumPy 2-D OS-CFAR (500x240, 10x10 training, k=300/440, P_FA 1e-2): median {numpy_ms:.1f} ms "
          f"over {args.numpy_repeat} run(s), {int(mask_np.sum())} detections")

    if not (os.path.isfile(args.rust_bin) and os.access(args.rust_bin, os.X_OK)):
        print(f"Rust binary {args.rust_bin} not found: build it with `cargo build --release -p radar-ogm-cli`")
        return 1 if IN_CI else 0
    tmp = tempfile.mkdtemp(prefix="cfar_bench_")
    try:
        map_path, mask_path = os.path.join(tmp, "map.npy"), os.path.join(tmp, "mask.npy")
        np.save(map_path, power)
        res = subprocess.run([args.rust_bin, "detect", "--power-map", map_path, "--out", mask_path,
                              "--repeat", str(args.repeat)], capture_output=True, text=True, check=True)
        m = re.search(r"median ([0-9.]+) ms", res.stdout)
        if not m:
            print("could not parse the Rust output:\n" + res.stdout + res.stderr)
            return 1
        rust_ms = float(m.group(1))
        mask_rs = np.load(mask_path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    same = bool(np.array_equal(mask_np, mask_rs))
    print(f"Rust  2-D OS-CFAR (same map): median {rust_ms:.3f} ms over {args.repeat} run(s), "
          f"{int(mask_rs.sum())} detections")
    print(f"masks identical: {same} ({int((mask_np != mask_rs).sum())} differing cells)")
    release = os.sep + "release" + os.sep in os.path.abspath(args.rust_bin)
    if release:
        print(f"speed-up Rust / NumPy: {numpy_ms / rust_ms:.1f}x (target >= 20x)")
    else:
        print(f"Rust / NumPy time ratio {numpy_ms / rust_ms:.1f}x with a non-release binary: "
              "not a benchmark result (pass a release build for the speed-up)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

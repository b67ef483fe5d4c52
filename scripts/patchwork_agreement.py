#!/usr/bin/env python3
"""Per-point agreement of our Patchwork++ port (crate radar-ogm-patchwork) with pypatchworkpp 1.4.1 on the KITTI scans.

Needs: Python 3 with numpy and pypatchworkpp==1.4.1 (`pip install numpy pypatchworkpp==1.4.1`),
the six KITTI scans (`../shared/data/kitti/` beside the repository, or --data), and the
`radar-ogm` binary (built with `cargo build --release -p radar-ogm-cli` unless --binary or
RADAR_OGM_BIN names one). Without numpy/pypatchworkpp or the data it prints why and exits 0
(exit code 77 with --strict-skip, so a caller can tell a skip from a pass).

For every scan it runs pypatchworkpp (default parameters, sensor_height 1.723) with a fresh
object per scan ("fresh") and one object over the sequence ("sequential"), runs the port
through `radar-ogm ground` in both modes, and prints the fraction of points whose ground
label agrees, plus both timings (pypatchworkpp: median of --repeat calls of estimateGround
in this process; port: median of --repeat in-process calls reported by the CLI) and their
ratio. Exit code 1 if any fresh-mode agreement is below --min-agreement (default 0.995).

--write-reference DIR only writes pypatchworkpp's masks (DIR/fresh/<scan>.npy,
DIR/sequential/<scan>.npy) for the Rust test `tests/patchwork.rs`.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SKIP = 0


def find_data():
    for base in [REPO, *REPO.parents]:
        cand = base / "shared" / "data" / "kitti"
        if cand.is_dir():
            return cand
    return None


def skip(reason):
    print(f"SKIP: {reason}")
    sys.exit(SKIP)


def load(path, np):
    return np.fromfile(path, dtype="<f4").reshape(-1, 4)


def py_masks(scans, pp, np, sequential, repeat):
    params = pp.Parameters()
    params.sensor_height = 1.723
    masks, times = [], []
    seq = pp.patchworkpp(params) if sequential else None
    for path in scans:
        pts = load(path, np)
        obj = seq
        if obj is None:
            ts = []
            for _ in range(repeat):
                obj = pp.patchworkpp(params)
                t = time.perf_counter()
                obj.estimateGround(pts)
                ts.append((time.perf_counter() - t) * 1e3)
            times.append(sorted(ts)[len(ts) // 2])
        else:
            t = time.perf_counter()
            obj.estimateGround(pts)
            times.append((time.perf_counter() - t) * 1e3)
        m = np.zeros(len(pts), dtype=bool)
        m[np.asarray(obj.getGroundIndices(), dtype=np.int64)] = True
        masks.append(m)
    return masks, times


def main():
    global SKIP
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, help="folder with the KITTI .bin scans")
    ap.add_argument("--binary", type=Path, default=os.environ.get("RADAR_OGM_BIN"), help="radar-ogm binary")
    ap.add_argument("--repeat", type=int, default=5, help="timing repeats per scan (fresh mode)")
    ap.add_argument("--min-agreement", type=float, default=0.995)
    ap.add_argument("--write-reference", type=Path, help="only write pypatchworkpp masks here")
    ap.add_argument("--strict-skip", action="store_true", help="exit 77 (not 0) when skipping")
    args = ap.parse_args()
    if args.strict_skip:
        SKIP = 77
    try:
        import numpy as np
        import pypatchworkpp as pp
    except ImportError as e:
        skip(f"cannot import numpy/pypatchworkpp ({e}); pip install numpy pypatchworkpp==1.4.1")
    data = args.data or find_data()
    if data is None or not data.is_dir():
        skip("KITTI scans not found (../shared/data/kitti beside the repository, or --data)")
    scans = sorted(data.glob("*.bin"))
    if not scans:
        skip(f"no .bin scans in {data}")

    if args.write_reference:
        for mode in ("fresh", "sequential"):
            masks, _ = py_masks(scans, pp, np, mode == "sequential", 1)
            out = args.write_reference / mode
            out.mkdir(parents=True, exist_ok=True)
            for path, m in zip(scans, masks):
                np.save(out / f"{path.stem}.npy", m)
        print(f"wrote reference masks for {len(scans)} scans to {args.write_reference}")
        return 0

    binary = args.binary
    if binary is None:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "radar-ogm-cli"], cwd=REPO, check=True)
        binary = REPO / "target" / "release" / "radar-ogm"
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("fresh", "sequential"):
            out = Path(tmp) / mode
            cmd = [str(binary), "ground", "--in", *map(str, scans), "--out", str(out), "--sensor-height", "1.723",
                   "--timing"]
            cmd += ["--sequential"] if mode == "sequential" else ["--repeat", str(args.repeat)]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(res.stderr)
                return 1
            ours_ms = [float(line.split("\t")[-1].split()[0]) for line in res.stdout.strip().splitlines()]
            ref, py_ms = py_masks(scans, pp, np, mode == "sequential", args.repeat)
            print(f"== {mode} ==")
            print("scan      points  agree     py_ground ours_ground  py_ms  ours_ms  ratio")
            for path, m, pms, oms in zip(scans, ref, py_ms, ours_ms):
                ours = np.load(out / f"{path.stem}.npy")
                if ours.shape != m.shape:
                    print(f"{path.stem}: shape {ours.shape} vs {m.shape}")
                    return 1
                agree = float((ours == m).mean())
                print(f"{path.stem}  {len(m):7d}  {agree * 100:7.3f}%  {m.sum():9d} {ours.sum():11d}  "
                      f"{pms:5.1f}  {oms:7.2f}  {oms / pms:5.2f}")
                if mode == "fresh" and agree < args.min_agreement:
                    failed = True
    if failed:
        print(f"FAIL: fresh-mode agreement below {args.min_agreement * 100:.1f} % on some scan")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

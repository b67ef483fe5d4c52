"""Rust (radar-ogm-onnx over ort) vs Python onnxruntime: the same models, inputs and thread
count, in one run.

    .venv/bin/python plugins/onnx/scripts/bench_vs_python.py [--geometry compact] [--threads 2]
        [--iters 30] [--out DIR]

Builds nothing itself: it needs `cargo build --release -p radar-ogm-onnx --example onnx_timing`
first. It asks the Rust example for the geometry JSON, exports randomly initialised models of
the training configs (`training/configs/first_return.json`, `polarnet.json`, `temporal.json`:
the architectures and sizes the shipped models will have; the weights do not change the cost)
with their parity inputs, times each with Python onnxruntime (intra-op threads as given,
inter-op 1, all graph optimisations, CPU), then the Rust example on the same files, then Python
again (the machine is shared: two Python runs bracket the Rust one), and prints a table of
median milliseconds per run and the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "training"))

import numpy as np  # noqa: E402
import onnxruntime as ort  # noqa: E402
import torch  # noqa: E402

from radar_ogm_train.export import export_trained  # noqa: E402
from radar_ogm_train.geometry import Geometry  # noqa: E402
from radar_ogm_train.models import build_model  # noqa: E402


def python_ms(path: Path, x: np.ndarray, threads: int, iters: int) -> float:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    name = sess.get_inputs()[0].name
    for _ in range(3):
        sess.run(None, {name: x})
    times = []
    for _ in range(iters):
        t0 = time.perf_counter()
        sess.run(None, {name: x})
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--geometry", default="compact", choices=["compact", "radelft"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=30)
    ap.add_argument("--out", type=Path, default=ROOT / "target" / "onnx-bench")
    ap.add_argument("--rust-bin", type=Path, default=ROOT / "target" / "release" / "examples" / "onnx_timing")
    ap.add_argument("--kinds", default="first_return,polarnet,temporal")
    args = ap.parse_args()
    if not args.rust_bin.exists():
        sys.exit(f"{args.rust_bin} missing: run `cargo build --release -p radar-ogm-onnx --example onnx_timing`")
    out = args.out / args.geometry
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(args.rust_bin), "geometry", args.geometry, str(out / "geometry.json")], check=True)
    geo_json = json.loads((out / "geometry.json").read_text())
    geo = Geometry.from_dict(geo_json)
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    prefix = "radelft_" if args.geometry == "radelft" else ""
    files = []
    for kind in args.kinds.split(","):
        cfg = json.loads((ROOT / "training" / "configs" / f"{prefix}{kind}.json").read_text())
        model = build_model(cfg["model"], geo).eval()
        files += export_trained(model, out, kind, geo, {"weights": "random", "config": cfg.get("name")},
                                geometry_json=geo_json)
    env = dict(os.environ)

    def py_all() -> dict[str, float]:
        res = {}
        for p in files:
            x = np.load(str(p.with_suffix("")) + ".parity_input.npy")
            res[p.name] = python_ms(p, x, args.threads, args.iters)
        return res

    py1 = py_all()
    rust = subprocess.run([str(args.rust_bin), "time", str(out), str(args.threads), str(args.iters)], check=True,
                          capture_output=True, text=True, env=env)
    py2 = py_all()
    rows = [json.loads(line) for line in rust.stdout.splitlines() if line.startswith("{")]
    print(f"geometry {args.geometry} (R {geo.range_bins}, D {geo.doppler_bins}, A {geo.azimuth_bins}), "
          f"intra-op threads {args.threads}, {args.iters} runs, median ms; onnxruntime {ort.__version__}; "
          f"cpus {os.cpu_count()}, load avg {os.getloadavg()[0]:.2f}")
    print(f"{'what':<22} {'model':<28} {'python#1':>9} {'python#2':>9} {'rust':>9} {'rust/py(min)':>13}")
    est = {}
    for r in rows:
        name = Path(r["model"]).name
        if r["what"] == "model":
            lo = min(py1[name], py2[name])
            print(f"{'model run':<22} {name:<28} {py1[name]:9.3f} {py2[name]:9.3f} {r['ms']:9.3f} {r['ms'] / lo:13.3f}")
        else:
            est[(r["what"], name)] = r["ms"]
            print(f"{r['what']:<22} {name:<28} {'':>9} {'':>9} {r['ms']:9.3f}   (cube → grid, {1e3 / r['ms']:.1f} frames/s)")
    single = est.get(("estimator", "first_return.onnx"))
    for key in ("estimator-streaming", "estimator-streaming-spinning"):
        stream = est.get((key, "temporal_fusion_head.onnx"))
        if single and stream:
            print(f"{key} per frame / first-return estimator per frame: {stream / single:.3f} "
                  f"(no-cache would run the encoder 3×)")


if __name__ == "__main__":
    main()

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
    ap.add_argument("--models", type=Path, default=None,
                    help="time the trained models of this folder (e.g. models/: every "
                         "first_return*, polarnet, temporal_* .onnx with its parity input) "
                         "instead of random-weight exports")
    ap.add_argument("--rounds", type=int, default=3,
                    help="alternate Python and Rust this many times; ratios are per round "
                         "(Rust / the faster of the Python runs before and after it), then the "
                         "median over rounds")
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
    if args.models is not None:
        out = args.out / f"{args.geometry}-trained"
        out.mkdir(parents=True, exist_ok=True)
        subprocess.run([str(args.rust_bin), "geometry", args.geometry, str(out / "geometry.json")], check=True)
        for stem in ["first_return", "first_return_doppler_max", "polarnet", "temporal_encoder",
                     "temporal_fusion_head"]:
            src = args.models / f"{stem}.onnx"
            if not src.exists():
                continue
            for suffix in (".onnx", ".parity_input.npy"):
                dst = out / f"{stem}{suffix}"
                dst.unlink(missing_ok=True)
                dst.symlink_to((args.models / f"{stem}{suffix}").resolve())
            files.append(out / f"{stem}.onnx")
        if not files:
            sys.exit(f"no model of {args.models} to time")
    else:
        for stale in out.glob("*.onnx"):  # the Rust side times every model of the folder
            stale.unlink()
        for kind in args.kinds.split(","):
            cfg = json.loads((ROOT / "training" / "configs" / f"{prefix}{kind}.json").read_text())
            model = build_model(cfg["model"], geo).eval()
            files += export_trained(model, out, kind, geo, {"weights": "random", "config": cfg.get("name")},
                                    geometry_json=geo_json)
    env = dict(os.environ)
    env["RADAR_OGM_ORT_SHARED_THREADS"] = str(args.threads)  # the shared pool, as many threads

    def py_all() -> dict[str, float]:
        res = {}
        for p in files:
            x = np.load(str(p.with_suffix("")) + ".parity_input.npy")
            res[p.name] = python_ms(p, x, args.threads, args.iters)
        return res

    py_runs = [py_all()]
    rust_runs = []
    for _ in range(args.rounds):
        rust = subprocess.run([str(args.rust_bin), "time", str(out), str(args.threads), str(args.iters)],
                              check=True, capture_output=True, text=True, env=env)
        rust_runs.append([json.loads(line) for line in rust.stdout.splitlines() if line.startswith("{")])
        py_runs.append(py_all())
    print(f"geometry {args.geometry} (R {geo.range_bins}, D {geo.doppler_bins}, A {geo.azimuth_bins}), "
          f"{'trained models of ' + str(args.models) if args.models else 'random-weight models'}, "
          f"intra-op threads {args.threads}, {args.iters} runs per measurement, {args.rounds} rounds, "
          f"median ms; onnxruntime {ort.__version__}; cpus {os.cpu_count()}, "
          f"load avg {os.getloadavg()[0]:.2f}")
    print(f"{'what':<22} {'model':<32} {'python':>9} {'rust':>9} {'rust/py':>8}  per-round rust/py")
    est: dict[tuple[str, str], list[float]] = {}
    models_rust: dict[str, list[float]] = {}
    ratios: dict[str, list[float]] = {}
    for k, rows in enumerate(rust_runs):
        for r in rows:
            name = Path(r["model"]).name
            if r["what"] == "model":
                lo = min(py_runs[k][name], py_runs[k + 1][name])
                models_rust.setdefault(name, []).append(r["ms"])
                ratios.setdefault(name, []).append(r["ms"] / lo)
            else:
                est.setdefault((r["what"], name), []).append(r["ms"])
    for name, rs in models_rust.items():
        py = statistics.median(p[name] for p in py_runs)
        per = " ".join(f"{x:.3f}" for x in ratios[name])
        print(f"{'model run':<22} {name:<32} {py:9.3f} {statistics.median(rs):9.3f} "
              f"{statistics.median(ratios[name]):8.3f}  {per}")
    med = {k: statistics.median(v) for k, v in est.items()}
    for (what, name), ms in med.items():
        note = f"(cube → grid, {1e3 / ms:.1f} frames/s)" if what == "estimator" else ""
        print(f"{what:<22} {name:<32} {'':>9} {ms:9.3f} {'':>8}  {note}")
    single = med.get(("estimator", "first_return.onnx"))
    if single:
        for key in ("estimator-streaming", "estimator-streaming-spinning", "estimator-streaming-shared",
                    "no-cache"):
            stream = med.get((key, "temporal_fusion_head.onnx"))
            if stream:
                print(f"temporal {key} per frame / first-return estimator per frame: {stream / single:.3f}")


if __name__ == "__main__":
    main()

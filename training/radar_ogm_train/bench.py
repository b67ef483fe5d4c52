"""Cost of a configuration: parameters, GMACs (batch 1) and seconds per training sample.

    python -m radar_ogm_train.bench --config training/configs/first_return.json --data data/sim
    python -m radar_ogm_train.bench --fullsize        # the radelft configs vs the thesis

`--data` takes the geometry from the first scene folder; `--fullsize` uses the `radelft`
geometry (500×128×240) for `configs/radelft_*.json`, runs one training step on random data,
(batch 1) exports to ONNX in a temporary folder, checks onnxruntime against PyTorch and prints the
counts next to the thesis' (proposed 6.5 M / 125.3 GMACs; PolarNet 1.2 M / 16.4 GMACs).
Training-step timing: random raw cubes, the config's loss and optimiser, after one warm-up step.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import torch
from tqdm import tqdm

from . import losses as L
from .complexity import count_macs, count_params
from .data import Scene, find_scenes
from .geometry import Geometry
from .models import PolarNetModel, TemporalModel, build_model, model_input
from .train import load_config, optimizer_config

THESIS = {"first_return": (6.5e6, 125.3), "polarnet": (1.2e6, 16.4), "temporal": (None, 156.8)}
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def random_batch(model, geometry: Geometry, batch: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    r, d, a = geometry.range_bins, geometry.doppler_bins, geometry.azimuth_bins
    shape = (batch, model.frames, d, r, a) if isinstance(model, TemporalModel) else (batch, d, r, a)
    cube = torch.rand(shape, generator=g) * 0.1
    t = torch.randint(0, r + 1, (batch, a), generator=g)
    mask = torch.from_numpy(geometry.valid_mask())
    return cube, t, mask


def train_step(model, opt, cfg, cube, t, mask):
    out = model(model_input(model, cube))
    if isinstance(model, PolarNetModel):
        loss = L.polarnet_bce(out, t, mask)
    else:
        ra = (cube[:, -1] if cube.dim() == 5 else cube).amax(dim=1)
        loss = L.first_return_loss(cfg["loss"], out, t, mask, ra)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    return float(loss.detach())


def profile(cfg: dict, geometry: Geometry, steps: int, threads: int = 2) -> dict:
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = build_model(cfg["model"], geometry)
    if isinstance(model, TemporalModel):
        model.freeze_single_frame()
    model.train()
    oc = optimizer_config(cfg)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = (torch.optim.AdamW if oc["kind"] == "adamw" else torch.optim.Adam)(params, lr=oc["lr"])
    bs = int(cfg["batch_size"])
    cube, t, mask = random_batch(model, geometry, bs)
    train_step(model, opt, cfg, cube, t, mask)  # warm-up
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in tqdm(range(steps), desc=f"{cfg['name']} train steps", leave=False):
        loss = train_step(model, opt, cfg, cube, t, mask)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    x1 = model_input(model, cube[:1])
    return {"name": cfg["name"], "geometry": geometry.name, "params": count_params(model),
            "gmacs": count_macs(model, x1) / 1e9, "batch": bs, "s_per_sample": dt / (steps * bs),
            "cpu_s_per_sample": cpu / (steps * bs), "load_avg_1min": os.getloadavg()[0],
            "last_loss": loss, "threads": threads}


def fullsize(steps: int) -> list[dict]:
    from .export import check_parity, export_trained

    g = Geometry.radelft()
    rows = []
    for name in ("radelft_first_return", "radelft_polarnet", "radelft_temporal"):
        cfg = load_config(str(CONFIGS / f"{name}.json"))
        cfg["init_from"] = None
        cfg["batch_size"] = 1  # a full-size DSE batch of 4 needs > 15 GB on the CPU
        row = profile(cfg, g, steps)
        kind = cfg["model"]["kind"]
        model = build_model(cfg["model"], g).eval()
        with tempfile.TemporaryDirectory() as d:
            paths = export_trained(model, d, name, g, {"note": "random weights, full-size check"})
            row["onnx_max_abs_err"] = max(check_parity(p) for p in paths)
        p, gm = THESIS[kind]
        row["thesis_params"], row["thesis_gmacs"] = p, gm
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", action="append", default=[], help="config JSON (repeatable)")
    ap.add_argument("--data", help="dataset root: geometry of its first scene")
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--fullsize", action="store_true", help="the radelft configs (see module docs)")
    a = ap.parse_args(argv)
    if a.fullsize:
        rows = fullsize(a.steps)
        print(f"{'config':<24} {'params':>10} {'thesis':>8} {'GMACs':>8} {'thesis':>7} {'s/sample':>9} {'onnx err':>9}")
        for r in rows:
            tp = f"{r['thesis_params'] / 1e6:.1f} M" if r["thesis_params"] else "-"
            print(f"{r['name']:<24} {r['params'] / 1e6:>8.2f} M {tp:>8} {r['gmacs']:>8.1f} {r['thesis_gmacs']:>7.1f} "
                  f"{r['s_per_sample']:>9.2f} {r['onnx_max_abs_err']:>9.1e}")
        return 0
    if not a.data or not a.config:
        ap.error("--config and --data (or --fullsize) are required")
    scene = Scene(next(iter(find_scenes(a.data).values())), require_labels=False)
    for c in a.config:
        cfg = load_config(c)
        print(json.dumps(profile(cfg, scene.geometry, a.steps, a.threads)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

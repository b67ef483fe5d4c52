"""Training loop (thesis §3.2.3, §3.2.2), one command per model:

    python -m radar_ogm_train.train --config training/configs/first_return.json --data data/sim --out runs/first_return

* first-return models: Adam 1e-4, ReduceLROnPlateau on validation loss (×0.5, min 1e-6),
  best-validation-loss checkpoint;
* PolarNet-style: AdamW 1e-3, weight decay 1e-4, batch 8, plateau on validation mIoU,
  best-validation-mIoU checkpoint;
* temporal: initialised from a single-frame checkpoint (`init_from`), encoder and backbone
  frozen, only the fusion module trains.

Outputs in `--out`: `last.pt` (resumable with `--resume`: model, optimiser, scheduler, RNG
states, epoch), `best.pt`, `log.jsonl` (one JSON object per epoch), `curves.png`, and after
training the ONNX export(s) with model card and parity fixtures (`--export-name`).
`torchrun --nproc_per_node K -m radar_ogm_train.train …` runs DDP (NCCL on GPUs, gloo on CPU).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, DistributedSampler, RandomSampler, Subset
from tqdm import tqdm

from . import losses as L
from .data import FrameDataset, Scene, find_scenes, loso_splits, protocol_split
from .metrics import SequenceMetrics, first_return_from_open
from .models import PolarNetModel, TemporalModel, build_model, model_input, warm_start_from_doppler_max

DEFAULTS = {
    "name": "model",
    "model": {"kind": "first_return", "encoder": "dse", "widths": [8, 16, 32, 64, 128]},
    "loss": "combined",
    "cdf_width": 2.0,
    "loss_lambda": [0.5, 0.5],  # (λ_Lovász, λ_CDF) of `combined` / `radar_aware` (eq. 3.44)
    "optimizer": None,  # default per model kind (see optimizer_config)
    "scheduler": {"factor": 0.5, "patience": 2, "min_lr": 1e-6},
    "batch_size": 4,
    "epochs": 10,
    "steps_per_epoch": None,  # None: one pass over the training frames
    "max_minutes": None,
    "split": None,  # None: the 7-scene protocol; or {"train": [...], "val": [...], "test": [...]}
    "loso_fold": None,  # 0..6: leave-one-scene-out fold instead of `split`
    "mirror_p": 0.5,
    "doppler_flip_p": 0.0,
    "doppler_roll": False,
    "azimuth_shift": 0,
    "frame_stride": 1,
    "val_stride": 1,
    "max_frames_per_scene": None,
    "seed": 0,
    "init_from": None,
    "freeze_single_frame": True,
    "norm_fit_frames": 32,
    "ema_decay": None,  # None: validate and ship the trained weights; d in (0, 1): their EMA (see WeightEma)
    "num_workers": 0,
    "threads": 2,
}


def load_config(path: str | None, overrides: dict | None = None) -> dict:
    cfg = json.loads(json.dumps(DEFAULTS))
    if path:
        user = json.loads(Path(path).read_text())
        unknown = set(user) - set(DEFAULTS)
        if unknown:
            raise SystemExit(f"{path}: unknown config key(s) {sorted(unknown)}; known: {sorted(DEFAULTS)}")
        for k, v in user.items():
            if isinstance(v, dict) and isinstance(cfg.get(k), dict):
                cfg[k].update(v)
            else:
                cfg[k] = v
    for k, v in (overrides or {}).items():
        if v is not None:
            cfg[k] = v
    return cfg


def optimizer_config(cfg: dict) -> dict:
    if cfg.get("optimizer"):
        return cfg["optimizer"]
    if cfg["model"].get("kind") == "polarnet":
        return {"kind": "adamw", "lr": 1e-3, "weight_decay": 1e-4}
    return {"kind": "adam", "lr": 1e-4, "weight_decay": 0.0}


def parameter_groups(model: torch.nn.Module, oc: dict) -> list[dict]:
    """The optimiser's parameter groups: `oc["groups"]` (optional) is a list of
    `{"prefix": P, "lr": LR}`; a trainable parameter whose name starts with the first matching
    P trains at that LR, every other one at `oc["lr"]` (the first group, the one the log's `lr`
    shows). The plateau schedule scales every group by the same factor. A prefix that matches
    no trainable parameter is an error, so a typo cannot silently train everything at the base
    rate."""
    rules = oc.get("groups") or []
    for i, g in enumerate(rules):
        if not isinstance(g, dict) or not isinstance(g.get("prefix"), str) or not isinstance(g.get("lr"), (int, float)):
            raise SystemExit(f"optimizer.groups[{i}]: needs {{\"prefix\": str, \"lr\": number}}, got {g!r}")
    buckets: list[list] = [[] for _ in range(len(rules) + 1)]
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        k = next((i + 1 for i, g in enumerate(rules) if name.startswith(g["prefix"])), 0)
        buckets[k].append(p)
    for i, g in enumerate(rules):
        if not buckets[i + 1]:
            raise SystemExit(f"optimizer.groups[{i}]: prefix `{g['prefix']}` matches no trainable parameter")
    out = [{"params": buckets[0], "lr": float(oc["lr"])}] if buckets[0] else []
    out += [{"params": b, "lr": float(g["lr"])} for g, b in zip(rules, buckets[1:])]
    return out


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def rank_info():
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


def setup_distributed(device: str) -> None:
    if int(os.environ.get("WORLD_SIZE", "1")) > 1 and not dist.is_initialized():
        backend = "nccl" if device.startswith("cuda") else "gloo"
        dist.init_process_group(backend=backend)


class Trainer:
    def __init__(self, cfg: dict, data: str, out: str, device: str = "cpu", quiet: bool = False):
        self.cfg = cfg
        self.out = Path(out)
        self.device = torch.device(device)
        self.rank, self.world = rank_info()
        self.quiet = quiet or self.rank != 0
        torch.set_num_threads(max(1, int(cfg["threads"])))
        seed_everything(int(cfg["seed"]) + self.rank)
        split = self.resolve_split(data)
        self.split = split
        found = find_scenes(data)
        missing = [n for n in split["train"] + split["val"] if n not in found]
        if missing:
            raise SystemExit(f"{data}: scene folder(s) {missing} missing")
        self.kind = cfg["model"].get("kind", "first_return")
        history = int(cfg["model"].get("frames", 3)) if self.kind == "temporal" else 1
        mk = lambda nums, stride, train=False: FrameDataset(  # noqa: E731
            [Scene(found[n]) for n in nums], history=history, frame_stride=stride,
            max_frames_per_scene=cfg["max_frames_per_scene"], seed=int(cfg["seed"]) + self.rank,
            mirror_p=float(cfg["mirror_p"]) if train else 0.0,
            doppler_flip_p=float(cfg["doppler_flip_p"]) if train else 0.0,
            doppler_roll=bool(cfg["doppler_roll"]) if train else False,
            azimuth_shift=int(cfg["azimuth_shift"]) if train else 0)
        self.train_set = mk(split["train"], int(cfg["frame_stride"]), train=True)
        self.val_set = mk(split["val"], int(cfg["val_stride"]))
        self.test_set = mk([n for n in split.get("test", []) if n in found], 1) if split.get("test") and all(
            n in found for n in split["test"]) else None
        self.geometry = self.train_set.geometry
        self.geometry_json = next(iter(self.train_set.scenes.values())).meta.get("geometry")
        self.model = self.build_model().to(self.device)
        self.ema = WeightEma(self.model, cfg["ema_decay"]) if cfg.get("ema_decay") is not None else None
        oc = optimizer_config(cfg)
        params = parameter_groups(self.model, oc)
        if oc["kind"] == "adam":
            self.opt = torch.optim.Adam(params, lr=oc["lr"], weight_decay=oc.get("weight_decay", 0.0))
        elif oc["kind"] == "adamw":
            self.opt = torch.optim.AdamW(params, lr=oc["lr"], weight_decay=oc.get("weight_decay", 1e-4))
        else:
            raise SystemExit(f"unknown optimizer `{oc['kind']}` (adam, adamw)")
        self.monitor = "val_miou" if self.kind == "polarnet" else "val_loss"
        sc = cfg["scheduler"]
        self.sched = torch.optim.lr_scheduler.ReduceLROnPlateau(
            self.opt, mode="max" if self.monitor == "val_miou" else "min", factor=sc["factor"],
            patience=sc["patience"], min_lr=sc["min_lr"])
        self.ddp = None
        if self.world > 1:
            self.ddp = torch.nn.parallel.DistributedDataParallel(
                self.model, device_ids=[self.device.index] if self.device.type == "cuda" else None)
        self.epoch = 0
        self.best = None
        self.history: list[dict] = []
        self.elapsed = 0.0

    # ---- set-up --------------------------------------------------------------------------
    def resolve_split(self, data) -> dict:
        if self.cfg.get("loso_fold") is not None:
            nums = sorted(find_scenes(data))
            return loso_splits(nums)[int(self.cfg["loso_fold"])]
        return self.cfg.get("split") or protocol_split()

    def build_model(self):
        cfg = self.cfg
        if self.kind == "temporal" and cfg.get("init_from"):
            ck = torch.load(cfg["init_from"], map_location="cpu", weights_only=False)
            # The temporal config restates the single-frame architecture (evaluation and export
            # rebuild the model from it), so it must be the one of the checkpoint.
            defaults = {"encoder": "dse", "widths": [8, 16, 32, 64, 128], "enc_channels": 16, "cat_channels": None,
                        "head": "softmax", "maxskip_norm": "cube", "mirror_average": False}
            for key, default in defaults.items():
                want = ck["config"]["model"].get(key, default)
                have = cfg["model"].get(key, default)
                if (list(want) if isinstance(want, (list, tuple)) else want) != (
                        list(have) if isinstance(have, (list, tuple)) else have):
                    raise ValueError(f"temporal config model.{key} = {have!r} but the single-frame checkpoint "
                                     f"{cfg['init_from']} was trained with {want!r}")
            single = build_model(ck["config"]["model"], self.geometry)
            single.load_state_dict(ck["model"])
            model = TemporalModel.from_single_frame(single, int(cfg["model"].get("frames", 3)))
            if cfg.get("freeze_single_frame", True):
                model.freeze_single_frame()
            return model
        model = build_model(cfg["model"], self.geometry)
        if not isinstance(model, PolarNetModel):
            self.fit_norm(model)
        if cfg.get("init_from"):
            self.init_single_frame(model, cfg["init_from"])
        return model

    def init_single_frame(self, model, path: str) -> None:
        """`init_from` for a single-frame model: a checkpoint of the same architecture is loaded
        as it is (training goes on from it, with a fresh optimiser and schedule); a `doppler_max`
        checkpoint warm-starts a `dse_maxskip` model with `maxskip_norm: "own"`
        (`warm_start_from_doppler_max`: it starts as exactly that model)."""
        if self.kind != "first_return":
            raise ValueError(f"init_from is for first-return and temporal models, not `{self.kind}`")
        ck = torch.load(path, map_location="cpu", weights_only=False)
        src_cfg = ck["config"]["model"]
        source = build_model(src_cfg, self.geometry)
        source.load_state_dict(ck["model"])
        if src_cfg.get("encoder", "dse") == self.cfg["model"].get("encoder", "dse") and \
                set(source.state_dict()) == set(model.state_dict()):
            model.load_state_dict(ck["model"])
        else:
            warm_start_from_doppler_max(model, source)

    @torch.no_grad()
    def fit_norm(self, model) -> None:
        """Fit the input normalisation on evenly spaced training frames (deterministic, so
        every DDP rank gets the same values)."""
        n = min(int(self.cfg["norm_fit_frames"]), len(self.train_set))
        idx = np.linspace(0, len(self.train_set) - 1, n).round().astype(int)
        cubes = torch.stack([self.train_set[int(i)]["cube"] for i in idx])
        if cubes.dim() == 5:
            cubes = cubes.flatten(0, 1)
        model.front.fit_norm(cubes)

    # ---- steps ---------------------------------------------------------------------------
    def loss_of(self, out, batch):
        t = batch["first_return"].to(self.device)
        mask = batch["mask"].to(self.device)
        if self.kind == "polarnet":
            return L.polarnet_bce(out, t, mask)
        ra_max = None
        if self.cfg["loss"] == "radar_aware":
            cube = batch["cube"]
            cube = cube[:, -1] if cube.dim() == 5 else cube
            ra_max = cube.amax(dim=1).to(self.device)
        return L.first_return_loss(self.cfg["loss"], out, t, mask, ra_max, float(self.cfg["cdf_width"]),
                                   lam=tuple(float(x) for x in self.cfg["loss_lambda"]))

    def forward(self, batch, train: bool):
        if train:
            net = self.ddp if self.ddp is not None else self.model
        else:
            net = self.ema.model if self.ema is not None else self.model
        return net(model_input(self.model, batch["cube"].to(self.device)))

    def train_epoch(self) -> dict:
        self.model.train()
        bs = int(self.cfg["batch_size"])
        steps = self.cfg["steps_per_epoch"]
        self.train_set.set_epoch(self.epoch, int(self.cfg["seed"]) + 1000 * self.rank)
        if self.world > 1:
            sampler = DistributedSampler(self.train_set, shuffle=True, seed=int(self.cfg["seed"]))
            sampler.set_epoch(self.epoch)
        else:
            g = torch.Generator().manual_seed(int(self.cfg["seed"]) * 100003 + self.epoch)
            sampler = RandomSampler(self.train_set, generator=g,
                                    num_samples=None if steps is None else int(steps) * bs)
        loader = DataLoader(self.train_set, batch_size=bs, sampler=sampler, num_workers=int(self.cfg["num_workers"]),
                            drop_last=True, collate_fn=collate)
        total = len(loader) if steps is None else min(len(loader), int(steps))
        losses, n, t0 = [], 0, time.time()
        bar = tqdm(loader, total=total, desc=f"epoch {self.epoch} train", disable=self.quiet, leave=False)
        for i, batch in enumerate(bar):
            if i >= total:
                break
            out = self.forward(batch, train=True)
            loss = self.loss_of(out, batch)
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            if self.ema is not None:
                self.ema.update(self.model)
            losses.append(loss.item())
            n += batch["cube"].shape[0]
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.4f}")
            if self.world == 1 and self.budget_exceeded(time.time() - t0):
                break  # (under DDP all ranks must run the same steps)
        dt = time.time() - t0
        return {"train_loss": float(np.mean(losses)) if losses else float("nan"), "train_samples": n * self.world,
                "train_s": dt, "s_per_sample": dt / max(n, 1)}

    def budget_exceeded(self, epoch_s: float) -> bool:
        mm = self.cfg.get("max_minutes")
        return mm is not None and (self.elapsed + epoch_s) > 60.0 * float(mm)

    @torch.no_grad()
    def evaluate(self, dataset, desc="val") -> dict:
        self.model.eval()
        if self.ema is not None:
            self.ema.model.eval()
        loader = DataLoader(dataset, batch_size=int(self.cfg["batch_size"]), shuffle=False, collate_fn=collate)
        seq = SequenceMetrics(self.geometry.range_bin_m)
        losses, weights = [], []
        for batch in tqdm(loader, desc=desc, disable=self.quiet, leave=False):
            out = self.forward(batch, train=False)
            losses.append(float(self.loss_of(out, batch)))
            weights.append(batch["cube"].shape[0])
            t = batch["first_return"].numpy()
            mask = batch["mask"].numpy()
            if self.kind == "polarnet":
                prob = torch.sigmoid(out[:, 0]).numpy()
                pred = first_return_from_open(prob, mask)
                grid = np.where(prob > 0.5, 0, 2).astype(np.int8)
                seq.add_grids(grid, pred, t, mask)
            else:
                seq.add_first_returns(out.argmax(dim=-1).numpy(), t, mask)
        s = seq.summary()
        s["loss"] = float(np.average(losses, weights=weights))
        return s

    # ---- checkpoints ---------------------------------------------------------------------
    def state(self, best: bool = False) -> dict:
        """A checkpoint. With `ema_decay` set, `last.pt` holds the trained weights under `model`
        and their average under `ema` (to resume both); `best.pt` holds the weights that were
        validated, the average, under `model` (what evaluation, warm starts and export load)."""
        weights = self.ema.model.state_dict() if (best and self.ema is not None) else self.model.state_dict()
        extra = {"ema": self.ema.state_dict()} if (self.ema is not None and not best) else {}
        return {
            **extra,
            "config": self.cfg, "model": weights, "optimizer": self.opt.state_dict(),
            "scheduler": self.sched.state_dict(), "epoch": self.epoch, "best": self.best, "history": self.history,
            "elapsed": self.elapsed, "split": self.split,
            "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
        }

    def save(self, name: str) -> None:
        if self.rank == 0:
            self.out.mkdir(parents=True, exist_ok=True)
            tmp = self.out / f".{name}.tmp"
            torch.save(self.state(best=name == "best.pt"), tmp)
            os.replace(tmp, self.out / name)

    def resume(self) -> bool:
        p = self.out / "last.pt"
        if not p.exists():
            return False
        ck = torch.load(p, map_location=self.device, weights_only=False)
        self.model.load_state_dict(ck["model"])
        if self.ema is not None:
            if "ema" not in ck:
                raise SystemExit(f"{p}: config sets ema_decay but the checkpoint has no `ema` weights to resume")
            self.ema.load_state_dict(ck["ema"])
        self.opt.load_state_dict(ck["optimizer"])
        self.sched.load_state_dict(ck["scheduler"])
        self.epoch, self.best, self.history, self.elapsed = ck["epoch"], ck["best"], ck["history"], ck["elapsed"]
        torch.set_rng_state(ck["rng"]["torch"])
        np.random.set_state(ck["rng"]["numpy"])
        random.setstate(ck["rng"]["python"])
        return True

    # ---- the loop ------------------------------------------------------------------------
    def fit(self) -> list[dict]:
        epochs = int(self.cfg["epochs"])
        if self.rank == 0 and not self.history:
            # A fresh run (not resumed) in a used folder starts its own per-epoch log instead of
            # appending to the previous run's lines.
            (self.out / "log.jsonl").unlink(missing_ok=True)
        while self.epoch < epochs:
            if self.budget_exceeded(0.0):
                break
            tr = self.train_epoch()
            self.elapsed += tr["train_s"]
            t0 = time.time()
            val = self.evaluate(self.val_set) if self.rank == 0 else None
            val_s = time.time() - t0
            self.elapsed += val_s
            rec = {"epoch": self.epoch, **tr, "val_s": val_s, "lr": self.opt.param_groups[0]["lr"]}
            if val is not None:
                rec.update({f"val_{k}": v for k, v in val.items()})
            improved = False
            if self.rank == 0:
                score = rec[self.monitor]
                self.sched.step(score)
                better = (self.best is None or (score > self.best if self.monitor == "val_miou" else score < self.best))
                if better and math.isfinite(score):
                    self.best, improved = score, True
            rec["best"] = improved
            self.history.append(rec)
            self.epoch += 1
            if self.rank == 0:
                if improved:
                    self.save("best.pt")
                self.save("last.pt")
                with open(self.out / "log.jsonl", "a") as f:
                    f.write(json.dumps(rec) + "\n")
                plot_curves(self.history, self.out / "curves.png", self.monitor)
                if not self.quiet:
                    print(f"epoch {rec['epoch']}: train {rec['train_loss']:.4f}  val {rec['val_loss']:.4f}  "
                          f"mIoU {rec['val_miou']:.3f}  MAE {rec['val_mae_m']:.2f} m  "
                          f"({rec['s_per_sample']:.3f} s/sample){'  *best*' if improved else ''}", flush=True)
            if self.world > 1:
                self.sync_scheduler()
        return self.history

    def sync_scheduler(self) -> None:
        lr = torch.tensor([g["lr"] for g in self.opt.param_groups], dtype=torch.float64)
        dist.broadcast(lr, 0)
        for g, v in zip(self.opt.param_groups, lr.tolist()):
            g["lr"] = v

    def load_best(self) -> None:
        p = self.out / "best.pt"
        if p.exists():
            weights = torch.load(p, map_location=self.device, weights_only=False)["model"]
            self.model.load_state_dict(weights)
            if self.ema is not None:  # evaluation runs the average, which best.pt holds
                self.ema.model.load_state_dict(weights)


class WeightEma:
    """Exponential moving average of a model's weights (Polyak averaging):
    after every optimiser step θ̄ ← d·θ̄ + (1 − d)·θ for floating-point parameters and buffers
    (batch-norm statistics included); integer buffers are copied. It starts at the initial
    weights, so it suits warm-started runs and runs far longer than 1 / (1 − d) steps."""

    def __init__(self, model: torch.nn.Module, decay: float):
        decay = float(decay)
        if not 0.0 < decay < 1.0:
            raise ValueError(f"ema_decay must lie in (0, 1), got {decay}")
        import copy

        self.decay = decay
        self.model = copy.deepcopy(model)
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.steps = 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        src = model.state_dict()
        for k, v in self.model.state_dict().items():
            if v.is_floating_point():
                v.lerp_(src[k].detach(), 1.0 - self.decay)
            else:
                v.copy_(src[k])
        self.steps += 1

    def state_dict(self) -> dict:
        return {"model": self.model.state_dict(), "steps": self.steps, "decay": self.decay}

    def load_state_dict(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.steps = int(state["steps"])


def collate(items):
    return {
        "cube": torch.stack([i["cube"] for i in items]),
        "first_return": torch.stack([i["first_return"] for i in items]),
        "mask": torch.stack([i["mask"] for i in items]),
        "scene": torch.tensor([i["scene"] for i in items]),
        "t": torch.tensor([i["t"] for i in items]),
    }


def plot_curves(history: list[dict], path: Path, monitor: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(ep, [h["train_loss"] for h in history], "o-", label="train")
    ax[0].plot(ep, [h.get("val_loss", np.nan) for h in history], "o-", label="validation")
    ax[0].set_title("loss")
    ax[0].legend()
    ax[1].plot(ep, [h.get("val_miou", np.nan) for h in history], "o-")
    ax[1].set_title("validation mIoU")
    ax[2].plot(ep, [h.get("val_mae_m", np.nan) for h in history], "o-")
    ax[2].set_title("validation first-return MAE [m]")
    for a in ax:
        a.set_xlabel("epoch")
        a.grid(alpha=0.3)
    fig.suptitle(f"{path.parent.name} (checkpoint by {monitor})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="JSON config (training/configs/*.json)")
    ap.add_argument("--data", required=True, help="folder of scene_N dataset folders (DESIGN.md §4)")
    ap.add_argument("--out", required=True, help="run folder: checkpoints, log.jsonl, curves.png, exports")
    ap.add_argument("--epochs", type=int)
    ap.add_argument("--steps-per-epoch", type=int)
    ap.add_argument("--max-minutes", type=float)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--loso-fold", type=int)
    ap.add_argument("--init-from", help="temporal: single-frame checkpoint (best.pt)")
    ap.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--export-dir", help="where the ONNX model(s) go (default: OUT)")
    ap.add_argument("--export-name", help="file stem of the exported model (default: config name)")
    ap.add_argument("--no-export", action="store_true")
    a = ap.parse_args(argv)
    cfg = load_config(a.config, {"epochs": a.epochs, "steps_per_epoch": a.steps_per_epoch, "max_minutes": a.max_minutes,
                                 "seed": a.seed, "loso_fold": a.loso_fold, "init_from": a.init_from})
    device = a.device
    if device.startswith("cuda") and "LOCAL_RANK" in os.environ:
        device = f"cuda:{int(os.environ['LOCAL_RANK'])}"
        torch.cuda.set_device(device)
    setup_distributed(device)
    tr = Trainer(cfg, a.data, a.out, device)
    resumed = a.resume and tr.resume()
    if tr.rank == 0:
        print(f"{cfg['name']}: {len(tr.train_set)} train / {len(tr.val_set)} val frames, split {tr.split}, "
              f"{sum(p.numel() for p in tr.model.parameters())} params{' (resumed)' if resumed else ''}", flush=True)
    t0 = time.time()
    tr.fit()
    wall = time.time() - t0
    if tr.rank == 0:
        tr.load_best()
        result = {"val": tr.evaluate(tr.val_set, "val (best)")}
        if tr.test_set is not None:
            result["test"] = tr.evaluate(tr.test_set, "test")
        result.update({"epochs": tr.epoch, "train_time_s": tr.elapsed, "wall_s_this_run": wall})
        (tr.out / "result.json").write_text(json.dumps(result, indent=2))
        print(json.dumps(result, indent=2))
        if not a.no_export:
            from .complexity import summary
            from .export import export_trained, parity_input

            training = {
                "data": str(a.data), "split": tr.split, "seed": cfg["seed"], "config": cfg,
                "command": " ".join(shlex.quote(x) for x in ["python", "-m", "radar_ogm_train.train"] + sys.argv[1:]),
                "train_time_s": tr.elapsed, "epochs": tr.epoch, "device": str(tr.device),
                "torch": torch.__version__,
            }
            x = parity_input("polarnet" if tr.kind == "polarnet" else "first_return", tr.geometry)
            if tr.kind == "temporal":
                x = x.unsqueeze(1).repeat(1, tr.model.frames, 1, 1, 1)
            card = {"metrics": result, "complexity": summary(tr.model.cpu(), x)}
            paths = export_trained(tr.model.cpu(), a.export_dir or a.out, a.export_name or cfg["name"], tr.geometry,
                                   training, card, tr.geometry_json)
            print("exported:", ", ".join(str(p) for p in paths))
    if dist.is_initialized():
        dist.destroy_process_group()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Combine separately trained single-frame first-return checkpoints into one model
(`FirstReturnEnsemble`: the log of the mean of the members' distributions), score it on the
members' validation split and the test scene, and export it as one `first_return` graph:

    python -m radar_ogm_train.ensemble --member runs/first_return_a/best.pt \
        --member runs/first_return_b/best.pt --mirror-average --data data/sim \
        --out runs/first_return --export-dir models --export-name first_return

`OUT/best.pt` is a checkpoint that `evaluate --checkpoint` and `load_model` rebuild (model
kind `ensemble`); `OUT/result.json` holds the validation (the members' `val_stride`) and test
metrics. The card's `training.train_time_s` is the cost of the whole chain of every member
(its own run plus every `init_from` stage before it, read from the checkpoints), and
`training.members` lists each chain. Errors (an unreadable checkpoint, members of another
kind, members trained on different splits) stop with a message naming the member.
"""

from __future__ import annotations

import argparse
import json
import pickle
import shlex
import sys
from pathlib import Path

import torch

from .data import FrameDataset, Scene, find_scenes
from .models import FirstReturnEnsemble, FirstReturnModel, build_model


class EnsembleError(ValueError):
    """A member checkpoint that cannot join the ensemble."""


def load_checkpoint(path: str | Path) -> dict:
    try:
        ck = torch.load(str(path), map_location="cpu", weights_only=False)
    except (OSError, RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as e:
        raise EnsembleError(f"{path}: cannot read the checkpoint ({e})") from e
    if not isinstance(ck, dict) or "config" not in ck or "model" not in ck:
        raise EnsembleError(f"{path}: not a training checkpoint (no `config` / `model`)")
    return ck


def run_time_s(path: Path, ck: dict) -> float:
    """The training time of the whole run that wrote checkpoint `path`: `best.pt` is saved at
    the best epoch, so its own `elapsed` misses the epochs after it; the run's `result.json`
    (written when it finished) or else its `last.pt` has the whole run's."""
    result = path.parent / "result.json"
    if result.is_file():
        try:
            return float(json.loads(result.read_text())["train_time_s"])
        except (OSError, KeyError, ValueError, TypeError) as e:
            raise EnsembleError(f"{result}: no readable `train_time_s` ({e})") from e
    last = path.parent / "last.pt"
    if last.is_file() and last != path:
        return float(load_checkpoint(last).get("elapsed", 0.0))
    return float(ck.get("elapsed", 0.0))


def checkpoint_chain(path: str | Path, depth: int = 0) -> list[dict]:
    """The training stages behind a checkpoint, first stage first: for it and every `init_from`
    before it, {checkpoint, config name, seed, epochs (of the checkpoint), train_time_s (of the
    whole run, `run_time_s`)}."""
    if depth > 16:
        raise EnsembleError(f"{path}: `init_from` chain deeper than 16 stages (a cycle?)")
    ck = load_checkpoint(path)
    cfg = ck["config"]
    stage = {"checkpoint": str(path), "config": cfg.get("name"), "seed": cfg.get("seed"),
             "epochs": ck.get("epoch"), "train_time_s": run_time_s(Path(path), ck)}
    before = checkpoint_chain(cfg["init_from"], depth + 1) if cfg.get("init_from") else []
    return before + [stage]


def build_ensemble(paths: list[str], geometry, mirror_average: bool) -> tuple[FirstReturnEnsemble, dict, list[dict]]:
    """The ensemble of the checkpoints at `paths`, their common split, and each member's
    model section (with `mirror_average` set as asked)."""
    members, sections, split = [], [], None
    for i, p in enumerate(paths):
        ck = load_checkpoint(p)
        section = dict(ck["config"]["model"])
        if section.get("kind", "first_return") != "first_return":
            raise EnsembleError(f"member {i} ({p}): model kind `{section.get('kind')}`, not a single-frame first_return")
        if split is None:
            split = ck.get("split")
        elif ck.get("split") != split:
            raise EnsembleError(f"member {i} ({p}) was trained on split {ck.get('split')}, member 0 on {split}")
        section["mirror_average"] = bool(mirror_average)
        m = build_model(section, geometry)
        if not isinstance(m, FirstReturnModel):
            raise EnsembleError(f"member {i} ({p}) does not build a single-frame first-return model")
        try:
            m.load_state_dict(ck["model"])
        except RuntimeError as e:
            raise EnsembleError(f"member {i} ({p}): weights do not fit its config ({e})") from e
        members.append(m.eval())
        sections.append(section)
    return FirstReturnEnsemble(members).eval(), split, sections


def main(argv=None) -> int:
    from .evaluate import score

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--member", action="append", required=True, help="a member's best.pt (repeat, at least two)")
    ap.add_argument("--mirror-average", action="store_true", help="each member averaged with its azimuth mirror")
    ap.add_argument("--data", required=True, help="folder of scene_N dataset folders")
    ap.add_argument("--out", required=True, help="folder for best.pt and result.json")
    ap.add_argument("--name", default="first_return", help="config name recorded in the checkpoint")
    ap.add_argument("--export-dir", help="where the ONNX model goes (default: OUT)")
    ap.add_argument("--export-name", help="file stem of the exported model (default: --name)")
    ap.add_argument("--no-export", action="store_true")
    a = ap.parse_args(argv)
    if len(a.member) < 2:
        ap.error("an ensemble needs at least two --member checkpoints")
    torch.set_num_threads(2)
    found = find_scenes(a.data)
    try:
        first = load_checkpoint(a.member[0])
        split = first.get("split") or {}
        missing = [n for k in ("val", "test") for n in split.get(k, []) if n not in found]
        if missing or not split.get("val"):
            raise EnsembleError(f"{a.data}: the members' split {split} needs scene(s) {missing} that are not there")
        val = FrameDataset([Scene(found[n]) for n in split["val"]], frame_stride=int(first["config"].get("val_stride", 1)))
        model, split, sections = build_ensemble(a.member, val.geometry, a.mirror_average)
        chains = [checkpoint_chain(p) for p in a.member]
    except EnsembleError as e:
        raise SystemExit(f"ensemble: {e}")
    total = sum(s["train_time_s"] for chain in chains for s in chain)
    result = {"val": score(model, val)}
    if split.get("test"):
        result["test"] = score(model, FrameDataset([Scene(found[n]) for n in split["test"]]))
    result["train_time_s"] = total
    cfg = {"name": a.name, "model": {"kind": "ensemble", "members": sections}, "seed": None,
           "val_stride": first["config"].get("val_stride", 1)}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.save({"config": cfg, "model": model.state_dict(), "split": split, "elapsed": total,
                "members": [str(p) for p in a.member], "chains": chains}, out / "best.pt")
    (out / "result.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    if not a.no_export:
        from .complexity import summary
        from .export import export_trained, parity_input

        geometry_json = next(iter(val.scenes.values())).meta.get("geometry")
        training = {
            "data": str(a.data), "split": split, "config": cfg, "members": chains,
            "mirror_average": bool(a.mirror_average),
            "command": " ".join(shlex.quote(x) for x in ["python", "-m", "radar_ogm_train.ensemble"] + sys.argv[1:]),
            "train_time_s": total, "device": "cpu", "torch": torch.__version__,
        }
        x = parity_input("first_return", val.geometry)
        card = {"metrics": result, "complexity": summary(model, x)}
        paths = export_trained(model, a.export_dir or a.out, a.export_name or a.name, val.geometry, training, card,
                               geometry_json)
        print("exported:", ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

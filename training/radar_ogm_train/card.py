"""Complete a shipped model's card (`models/NAME.card.json`) with what the training run does not
know: how its dataset was generated, the one command that reproduces it, and the test-scene
table with the two controls from `radar_ogm_train.evaluate` (`models/NAME.eval.json`).

    python -m radar_ogm_train.card models/first_return.card.json models/first_return.eval.json \
        --dataset-command "radar-ogm simulate --geometry compact --scenes 7 --frames 500 --seed 0 --config training/sim_data.json --out data/sim" \
        --reproduce "scripts/train-model.sh first_return"
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def complete(card_path: Path, eval_path: Path, dataset_command: str, reproduce: str,
             previous_stages: list[Path] | None = None, retest: str | None = None) -> dict:
    """`previous_stages`: the cards of the models this one was initialised from (its
    `init_from` chain), or a stage's checkpoint (`.pt`, a stage not shipped by itself: it and
    every `init_from` checkpoint before it); their training times are listed and summed into
    `training.total_train_time_s`, the cost of reproducing this model from scratch.

    `retest`: the test scene changed after training (its train and validation scenes did not):
    `metrics.test` is replaced by the evaluation's model row and `metrics.test_note` says why
    and how it was measured; without it `metrics.test` stays what the training run measured."""
    card = json.loads(card_path.read_text())
    ev = json.loads(eval_path.read_text())
    card.setdefault("training", {})["dataset_command"] = dataset_command
    card["training"]["reproduce"] = reproduce
    total = float(card["training"].get("train_time_s", 0.0))
    stages = []
    for prev in previous_stages or []:
        if Path(prev).suffix == ".pt":
            # a stage that is not shipped by itself: its checkpoint and every `init_from` before it
            from .ensemble import EnsembleError, checkpoint_chain

            try:
                chain = checkpoint_chain(prev)
            except EnsembleError as e:
                raise SystemExit(str(e))
            for st in chain:
                stages.append({"checkpoint": st["checkpoint"], "config": st["config"],
                               "total_train_time_s": st["train_time_s"]})
                total += st["train_time_s"]
            continue
        try:
            pt = json.loads(Path(prev).read_text())["training"]
        except (OSError, KeyError, json.JSONDecodeError) as e:
            raise SystemExit(f"{prev}: not a completed model card ({e})")
        prev_total = float(pt.get("total_train_time_s", pt.get("train_time_s", 0.0)))
        stages.append({"card": Path(prev).name, "reproduce": pt.get("reproduce"), "total_train_time_s": prev_total})
        total += prev_total
    if stages:
        card["training"]["previous_stages"] = stages
    card["training"]["total_train_time_s"] = total
    rows = ev["rows"]
    keep = ("iou_free", "iou_unfree", "miou", "mae_m", "mae_var_m2", "frames")
    card["test_controls"] = {
        "evaluated": ev.get("evaluated"),
        "split": ev.get("split"),
        **{name: {k: row[k] for k in keep if k in row} for name, row in rows.items()},
        "notes": "model: the exported checkpoint on the test scene; shuffled_input: the same model fed "
                 "the cube of a frame of the first training scene instead (frame k gets frame k mod n); "
                 "prior: the no-radar per-column median first return of the training scenes.",
    }
    if retest is not None:
        metrics = card.setdefault("metrics", {})
        metrics["test"] = {k: v for k, v in rows["model"].items()}
        source = {k: ev[k] for k in ("checkpoint", "onnx", "onnx_head") if k in ev}
        metrics["test_note"] = f"{retest} (re-evaluated from {json.dumps(source)})"
    card_path.write_text(json.dumps(card, indent=2))
    return card


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("card")
    ap.add_argument("eval")
    ap.add_argument("--dataset-command", required=True)
    ap.add_argument("--reproduce", required=True)
    ap.add_argument("--previous-stage", action="append", default=[],
                    help="card (or checkpoint, .pt) of a model this one was initialised from (repeatable)")
    ap.add_argument("--retest", metavar="REASON",
                    help="the test scene changed after training: replace metrics.test by the evaluation "
                         "and record REASON")
    a = ap.parse_args(argv)
    complete(Path(a.card), Path(a.eval), a.dataset_command, a.reproduce, [Path(p) for p in a.previous_stage],
             a.retest)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

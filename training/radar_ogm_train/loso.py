"""Leave-one-scene-out evaluation of one config (the thesis' Table 4.2 protocol).

For each fold K (test scene K+1, validation the next scene cyclically, training the other five;
`data.loso_splits`) this trains the config with `--loso-fold K` into OUT/fK and scores the
held-out scene with `evaluate` (the model, the model fed another scene's radar, and the no-radar
prior fitted on the fold's training scenes) into OUT/fK/eval.json. A fold whose eval.json is
there is skipped and an interrupted fold resumes from its last.pt, so the command can be
rerun until it is complete. Then it writes OUT/loso.md and OUT/loso.json: one row per held-out
scene and the macro mean and standard deviation over the scenes, as the thesis reports them;
with `--baselines` (a `radar-ogm baselines --json` report of the same dataset) the rows also
carry `prior-loso` and `cfar-ism` on the same frames.

    python -m radar_ogm_train.loso --config training/configs/first_return_doppler_max.json \\
        --data data/sim --out runs/loso --epochs 10 [--baselines b.json] [--folds 0,3]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

from .data import DatasetError, find_scenes, loso_splits

# Thesis Table 4.2 (the proposed single-frame model on RaDelft): MAE m, mIoU per held-out scene.
THESIS = {1: (7.58, 0.72), 2: (5.43, 0.80), 3: (3.97, 0.81), 4: (6.50, 0.77), 5: (5.14, 0.81), 6: (5.38, 0.80),
          7: (6.28, 0.76)}


class LosoError(ValueError):
    """A fold result or baselines report that cannot be read."""


def run_fold(k: int, config: str, data: str, out: Path, epochs: int | None, steps: int | None) -> Path:
    """Train and score fold `k` unless its eval.json exists; returns that file."""
    fold = out / f"f{k}"
    ev = fold / "eval.json"
    if ev.exists():
        return ev
    cmd = [sys.executable, "-m", "radar_ogm_train.train", "--config", config, "--data", data, "--out", str(fold),
           "--loso-fold", str(k), "--no-export"]
    if epochs is not None:
        cmd += ["--epochs", str(epochs)]
    if steps is not None:
        cmd += ["--steps-per-epoch", str(steps)]
    if (fold / "last.pt").exists():
        cmd.append("--resume")
    subprocess.run(cmd, check=True)
    subprocess.run([sys.executable, "-m", "radar_ogm_train.evaluate", "--checkpoint", str(fold / "best.pt"),
                    "--data", data, "--split", "test", "--out", str(ev)], check=True)
    return ev


def read_baselines(path: str | Path | None) -> dict[int, dict]:
    """`{scene: {"no_hit_share": f, method: {"mae_m", "miou"}}}` from a `radar-ogm baselines --json` report."""
    if path is None:
        return {}
    try:
        report = json.loads(Path(path).read_text())
        out = {}
        for entry in report:
            row = {"no_hit_share": float(entry["no_hit_share"])}
            for m in entry["methods"]:
                row[m["method"]] = {"mae_m": float(m["mae_m"]), "miou": float(m["miou"])}
            out[int(entry["scene"])] = row
        return out
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise LosoError(f"{path}: not a readable baselines report ({e})") from e


def table(out: Path, folds: list[int], baselines: dict[int, dict]) -> dict:
    """Collect the folds' eval.json into rows plus the macro mean ± std over held-out scenes."""
    rows = []
    for k in folds:
        ev = out / f"f{k}" / "eval.json"
        try:
            d = json.loads(ev.read_text())
            scene = int(d["split"]["test"][0])
            r = d["rows"]
            row = {"fold": k, "scene": scene, **{name: {"mae_m": float(r[name]["mae_m"]), "miou": float(r[name]["miou"])}
                                                 for name in ("model", "shuffled_input", "prior")}}
        except (OSError, ValueError, KeyError, TypeError, IndexError) as e:
            raise LosoError(f"{ev}: not a readable fold result ({e})") from e
        b = baselines.get(scene, {})
        for name in ("prior-loso", "cfar-ism"):
            if name in b:
                row[name] = b[name]
        if "no_hit_share" in b:
            row["no_hit_share"] = b["no_hit_share"]
        if scene in THESIS:
            row["thesis"] = {"mae_m": THESIS[scene][0], "miou": THESIS[scene][1]}
        rows.append(row)
    summary = {}
    for name in ("model", "shuffled_input", "prior", "prior-loso", "cfar-ism", "thesis"):
        vals = [r[name] for r in rows if name in r]
        if len(vals) == len(rows) and rows:
            summary[name] = {}
            for metric in ("mae_m", "miou"):
                xs = [v[metric] for v in vals]
                mean = sum(xs) / len(xs)
                summary[name][metric] = {"mean": mean, "std": math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))}
    return {"rows": rows, "macro": summary}


def markdown(t: dict) -> str:
    cols = [c for c in ("model", "shuffled_input", "prior", "prior-loso", "cfar-ism", "thesis")
            if all(c in r for r in t["rows"])]
    heads = {"model": "model", "shuffled_input": "fed another scene's radar", "prior": "prior (fold's train scenes)",
             "prior-loso": "prior-loso (six scenes)", "cfar-ism": "`cfar-ism`", "thesis": "thesis Table 4.2"}
    nh = all("no_hit_share" in r for r in t["rows"])
    lines = ["| held-out scene |" + (" no-hit |" if nh else "") + "".join(f" {heads[c]} |" for c in cols),
             "|---|" + ("---:|" if nh else "") + "---|" * len(cols)]
    for r in t["rows"]:
        cells = "".join(f" {r[c]['mae_m']:.2f} / {r[c]['miou']:.3f} |" for c in cols)
        lines.append(f"| {r['scene']} |" + (f" {100 * r['no_hit_share']:.1f} % |" if nh else "") + cells)
    m = t["macro"]
    lines.append("| macro mean ± std |" + (" |" if nh else "") + "".join(
        f" {m[c]['mae_m']['mean']:.2f} ± {m[c]['mae_m']['std']:.2f} / {m[c]['miou']['mean']:.3f} ± "
        f"{m[c]['miou']['std']:.3f} |" if c in m else " |" for c in cols))
    lines.append("")
    lines.append("MAE m / mIoU on the held-out scene's LiDAR labels (valid mask), all its frames.")
    return "\n".join(lines) + "\n"


def parse_folds(s: str) -> list[int]:
    folds = sorted({int(x) for x in s.split(",") if x.strip()})
    if not folds or any(not 0 <= k <= 6 for k in folds):
        raise argparse.ArgumentTypeError(f"folds are 0..6, got {s!r}")
    return folds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--epochs", type=int, help="override the config's epochs")
    ap.add_argument("--steps-per-epoch", type=int)
    ap.add_argument("--folds", type=parse_folds, default=list(range(7)), help="e.g. 0,3 (default: all seven)")
    ap.add_argument("--baselines", help="a `radar-ogm baselines --json` report of the same dataset")
    a = ap.parse_args(argv)
    try:
        found = find_scenes(a.data)
    except DatasetError as e:
        ap.error(str(e))
    need = sorted({n for f in loso_splits() for n in f["test"]})
    if sorted(found) != need:
        ap.error(f"{a.data}: leave-one-scene-out needs scene_1 … scene_7, found {sorted(found)}")
    try:
        baselines = read_baselines(a.baselines)
    except LosoError as e:
        ap.error(str(e))
    a.out.mkdir(parents=True, exist_ok=True)
    for k in a.folds:
        print(f"fold {k}: test scene {k + 1}", flush=True)
        run_fold(k, a.config, a.data, a.out, a.epochs, a.steps_per_epoch)
    t = table(a.out, a.folds, baselines)
    (a.out / "loso.json").write_text(json.dumps(t, indent=2))
    md = markdown(t)
    (a.out / "loso.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())

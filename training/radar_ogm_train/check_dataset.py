"""Is a dataset folder the complete output of one `radar-ogm simulate` command?

    python -m radar_ogm_train.check_dataset data/sim --scenes 7 --frames 500
    python -m radar_ogm_train.check_dataset data/sim_seed1 --scenes 7 --frames 500 --only 1,3,4,5,7

Exit status 0 when every `scene_N` (N = 1..scenes) has its `scene.json` recording `frames`
frames and its `cubes.npy` and label file `first_return.npy` with that many rows; otherwise 1, with one line per
problem on stderr (absent, interrupted, or another frame count). `scripts/train-model.sh` uses it
to decide whether `data/sim` must be (re)written, so a dataset of another length left by an
experiment is never trained on silently.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def dataset_problems(root: str | Path, scenes: int, frames: int, only: list[int] | None = None) -> list[str]:
    """Every reason why `root` is not `scenes` scenes of `frames` frames (empty: complete);
    with `only`, just those scene numbers (a `simulate --only` run)."""
    root = Path(root)
    problems: list[str] = []
    numbers = list(only) if only else list(range(1, scenes + 1))
    for n in numbers:
        d = root / f"scene_{n}"
        meta = d / "scene.json"
        if not meta.is_file():
            problems.append(f"{meta}: missing")
            continue
        try:
            got = json.loads(meta.read_text()).get("frames")
        except (OSError, json.JSONDecodeError) as e:
            problems.append(f"{meta}: unreadable ({e})")
            continue
        if got != frames:
            problems.append(f"{meta}: {got} frames, expected {frames}")
        for name in ("cubes.npy", "first_return.npy"):
            f = d / name
            if not f.is_file():
                problems.append(f"{f}: missing (an interrupted run?)")
                continue
            try:
                rows = np.load(f, mmap_mode="r").shape[0]
            except (OSError, ValueError, IndexError) as e:
                problems.append(f"{f}: unreadable ({e})")
                continue
            if rows != frames:
                problems.append(f"{f}: {rows} frames, expected {frames}")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root")
    ap.add_argument("--scenes", type=int, required=True)
    ap.add_argument("--frames", type=int, required=True)
    ap.add_argument("--only", help="comma-separated scene numbers to check (as `simulate --only`)")
    a = ap.parse_args(argv)
    only = None
    if a.only:
        try:
            only = [int(x) for x in a.only.split(",")]
        except ValueError:
            ap.error(f"--only: `{a.only}` is not a comma-separated list of scene numbers")
        if any(n < 1 or n > a.scenes for n in only):
            ap.error(f"--only: every scene number must lie in 1..{a.scenes}, got {only}")
    problems = dataset_problems(a.root, a.scenes, a.frames, only)
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

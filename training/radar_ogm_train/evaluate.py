"""Score a checkpoint on a split, with the two controls of the issue's targets table:

* `prior`: the no-radar per-column prior fitted on the train scenes — per azimuth column the
  first-return index that minimises the MAE over the training frames (the median of t in
  that column, no-hit = R counted as a value), predicted for every test frame;
* `shuffled`: the model fed the radar cube of another frame (frame t of the test scene gets
  the cube of a frame of the next training scene, cycling), with the test frame's labels —
  a model that reads the radar must get worse.

    python -m radar_ogm_train.evaluate --checkpoint runs/first_return/best.pt --data data/sim [--split test]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from .data import FrameDataset, Scene, find_scenes
from .metrics import SequenceMetrics, first_return_from_open
from .models import PolarNetModel, build_model, model_input


def column_prior(train: list[Scene]) -> np.ndarray:
    """(A,) median first return per column over all training frames (minimises the MAE)."""
    t = np.concatenate([s.first_return for s in train])
    return np.floor(np.median(t, axis=0)).astype(np.int64)


def load_model(path: str, geometry) -> torch.nn.Module:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    m = build_model(ck["config"]["model"], geometry)  # every kind, temporal included
    m.load_state_dict(ck["model"])
    return m.eval()


@torch.no_grad()
def score(model, dataset, shuffled_from: FrameDataset | None = None, batch: int = 4) -> dict:
    seq = SequenceMetrics(dataset.geometry.range_bin_m)
    loader = DataLoader(dataset, batch_size=batch, shuffle=False)
    k = 0
    for b in tqdm(loader, desc="evaluate", leave=False):
        cube = b["cube"]
        if shuffled_from is not None:
            cube = torch.stack([shuffled_from[(k + i) % len(shuffled_from)]["cube"] for i in range(cube.shape[0])])
        k += cube.shape[0]
        out = model(model_input(model, cube))
        t, mask = b["first_return"].numpy(), b["mask"].numpy()
        if isinstance(model, PolarNetModel):
            prob = torch.sigmoid(out[:, 0]).numpy()
            seq.add_grids(np.where(prob > 0.5, 0, 2).astype(np.int8), first_return_from_open(prob, mask), t, mask)
        else:
            seq.add_first_returns(out.argmax(-1).numpy(), t, mask)
    return seq.summary()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test", choices=["val", "test"])
    ap.add_argument("--out", help="write the table as JSON here")
    a = ap.parse_args(argv)
    torch.set_num_threads(2)
    ck = torch.load(a.checkpoint, map_location="cpu", weights_only=False)
    split = ck["split"]
    found = find_scenes(a.data)
    train = [Scene(found[n]) for n in split["train"]]
    test = [Scene(found[n]) for n in split[a.split]]
    history = int(ck["config"]["model"].get("frames", 3)) if ck["config"]["model"].get("kind") == "temporal" else 1
    ds = FrameDataset(test, history=history)
    model = load_model(a.checkpoint, ds.geometry)
    rows = {"model": score(model, ds)}
    rows["shuffled_input"] = score(model, ds, shuffled_from=FrameDataset(train[:1], history=history))
    prior = column_prior(train)
    seq = SequenceMetrics(ds.geometry.range_bin_m)
    for s in test:
        ts = s.first_return[history - 1:]
        seq.add_first_returns(np.broadcast_to(prior, ts.shape), ts, s.mask)
    rows["prior"] = seq.summary()
    text = json.dumps({"checkpoint": a.checkpoint, "split": split, "evaluated": a.split, "rows": rows}, indent=2)
    print(text)
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

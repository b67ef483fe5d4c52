"""Score a checkpoint on a split, with the two controls of the issue's targets table:

* `prior`: the no-radar per-column prior fitted on the train scenes — per azimuth column the
  first-return index that minimises the MAE over the training frames (the median of t in
  that column, no-hit = R counted as a value), predicted for every test frame;
* `shuffled`: the model fed the radar cube of another frame (frame t of the test scene gets
  the cube of a frame of the next training scene, cycling), with the test frame's labels —
  a model that reads the radar must get worse.

    python -m radar_ogm_train.evaluate --checkpoint runs/first_return/best.pt --data data/sim [--split test]

A shipped ONNX graph is scored the same way, without its checkpoint (`--onnx`; the temporal
model as its two graphs, `--onnx models/temporal_encoder.onnx --onnx-head
models/temporal_fusion_head.onnx`). The split is then the 7-scene protocol (or `--train` and
`--test`), since a graph does not record the split it was trained on:

    python -m radar_ogm_train.evaluate --onnx models/first_return.onnx --data data/sim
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


class OnnxModel:
    """A shipped ONNX graph (DESIGN.md §5) called like the PyTorch model: raw cubes in, logits
    out. `head`: for a `temporal_encoder` graph, its `temporal_fusion_head`; the encoder then
    runs on each of the K history frames and the head on the stacked features."""

    def __init__(self, path: str | Path, head: str | Path | None = None, threads: int = 2):
        import onnxruntime as ort

        so = ort.SessionOptions()
        so.intra_op_num_threads = threads
        self._session = lambda p: ort.InferenceSession(str(p), so, providers=["CPUExecutionProvider"])
        self.sess = self._session(path)
        self.kind = self.sess.get_modelmeta().custom_metadata_map.get("radar_ogm.kind")
        if self.kind not in ("first_return", "polarnet", "temporal_encoder"):
            raise ValueError(f"{path}: radar_ogm.kind {self.kind!r} is not a model evaluate can score "
                             "(first_return, polarnet, or temporal_encoder with --onnx-head)")
        if (self.kind == "temporal_encoder") != (head is not None):
            raise ValueError(f"{path}: a temporal_encoder graph needs its fusion head (--onnx-head), "
                             "and only such a graph takes one")
        self.head = self._session(head) if head is not None else None
        if self.head is not None:
            hk = self.head.get_modelmeta().custom_metadata_map.get("radar_ogm.kind")
            if hk != "temporal_fusion_head":
                raise ValueError(f"{head}: radar_ogm.kind {hk!r}, expected temporal_fusion_head")
        self.input_name = self.sess.get_inputs()[0].name
        # The history length the head expects (its features input is [N, K, C, R, A]).
        self.frames = int(self.head.get_inputs()[0].shape[1]) if self.head is not None else 1

    def __call__(self, cube: torch.Tensor) -> torch.Tensor:
        x = cube.numpy().astype(np.float32)
        if self.kind == "polarnet":
            return torch.from_numpy(self.sess.run(None, {self.input_name: x.max(axis=1, keepdims=True)})[0])
        if self.head is None:
            return torch.from_numpy(self.sess.run(None, {self.input_name: x})[0])
        n, k = x.shape[:2]
        feats = self.sess.run(None, {self.input_name: x.reshape(n * k, *x.shape[2:])})[0]
        feats = feats.reshape(n, k, *feats.shape[1:])
        return torch.from_numpy(self.head.run(None, {self.head.get_inputs()[0].name: feats})[0])


def is_polarnet(model) -> bool:
    return isinstance(model, PolarNetModel) or getattr(model, "kind", None) == "polarnet"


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
        out = model(cube) if isinstance(model, OnnxModel) else model(model_input(model, cube))
        t, mask = b["first_return"].numpy(), b["mask"].numpy()
        if is_polarnet(model):
            prob = torch.sigmoid(out[:, 0]).numpy()
            seq.add_grids(np.where(prob > 0.5, 0, 2).astype(np.int8), first_return_from_open(prob, mask), t, mask)
        else:
            seq.add_first_returns(out.argmax(-1).numpy(), t, mask)
    return seq.summary()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a training checkpoint (best.pt)")
    src.add_argument("--onnx", help="a shipped ONNX graph (first_return, polarnet or temporal_encoder)")
    ap.add_argument("--onnx-head", help="with a temporal_encoder graph: its temporal_fusion_head graph")
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test", choices=["val", "test"])
    ap.add_argument("--train", default="1,3,4,5,7", help="with --onnx: training scenes (prior, shuffled donor)")
    ap.add_argument("--val", default="2", help="with --onnx: validation scenes")
    ap.add_argument("--test", default="6", help="with --onnx: test scenes")
    ap.add_argument("--out", help="write the table as JSON here")
    a = ap.parse_args(argv)
    if a.onnx_head and not a.onnx:
        ap.error("--onnx-head goes with --onnx")
    torch.set_num_threads(2)
    found = find_scenes(a.data)
    if a.checkpoint:
        ck = torch.load(a.checkpoint, map_location="cpu", weights_only=False)
        split = ck["split"]
        history = int(ck["config"]["model"].get("frames", 3)) if ck["config"]["model"].get("kind") == "temporal" else 1
    else:
        try:
            model = OnnxModel(a.onnx, a.onnx_head)
        except ValueError as e:
            ap.error(str(e))
        split = {k: [int(x) for x in v.split(",") if x] for k, v in
                 (("train", a.train), ("val", a.val), ("test", a.test))}
        history = model.frames
    missing = [n for k in ("train", a.split) for n in split[k] if n not in found]
    if missing:
        ap.error(f"{a.data}: no scene folder for scene(s) {sorted(set(missing))}")
    train = [Scene(found[n]) for n in split["train"]]
    test = [Scene(found[n]) for n in split[a.split]]
    ds = FrameDataset(test, history=history)
    if a.checkpoint:
        model = load_model(a.checkpoint, ds.geometry)
    rows = {"model": score(model, ds)}
    rows["shuffled_input"] = score(model, ds, shuffled_from=FrameDataset(train[:1], history=history))
    prior = column_prior(train)
    seq = SequenceMetrics(ds.geometry.range_bin_m)
    for s in test:
        ts = s.first_return[history - 1:]
        seq.add_first_returns(np.broadcast_to(prior, ts.shape), ts, s.mask)
    rows["prior"] = seq.summary()
    source = {"checkpoint": a.checkpoint} if a.checkpoint else {"onnx": a.onnx, **({"onnx_head": a.onnx_head} if a.onnx_head else {})}
    text = json.dumps({**source, "split": split, "evaluated": a.split, "rows": rows}, indent=2)
    print(text)
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

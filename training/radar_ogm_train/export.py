"""ONNX export under DESIGN.md §5.

Graphs and names:

| kind | input | output |
|---|---|---|
| `first_return` | `radar_cube` f32 [N, D, R, A] raw linear magnitude | `first_return_logits` [N, A, R+1] |
| `polarnet` | `ra_max` f32 [N, 1, R, A] (max over Doppler, raw) | `open_logits` [N, 1, R, A] |
| `temporal_encoder` | `radar_cube` [N, D, R, A] | `features` [N, C, R, A] |
| `temporal_fusion_head` | `features` [N, 3, C, R, A] (t−2, t−1, t) | `first_return_logits` [N, A, R+1] |

Axis 0 (N) is dynamic. Opset 17 (≤ 21), IR version ≤ 13 (checked). Metadata:
`radar_ogm.kind`, `radar_ogm.geometry` (the PolarGeometry JSON), `radar_ogm.variant`,
`radar_ogm.version`, `radar_ogm.training` (JSON provenance), `radar_ogm.inputs` /
`radar_ogm.outputs` (names and shapes, JSON). Next to `NAME.onnx`: `NAME.card.json` (model
card) and the parity fixtures `NAME.parity_input.npy` / `NAME.parity_output.npy` (a fixed input
and PyTorch's output on it, f32), which the Rust side checks to 1e-4.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import onnx
import torch
import torch.nn as nn

from .geometry import Geometry

OPSET = 17
MAX_IR = 13
FORMAT_VERSION = "1"

SPECS = {
    "first_return": (["radar_cube"], ["first_return_logits"]),
    "polarnet": (["ra_max"], ["open_logits"]),
    "temporal_encoder": (["radar_cube"], ["features"]),
    "temporal_fusion_head": (["features"], ["first_return_logits"]),
}


def parity_input(kind: str, geometry: Geometry, channels: int = 16, frames: int = 3, seed: int = 1234,
                 batch: int = 1) -> torch.Tensor:
    """A fixed, realistic-looking input: Rayleigh noise with a few strong returns (raw linear
    magnitude), or for the fusion head random features."""
    g = torch.Generator().manual_seed(seed)
    r, d, a = geometry.range_bins, geometry.doppler_bins, geometry.azimuth_bins
    if kind == "temporal_fusion_head":
        return torch.relu(torch.randn(batch, frames, channels, r, a, generator=g))
    cube = torch.sqrt(-2.0 * torch.log(torch.rand(batch, d, r, a, generator=g).clamp_min(1e-12))) * 0.05
    idx_r = torch.randint(0, r, (8,), generator=g)
    idx_a = torch.randint(0, a, (8,), generator=g)
    idx_d = torch.randint(0, d, (8,), generator=g)
    cube[:, idx_d, idx_r, idx_a] += 2.0
    if kind == "polarnet":
        return cube.amax(dim=1, keepdim=True)
    return cube


def export_onnx(model: nn.Module, kind: str, example: torch.Tensor, path: str | Path, geometry: Geometry,
                variant: str, training: dict | None = None, card: dict | None = None,
                geometry_json: dict | None = None) -> dict:
    """Export `model` (eval mode) to `path`; write metadata, model card and parity fixtures.
    Returns the card."""
    if kind not in SPECS:
        raise ValueError(f"unknown ONNX kind `{kind}`; expected one of {sorted(SPECS)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ins, outs = SPECS[kind]
    model = model.eval()
    with torch.no_grad():
        ref = model(example)
    dyn = {ins[0]: {0: "N"}, outs[0]: {0: "N"}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(model, (example,), str(path), input_names=ins, output_names=outs, opset_version=OPSET,
                          dynamic_axes=dyn, dynamo=False, do_constant_folding=True)
    m = onnx.load(str(path))
    # Declare the output's static dimensions (all but the batch axis) in the graph: the exporter
    # leaves them symbolic, and consumers (onnxruntime's session metadata, the Rust plugin's
    # shape check) otherwise depend on how far shape inference gets through the head's ops.
    for out_info, dims in ((m.graph.output[0], ref.shape),):
        shape = out_info.type.tensor_type.shape
        for i, d in enumerate(shape.dim):
            if i > 0:
                d.ClearField("dim_param")
                d.dim_value = int(dims[i])
    if m.ir_version > MAX_IR:
        m.ir_version = MAX_IR
    opset = max(o.version for o in m.opset_import if o.domain in ("", "ai.onnx"))
    if opset > 21:
        raise RuntimeError(f"{path}: opset {opset} > 21")
    geo = geometry_json if geometry_json is not None else geometry.to_dict()
    meta = {
        "radar_ogm.kind": kind,
        "radar_ogm.geometry": json.dumps(geo),
        "radar_ogm.variant": variant,
        "radar_ogm.version": FORMAT_VERSION,
        "radar_ogm.training": json.dumps(training or {}),
        "radar_ogm.inputs": json.dumps({ins[0]: ["N"] + list(example.shape[1:])}),
        "radar_ogm.outputs": json.dumps({outs[0]: ["N"] + list(ref.shape[1:])}),
    }
    del m.metadata_props[:]
    for k, v in meta.items():
        p = m.metadata_props.add()
        p.key, p.value = k, v
    m.producer_name = "radar_ogm_train"
    onnx.checker.check_model(m)
    onnx.save(m, str(path))
    stem = path.with_suffix("")
    np.save(f"{stem}.parity_input.npy", example.detach().numpy().astype(np.float32))
    np.save(f"{stem}.parity_output.npy", ref.detach().numpy().astype(np.float32))
    full_card = {
        "file": path.name,
        "kind": kind,
        "variant": variant,
        "inputs": json.loads(meta["radar_ogm.inputs"]),
        "outputs": json.loads(meta["radar_ogm.outputs"]),
        "opset": opset,
        "ir_version": m.ir_version,
        "geometry": geometry.name,
        "parity": {"input": Path(f"{stem}.parity_input.npy").name, "output": Path(f"{stem}.parity_output.npy").name,
                   "tolerance": 1e-4},
        "training": training or {},
    }
    full_card.update(card or {})
    Path(f"{stem}.card.json").write_text(json.dumps(full_card, indent=2))
    return full_card


def read_metadata(path: str | Path) -> dict:
    """The `radar_ogm.*` metadata of an exported model, JSON values parsed."""
    m = onnx.load(str(path), load_external_data=False)
    out = {}
    for p in m.metadata_props:
        v = p.value
        if p.key in ("radar_ogm.geometry", "radar_ogm.training", "radar_ogm.inputs", "radar_ogm.outputs"):
            v = json.loads(v)
        out[p.key] = v
    return out


def onnxruntime_output(path: str | Path, x: np.ndarray) -> np.ndarray:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 2
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    name = sess.get_inputs()[0].name
    return sess.run(None, {name: x.astype(np.float32)})[0]


def check_parity(path: str | Path, atol: float = 1e-4) -> float:
    """Max |onnxruntime − PyTorch| on the saved parity fixtures; raises above `atol`."""
    stem = Path(path).with_suffix("")
    x = np.load(f"{stem}.parity_input.npy")
    ref = np.load(f"{stem}.parity_output.npy")
    got = onnxruntime_output(path, x)
    if got.shape != ref.shape:
        raise AssertionError(f"{path}: onnxruntime output {got.shape}, PyTorch {ref.shape}")
    err = float(np.max(np.abs(got - ref)))
    if not err <= atol:
        raise AssertionError(f"{path}: onnxruntime differs from PyTorch by {err} > {atol}")
    return err


def export_trained(model: nn.Module, out_dir: str | Path, name: str, geometry: Geometry, training: dict,
                   card: dict | None = None, geometry_json: dict | None = None) -> list[Path]:
    """Export a trained model (and, for a temporal model, its two graphs) into `out_dir`."""
    from .models import FirstReturnEnsemble, FirstReturnModel, PolarNetModel, TemporalModel

    out_dir = Path(out_dir)
    paths = []
    if isinstance(model, TemporalModel):
        enc = model.encoder_graph().eval()
        x = parity_input("first_return", geometry)
        p = out_dir / f"{name}_encoder.onnx"
        export_onnx(enc, "temporal_encoder", x, p, geometry, model.variant, training, card, geometry_json)
        paths.append(p)
        c = model.front.out_channels * (2 if model.mirror_average else 1)
        f = parity_input("temporal_fusion_head", geometry, channels=c, frames=model.frames)
        p = out_dir / f"{name}_fusion_head.onnx"
        export_onnx(model.fusion_head_graph().eval(), "temporal_fusion_head", f, p, geometry, model.variant, training,
                    card, geometry_json)
        paths.append(p)
    elif isinstance(model, PolarNetModel):
        p = out_dir / f"{name}.onnx"
        export_onnx(model, "polarnet", parity_input("polarnet", geometry), p, geometry, model.variant, training, card,
                    geometry_json)
        paths.append(p)
    elif isinstance(model, (FirstReturnModel, FirstReturnEnsemble)):
        p = out_dir / f"{name}.onnx"
        export_onnx(model, "first_return", parity_input("first_return", geometry), p, geometry, model.variant, training,
                    card, geometry_json)
        paths.append(p)
    else:
        raise TypeError(f"cannot export a {type(model).__name__}")
    return paths

"""Export tiny, randomly initialised models of every ONNX kind for the Rust plugin's tests.

    python training/export_test_models.py OUT_DIR

writes into OUT_DIR (next to each model its card and parity fixtures, see export.py):
`first_return.onnx` (DSE encoder), `first_return_dmax.onnx` (Doppler-max variant),
`polarnet.onnx`, `temporal_encoder.onnx` + `temporal_fusion_head.onnx`, `geometry.json`
(the geometry they were exported for, the core's JSON), `other_geometry.onnx` (a first-return
model for a different geometry), `wrong_input_name.onnx` (input renamed `cube`) and `temporal_sequence.npz`-style fixtures for the no-cache
temporal reference: `temporal_cubes.npy` (T, R, D, A) and `temporal_logits.npy` (T, A, R+1),
PyTorch's no-cache output on frames (t−2, t−1, t) with the plugin's warm-up rule (missing
older frames repeat the oldest one). Seeds are fixed; takes a few seconds on one core.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import onnx
import torch

from radar_ogm_train.export import export_trained
from radar_ogm_train.geometry import Geometry
from radar_ogm_train.models import FirstReturnModel, PolarNetModel, TemporalModel


def randomise_bn(model):
    g = torch.Generator().manual_seed(7)
    for m in model.modules():
        if isinstance(m, (torch.nn.BatchNorm2d, torch.nn.BatchNorm3d)):
            m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
    return model.eval()


def main(out: Path) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    out.mkdir(parents=True, exist_ok=True)
    geo = Geometry.tiny(12, 8, 10, name="tiny-onnx")
    geo.pad_range_far = 2
    geo.pad_azimuth_each_side = 1
    (out / "geometry.json").write_text(json.dumps(geo.to_dict()))
    prov = {"command": "training/export_test_models.py", "weights": "random", "seed": 0}
    export_trained(randomise_bn(FirstReturnModel(geo, "dse", widths=(4, 8))), out, "first_return", geo, prov)
    export_trained(randomise_bn(FirstReturnModel(geo, "doppler_max", widths=(4, 8))), out, "first_return_dmax", geo,
                   prov)
    export_trained(randomise_bn(PolarNetModel(geo, widths=(4, 8))), out, "polarnet", geo, prov)
    temporal = randomise_bn(TemporalModel(geo, "dse", widths=(4, 8), enc_channels=4))
    # A non-trivial fusion: priors that do not make α collapse onto the current frame.
    with torch.no_grad():
        temporal.fusion.prior.copy_(torch.tensor([0.3, -0.2, 0.5]))
        for p in temporal.fusion.score.parameters():
            p.mul_(4.0)
    export_trained(temporal, out, "temporal", geo, prov)
    other = Geometry.tiny(14, 8, 10, name="other")
    export_trained(randomise_bn(FirstReturnModel(other, "dse", widths=(4, 8))), out, "other_geometry", other, prov)

    # A first-return model whose input is not called `radar_cube`.
    m = onnx.load(str(out / "first_return.onnx"))
    old = m.graph.input[0].name
    m.graph.input[0].name = "cube"
    for node in m.graph.node:
        for i, name in enumerate(node.input):
            if name == old:
                node.input[i] = "cube"
    onnx.save(m, str(out / "wrong_input_name.onnx"))

    # No-cache temporal reference over a short sequence.
    g = torch.Generator().manual_seed(99)
    t_frames = 5
    r, d, a = geo.range_bins, geo.doppler_bins, geo.azimuth_bins
    cubes = torch.sqrt(-2.0 * torch.log(torch.rand(t_frames, r, d, a, generator=g).clamp_min(1e-12))) * 0.05
    cubes[:, 3, 2, 4] += 2.0
    cubes[:, 7, 5, 1] += 1.5
    for t in range(t_frames):  # a mover: each frame differs clearly from its neighbours
        cubes[t, 2 + 2 * t, :, (3 * t) % a] += 30.0
        cubes[t] *= 1.0 + 0.5 * t
    logits = []
    with torch.no_grad():
        for t in range(t_frames):
            idx = [max(t - 2, 0) if t >= 2 else 0, max(t - 1, 0) if t >= 2 else 0, t]
            x = torch.stack([cubes[i].permute(1, 0, 2) for i in idx])[None]  # (1, 3, D, R, A)
            logits.append(temporal(x)[0])
    np.save(out / "temporal_cubes.npy", cubes.numpy().astype(np.float32))
    np.save(out / "temporal_logits.npy", torch.stack(logits).numpy().astype(np.float32))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(Path(sys.argv[1]))

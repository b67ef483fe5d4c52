import json

import numpy as np
import onnx
import pytest
import torch

from radar_ogm_train.export import MAX_IR, check_parity, export_trained, onnxruntime_output, read_metadata
from radar_ogm_train.models import FirstReturnModel, PolarNetModel, TemporalModel


def randomise_bn(model):
    """Non-trivial BatchNorm statistics, so the eval-mode graph is really exercised."""
    g = torch.Generator().manual_seed(7)
    for m in model.modules():
        if isinstance(m, (torch.nn.BatchNorm2d, torch.nn.BatchNorm3d)):
            m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
    return model


@pytest.mark.parametrize("which", ["dse", "dse_maxskip", "doppler_max", "descriptor", "polarnet", "temporal",
                                   "temporal_maxskip", "maxskip_own", "hazard", "temporal_hazard"])
def test_export_round_trip(tmp_path, tiny2, which):
    torch.manual_seed(0)
    if which == "polarnet":
        model = PolarNetModel(tiny2, widths=(4, 8, 8))
    elif which in ("temporal", "temporal_hazard"):
        model = TemporalModel(tiny2, "dse", widths=(4, 8), head="hazard" if which == "temporal_hazard" else "softmax")
    elif which == "temporal_maxskip":
        model = TemporalModel(tiny2, "dse_maxskip", widths=(4, 8))
    elif which == "maxskip_own":
        model = FirstReturnModel(tiny2, "dse_maxskip", widths=(4, 8, 8), maxskip_norm="own")
        model.front.fit_norm(torch.rand(2, tiny2.doppler_bins, tiny2.range_bins, tiny2.azimuth_bins) * 2)
    elif which == "hazard":
        model = FirstReturnModel(tiny2, "dse", widths=(4, 8, 8), head="hazard")
    else:
        model = FirstReturnModel(tiny2, which, widths=(4, 8, 8))
    model = randomise_bn(model).eval()
    paths = export_trained(model, tmp_path, which, tiny2, {"seed": 0, "command": "test"}, {"note": "test"})
    assert len(paths) == (2 if which.startswith("temporal") else 1)
    for p in paths:
        assert check_parity(p, atol=1e-4) <= 1e-4
        m = onnx.load(str(p))
        assert m.ir_version <= MAX_IR
        assert all(o.version <= 21 for o in m.opset_import if o.domain in ("", "ai.onnx"))
        meta = read_metadata(p)
        assert meta["radar_ogm.geometry"]["range_bins"] == tiny2.range_bins
        assert meta["radar_ogm.kind"] in ("first_return", "polarnet", "temporal_encoder", "temporal_fusion_head")
        assert meta["radar_ogm.version"] == "1" and meta["radar_ogm.training"]["seed"] == 0
        card = json.loads(p.with_suffix(".card.json").read_text())
        assert card["kind"] == meta["radar_ogm.kind"] and card["note"] == "test"
        # dynamic batch axis: batch 3 runs and matches PyTorch
        x = np.load(str(p.with_suffix("")) + ".parity_input.npy")
        x3 = np.concatenate([x, x * 0.5, x * 2.0])
        temporal = which.startswith("temporal")
        graph = {"temporal_encoder": model.encoder_graph() if temporal else None,
                 "temporal_fusion_head": model.fusion_head_graph() if temporal else None}.get(
            meta["radar_ogm.kind"]) or model
        with torch.no_grad():
            ref = graph.eval()(torch.from_numpy(x3)).numpy()
        assert np.max(np.abs(onnxruntime_output(p, x3) - ref)) <= 1e-4


def test_names_follow_the_contract(tmp_path, tiny):
    model = FirstReturnModel(tiny, "dse", widths=(4, 8)).eval()
    (p,) = export_trained(model, tmp_path, "m", tiny, {})
    m = onnx.load(str(p))
    assert [i.name for i in m.graph.input] == ["radar_cube"]
    assert [o.name for o in m.graph.output] == ["first_return_logits"]
    dims = m.graph.input[0].type.tensor_type.shape.dim
    assert dims[0].dim_param == "N" and [d.dim_value for d in dims[1:]] == [tiny.doppler_bins, tiny.range_bins,
                                                                              tiny.azimuth_bins]
    out = m.graph.output[0].type.tensor_type.shape.dim
    assert out[0].dim_param == "N" and [d.dim_value for d in out[1:]] == [tiny.azimuth_bins, tiny.range_bins + 1]


def test_hazard_export_is_finite_for_strong_returns(tmp_path, tiny2):
    """The exported hazard head stays finite where σ underflows (cell logits of several hundred),
    and onnxruntime still equals PyTorch there."""
    torch.manual_seed(0)
    model = randomise_bn(FirstReturnModel(tiny2, "dse", widths=(4, 8, 8), head="hazard")).eval()
    with torch.no_grad():
        model.backbone.head.range_logit.weight.mul_(1e4)
    (p,) = export_trained(model, tmp_path, "hazard", tiny2, {"seed": 0})
    out = onnx.load(str(p)).graph.output[0].type.tensor_type.shape.dim
    assert [d.dim_value for d in out[1:]] == [tiny2.azimuth_bins, tiny2.range_bins + 1]  # static for consumers
    x = np.load(str(p.with_suffix("")) + ".parity_input.npy")
    with torch.no_grad():
        cells = model.backbone.head.range_logit(model.backbone.pad.crop(model.backbone.unet(
            model.backbone.pad(model.front(torch.from_numpy(x))))))
        ref = model(torch.from_numpy(x)).numpy()
    assert cells.abs().max() > 100  # the case that overflowed as Log(Sigmoid(x))
    got = onnxruntime_output(p, x)
    assert np.isfinite(got).all() and np.isfinite(ref).all()
    assert np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))) <= 1e-4


def test_mirror_average_export_round_trip(tmp_path, tiny):
    torch.manual_seed(1)
    model = FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8), maxskip_norm="own", mirror_average=True)
    model = randomise_bn(model).eval()
    (p,) = export_trained(model, tmp_path, "mirror", tiny, {"seed": 0, "command": "test"})
    assert check_parity(p, atol=1e-4) <= 1e-4
    x = np.load(str(p.with_suffix("")) + ".parity_input.npy")
    x3 = np.concatenate([x, x * 0.5, x * 4.0])
    with torch.no_grad():
        ref = model(torch.from_numpy(x3)).numpy()
    got = onnxruntime_output(p, x3)
    assert np.isfinite(got).all() and np.max(np.abs(got - ref)) <= 1e-4


def test_temporal_mirror_average_export_round_trip(tmp_path, tiny):
    torch.manual_seed(2)
    model = randomise_bn(TemporalModel(tiny, "dse_maxskip", widths=(4, 8), mirror_average=True)).eval()
    enc, head = export_trained(model, tmp_path, "tm", tiny, {"seed": 0, "command": "test"})
    for p in (enc, head):
        assert check_parity(p, atol=1e-4) <= 1e-4
    x = np.load(str(enc.with_suffix("")) + ".parity_input.npy")
    feats = onnxruntime_output(enc, x)
    assert feats.shape[1] == 2 * model.front.out_channels
    fh = np.load(str(head.with_suffix("")) + ".parity_input.npy")
    assert fh.shape[2] == feats.shape[1]

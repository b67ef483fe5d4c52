import pytest
import torch

from radar_ogm_train.complexity import count_macs, count_params
from radar_ogm_train.models import (ENCODERS, DopplerSpectrumEncoder, FirstReturnModel, PolarNetModel, RadarFrontEnd,
                                    TemporalModel, padded_shape, warm_start_from_doppler_max)


@pytest.mark.parametrize("encoder", ENCODERS)
@pytest.mark.parametrize("geo", ["tiny", "tiny2"])
def test_first_return_output_shape(encoder, geo, request):
    g = request.getfixturevalue(geo)
    m = FirstReturnModel(g, encoder, widths=(4, 8, 8)).eval()
    x = torch.rand(2, g.doppler_bins, g.range_bins, g.azimuth_bins)
    assert m(x).shape == (2, g.azimuth_bins, g.range_bins + 1)


@pytest.mark.parametrize("geo", ["tiny", "tiny2"])
def test_polarnet_and_temporal_shapes(geo, request):
    g = request.getfixturevalue(geo)
    p = PolarNetModel(g, widths=(4, 8, 8)).eval()
    assert p(torch.rand(2, 1, g.range_bins, g.azimuth_bins)).shape == (2, 1, g.range_bins, g.azimuth_bins)
    for encoder, channels in (("dse", 16), ("dse_maxskip", 17)):
        t = TemporalModel(g, encoder, widths=(4, 8)).eval()
        x = torch.rand(2, 3, g.doppler_bins, g.range_bins, g.azimuth_bins)
        assert t(x).shape == (2, g.azimuth_bins, g.range_bins + 1)
        feats = t.encoder_graph()(x[:, 0])
        assert feats.shape == (2, channels, g.range_bins, g.azimuth_bins)
        assert t.fusion_head_graph()(torch.stack([feats] * 3, 1)).shape == (2, g.azimuth_bins, g.range_bins + 1)


def test_temporal_split_graphs_equal_the_whole_model(tiny):
    torch.manual_seed(0)
    t = TemporalModel(tiny, "dse", widths=(4, 8)).eval()
    x = torch.rand(1, 3, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)
    feats = torch.stack([t.encoder_graph()(x[:, i]) for i in range(3)], 1)
    assert torch.allclose(t.fusion_head_graph()(feats), t(x), atol=1e-5)


def test_padding_reaches_a_multiple_and_the_radelft_grid():
    from radar_ogm_train.geometry import Geometry

    assert padded_shape(Geometry.radelft(), 5)[:2] == (512, 256)  # thesis §3.1.3
    r, a, *_ = padded_shape(Geometry.tiny(13, 8, 10), 3)
    assert r % 4 == 0 and a % 4 == 0 and r >= 13 and a >= 10


def test_dse_keeps_cells_independent(tiny):
    torch.manual_seed(0)
    enc = DopplerSpectrumEncoder(tiny.doppler_bins).eval()
    x = torch.rand(1, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)
    y = enc(x)
    x2 = x.clone()
    x2[0, :, 5, 7] = torch.rand(tiny.doppler_bins) * 10
    y2 = enc(x2)
    changed = (y2 - y).abs().amax(dim=1)[0] > 0
    assert changed[5, 7], "the perturbed cell changes"
    changed[5, 7] = False
    assert not changed.any(), "no other cell changes"


def test_dse_maxskip_adds_the_doppler_max_and_keeps_cells_independent(tiny):
    torch.manual_seed(0)
    front = RadarFrontEnd(tiny, "dse_maxskip", channels=6)
    front.fit_norm(torch.rand(4, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3)
    front.eval()
    plain = RadarFrontEnd(tiny, "dse", channels=6)
    plain.load_state_dict(front.state_dict())
    plain.eval()
    x = torch.rand(1, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    y = front(x)
    assert y.shape == (1, 7, tiny.range_bins, tiny.azimuth_bins) and front.out_channels == 7
    assert torch.equal(y[:, :6], plain(x)), "the first C channels are the DSE's"
    assert torch.allclose(y[:, 6:], front.norm(x.amax(dim=1, keepdim=True)), atol=1e-6), "the last is the normalised max"
    x2 = x.clone()
    x2[0, :, 5, 7] = torch.rand(tiny.doppler_bins) * 10
    changed = (front(x2) - y).abs().amax(dim=1)[0] > 0
    assert changed[5, 7]
    changed[5, 7] = False
    assert not changed.any(), "no other cell changes"


def test_maxskip_own_norm_is_the_doppler_max_models_input(tiny):
    torch.manual_seed(0)
    raw = torch.rand(4, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    front = RadarFrontEnd(tiny, "dse_maxskip", channels=6, maxskip_norm="own")
    front.fit_norm(raw)
    front.eval()
    dmax = RadarFrontEnd(tiny, "doppler_max")
    dmax.fit_norm(raw)
    x = torch.rand(1, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    assert torch.equal(front(x)[:, 6:], dmax(x)), "the skip is the Doppler-max model's normalised input"
    assert float(front.skip_norm.scale) != float(front.norm.scale), "the skip has its own normalisation"
    with pytest.raises(ValueError, match="unknown maxskip_norm `cubes`"):
        RadarFrontEnd(tiny, "dse_maxskip", maxskip_norm="cubes")
    with pytest.raises(ValueError, match="needs encoder `dse_maxskip`"):
        RadarFrontEnd(tiny, "dse", maxskip_norm="own")


def _randomise_bn(model):
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, torch.nn.BatchNorm2d) or isinstance(mod, torch.nn.BatchNorm3d):
                mod.running_mean.uniform_(-0.5, 0.5)
                mod.running_var.uniform_(0.5, 2.0)
                mod.weight.uniform_(0.5, 1.5)
                mod.bias.uniform_(-0.2, 0.2)
    return model


def test_warm_start_from_doppler_max_starts_as_that_model(tiny):
    torch.manual_seed(0)
    raw = torch.rand(4, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    source = FirstReturnModel(tiny, "doppler_max", widths=(4, 8, 8))
    source.front.fit_norm(raw * 2)
    _randomise_bn(source)
    model = FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8), enc_channels=6, maxskip_norm="own")
    model.front.fit_norm(raw)
    warm_start_from_doppler_max(model, source)
    x = torch.rand(3, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    source.eval(), model.eval()
    assert torch.allclose(model(x), source(x), atol=1e-6), "eval mode: the same function"
    source.train(), model.train()
    assert torch.allclose(model(x), source(x), atol=1e-5), "train mode (batch statistics): the same function"
    # one gradient step reaches the DSE through the zero-initialised weights of its channels
    model.train()
    model(x).logsumexp(-1).sum().backward()
    assert model.backbone.unet.enc[0][0][0].weight.grad[:, :6].abs().sum() > 0


def test_warm_start_refuses_models_that_do_not_fit(tiny):
    source = FirstReturnModel(tiny, "doppler_max", widths=(4, 8, 8))
    with pytest.raises(ValueError, match="maxskip_norm `own`"):
        warm_start_from_doppler_max(FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8)), source)
    with pytest.raises(ValueError, match="backbones differ"):
        warm_start_from_doppler_max(FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8), maxskip_norm="own"), source)
    with pytest.raises(ValueError, match="`doppler_max` source"):
        warm_start_from_doppler_max(FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8), maxskip_norm="own"),
                                    FirstReturnModel(tiny, "dse", widths=(4, 8, 8)))


def test_unknown_encoder_is_refused(tiny):
    with pytest.raises(ValueError, match="unknown encoder `dse_typo`"):
        RadarFrontEnd(tiny, "dse_typo")


def test_dse_doppler_reduction_matches_thesis():
    enc = DopplerSpectrumEncoder(128).eval()
    x = torch.rand(1, 128, 2, 3)
    inner = enc.branches[0].c2(enc.branches[0].b1(enc.branches[0].c1(x.unsqueeze(1))))
    assert inner.shape[2] == 8  # 128 → 32 → 8 (eq. 3.23)
    assert enc(x).shape == (1, 16, 2, 3)


def test_complexity_counter_on_a_known_layer():
    conv = torch.nn.Conv2d(3, 5, 3, padding=1)
    assert count_macs(conv, torch.rand(1, 3, 4, 6)) == 5 * 4 * 6 * 3 * 9
    assert count_params(conv) == 5 * 3 * 9 + 5


def test_temporal_from_single_frame_equals_it_on_a_static_scene(tiny):
    torch.manual_seed(0)
    single = FirstReturnModel(tiny, "dse", widths=(4, 8)).eval()
    t = TemporalModel.from_single_frame(single).eval()
    x = torch.rand(2, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)
    assert torch.allclose(t(torch.stack([x] * 3, 1)), single(x), atol=1e-5)  # Σ α_i = 1
    with torch.no_grad():
        w = t.fusion.weights(torch.rand(1, 3, 16, tiny.range_bins, tiny.azimuth_bins))
    assert torch.allclose(w.sum(1), torch.ones_like(w.sum(1)), atol=1e-6) and float(w[:, -1].mean()) > 0.8


def test_radelft_configs_build_with_the_thesis_sizes():
    """The full-size configs build (their training step, export and GMACs: `bench --fullsize`)."""
    from radar_ogm_train.bench import CONFIGS
    from radar_ogm_train.geometry import Geometry
    from radar_ogm_train.models import build_model
    from radar_ogm_train.train import load_config

    g = Geometry.radelft()
    for name, thesis in (("radelft_first_return", 6.5e6), ("radelft_polarnet", 1.2e6)):
        n = count_params(build_model(load_config(str(CONFIGS / f"{name}.json"))["model"], g))
        assert abs(n - thesis) / thesis < 0.1, (name, n)


def test_hazard_head_is_the_survival_distribution():
    """The hazard head's scores are log-probabilities: they sum (as probabilities) to one,
    equal the per-cell product h_r · Π_{k<r}(1 − h_k) (no-hit: Π over all R), and pass
    gradients to every per-cell logit."""
    from radar_ogm_train.models import FirstReturnHead

    torch.manual_seed(0)
    head = FirstReturnHead(6, "hazard")
    f = torch.randn(2, 6, 10, 5, requires_grad=True)
    out = head(f)
    assert out.shape == (2, 5, 11)
    p = out.exp()
    assert torch.allclose(p.sum(-1), torch.ones(2, 5), atol=1e-6)
    assert torch.allclose(torch.softmax(out, -1), p, atol=1e-6)
    h = torch.sigmoid(head.range_logit(f)[:, 0].transpose(1, 2))
    expect = [h[..., r] * torch.prod(1 - h[..., :r], -1) for r in range(10)] + [torch.prod(1 - h, -1)]
    assert torch.allclose(p, torch.stack(expect, -1), atol=1e-6)
    logits = head.range_logit(f)
    logits.retain_grad()
    head.range_logit.zero_grad()
    r = logits[:, 0].transpose(1, 2)
    from torch.nn import functional as F

    through = torch.cumsum(F.logsigmoid(-r), -1)
    scores = torch.cat([F.logsigmoid(r) + through - F.logsigmoid(-r), through[..., -1:]], 2)
    assert torch.allclose(scores.clamp(min=-80.0), out, atol=1e-5)
    (scores[..., 3].sum() + scores[..., -1].sum()).backward()
    assert (logits.grad.abs() > 0).all()


def test_unknown_head_is_an_error(tiny):
    with pytest.raises(ValueError, match="head"):
        FirstReturnModel(tiny, "dse", widths=(4, 8), head="sigmoid")


def test_hazard_head_is_finite_for_extreme_logits():
    """Cell logits of ±1000 (far beyond where σ underflows in f32) give finite scores whose
    softmax is still the survival distribution: a certain return at the first cell with s ≫ 0."""
    from radar_ogm_train.models import FirstReturnHead

    head = FirstReturnHead(1, "hazard")
    with torch.no_grad():
        head.range_logit.weight.fill_(1.0)
        head.range_logit.bias.zero_()
    f = torch.tensor([-1000.0, -1000.0, 1000.0, -1000.0, 1000.0]).view(1, 1, 5, 1)
    out = head(f)
    assert torch.isfinite(out).all()
    p = torch.softmax(out, -1)[0, 0]
    assert torch.allclose(p, torch.tensor([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))


def test_mirror_average_is_the_mean_of_the_two_distributions(tiny):
    """Eval mode: log of the mean of p(x) and the mirrored-back p(M·x), with M the training
    augmentation `mirror_frame`; the column without a partner keeps log p(x); training mode is
    the plain model."""
    import numpy as np

    from radar_ogm_train.data import mirror_frame

    torch.manual_seed(3)
    plain = FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8))
    avg = FirstReturnModel(tiny, "dse_maxskip", widths=(4, 8, 8), mirror_average=True)
    avg.load_state_dict(plain.state_dict())
    plain.eval(), avg.eval()
    x = torch.rand(2, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins) * 3
    partner = tiny.mirror_columns()
    assert (partner < 0).sum() == 1
    mx = np.stack([mirror_frame(c, np.zeros(tiny.azimuth_bins), np.ones((tiny.range_bins, tiny.azimuth_bins)),
                                partner)[0] for c in x.numpy()])
    with torch.no_grad():
        p = torch.softmax(plain(x), -1).numpy()
        pm = torch.softmax(plain(torch.from_numpy(mx)), -1).numpy()
        got = avg(x).numpy()
    for j in range(tiny.azimuth_bins):
        if partner[j] < 0:
            want = np.log(p[:, j])
        else:  # column partner[j] of the mirrored frame looks at column j of the original
            want = np.log(0.5 * (p[:, j] + pm[:, partner[j]]))
        assert np.allclose(got[:, j], want, atol=1e-5), j
    assert np.allclose(np.exp(got).sum(-1), 1.0, atol=1e-5)
    avg.train(), plain.train()
    with torch.no_grad():
        assert torch.equal(avg(x), plain(x))


def test_mirror_average_needs_mirror_partners():
    from radar_ogm_train.geometry import Geometry

    g = Geometry.tiny(12, 8, 10, name="lopsided")
    g.azimuth_offset_bins = g.azimuth_fft_size  # no column has a partner
    with pytest.raises(ValueError, match="mirror partners"):
        FirstReturnModel(g, "doppler_max", widths=(4, 8), mirror_average=True)


def test_temporal_mirror_average_split_graphs_equal_the_whole_model(tiny):
    """With `mirror_average` the encoder gives 2C channels (cube, mirrored cube) and the fusion
    head on three cached frames equals the whole model, which equals the mean of the plain
    model's distribution and that of the three mirrored frames mapped back."""
    import numpy as np

    torch.manual_seed(4)
    t = TemporalModel(tiny, "dse_maxskip", widths=(4, 8), mirror_average=True).eval()
    plain = TemporalModel(tiny, "dse_maxskip", widths=(4, 8)).eval()
    plain.load_state_dict(t.state_dict())
    x = torch.rand(2, 3, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)
    with torch.no_grad():
        feats = torch.stack([t.encoder_graph()(x[:, i]) for i in range(3)], 1)
        assert feats.shape[2] == 2 * t.front.out_channels
        whole = t(x)
        assert torch.allclose(t.fusion_head_graph()(feats), whole, atol=1e-5)
        partner = tiny.mirror_columns()
        src = np.where(partner >= 0, partner, 0)
        mx = x[..., src] * torch.as_tensor(partner >= 0, dtype=x.dtype)
        p, pm = torch.softmax(plain(x), -1), torch.softmax(plain(mx), -1)
    for j in range(tiny.azimuth_bins):
        want = p[:, j] if partner[j] < 0 else 0.5 * (p[:, j] + pm[:, partner[j]])
        assert torch.allclose(whole[:, j], torch.log(want), atol=1e-5), j

import itertools

import numpy as np
import pytest
import torch

from radar_ogm_train import losses as L


def logits_for(t, r, scale=60.0, dtype=torch.float64):
    """(N, A) first return → near one-hot logits (N, A, R+1)."""
    x = torch.zeros(*t.shape, r + 1, dtype=dtype)
    x.scatter_(-1, t.unsqueeze(-1), scale)
    return x


def test_soft_render_sums_to_one_and_matches_loop():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 5, 7, generator=g, dtype=torch.float64)
    free, occ, unk = L.soft_render(logits)
    assert torch.allclose(free + occ + unk, torch.ones_like(free), atol=1e-12)
    p = torch.softmax(logits, -1)
    n, a, r1 = p.shape
    for b, th, rr in itertools.product(range(n), range(a), range(r1 - 1)):
        col = p[b, th]
        assert occ[b, rr, th] == pytest.approx(float(col[rr]), abs=1e-12)
        assert unk[b, rr, th] == pytest.approx(float(col[:rr].sum()), abs=1e-12)
        assert free[b, rr, th] == pytest.approx(1.0 - float(col[: rr + 1].sum()), abs=1e-12)


def test_soft_render_passes_gradient_to_every_logit():
    logits = torch.randn(1, 4, 6, dtype=torch.float64, requires_grad=True)
    free, occ, unk = L.soft_render(logits)
    w = torch.randn(3, *free.shape, dtype=torch.float64, generator=torch.Generator().manual_seed(3))
    ((free * w[0]) + (occ * w[1]) + (unk * w[2])).sum().backward()
    assert (logits.grad.abs() > 0).all(), "every logit, no-hit included, receives gradient"


def brute_iou_loss(pred_states, target_states, mask, cls):
    p = (pred_states == cls)[mask]
    t = (target_states == cls)[mask]
    inter = (p & t).sum()
    union = (p | t).sum()
    return 1.0 - inter / union


def test_lovasz_equals_brute_force_iou_on_hard_predictions():
    rng = np.random.default_rng(1)
    r, a = 9, 7
    mask = torch.ones(r, a, dtype=torch.bool)
    mask[:, 2] = False
    mask[-1] = False
    for _ in range(5):
        t = torch.from_numpy(rng.integers(0, r + 1, size=(2, a)))
        pred = torch.from_numpy(rng.integers(0, r + 1, size=(2, a)))
        logits = logits_for(pred, r, scale=80.0)  # one-hot: the Lovász extension is tight
        ps = L.hard_states(pred, r).numpy()
        ts = L.hard_states(t, r).numpy()
        m = mask.expand(2, r, a).numpy()
        terms = [brute_iou_loss(ps, ts, m, c) for c in (0, 2) if (ts == c)[m].any()]
        assert float(L.lovasz_loss(logits, t, mask)) == pytest.approx(float(np.mean(terms)), abs=1e-9)


def test_lovasz_averages_only_present_classes():
    r, a = 6, 3
    t = torch.full((1, a), r)  # all no-hit: only `free` present in the target
    pred = torch.tensor([[2, r, r]])
    logits = logits_for(pred, r, 80.0)
    ps, ts = L.hard_states(pred, r).numpy(), L.hard_states(t, r).numpy()
    m = np.ones((1, r, a), bool)
    assert float(L.lovasz_loss(logits, t, torch.ones(r, a, dtype=torch.bool))) == pytest.approx(
        brute_iou_loss(ps, ts, m, 0), abs=1e-9)


def test_smoothed_cdf_target_hand_values():
    c = L.cdf_target(torch.tensor([[5, 0, 8, 1]]), 8, w=2.0)[0]
    assert c[0].tolist() == [0, 0, 0, 0, 0.5, 1, 1, 1]  # t = 5: ramp at r = 4
    assert c[1].tolist() == [1] * 8  # t = 0
    assert c[2].tolist() == [0] * 8  # no-hit (t = R): zero everywhere
    assert c[3].tolist() == [0.5] + [1] * 7  # t = 1: r = 0 is on the ramp
    step = L.cdf_target(torch.tensor([[5]]), 8, w=0.0)[0, 0]
    assert step.tolist() == [0, 0, 0, 0, 0, 1, 1, 1]


def smoothed_perfect_logits(t, r, w=2):
    """Logits whose CDF equals the smoothed target (a ramp of mass before t)."""
    c = L.cdf_target(t, r, float(w)).double()
    p = torch.diff(c, dim=-1, prepend=torch.zeros_like(c[..., :1]))
    p = torch.cat([p, 1 - c[..., -1:]], -1)
    return torch.log(p.clamp_min(1e-300))


@pytest.mark.parametrize("name", ["combined", "lovasz", "cdf", "smoothed_cdf", "huber", "berhu", "radar_aware"])
def test_every_loss_is_zero_for_a_perfect_prediction(name):
    r, a = 10, 6
    t = torch.tensor([[3, 10, 0, 9, 5, 5], [1, 2, 10, 10, 7, 4]])
    mask = torch.ones(r, a, dtype=torch.bool)
    mask[:, 1] = False
    if name == "smoothed_cdf":
        logits = smoothed_perfect_logits(t, r)
    else:
        logits = logits_for(t, r, 120.0)
    w = 0.0 if name in ("combined", "radar_aware") else 2.0  # a one-hot is perfect for the step CDF
    ra = torch.rand(2, r, a, dtype=torch.float64)
    assert float(L.first_return_loss(name, logits, t, mask, ra, w=w)) == pytest.approx(0.0, abs=1e-9)


def test_polarnet_bce_perfect_and_masked():
    r, a = 8, 5
    t = torch.tensor([[2, 8, 0, 5, 3]])
    y = L.open_target(t, r)
    logits = (y * 2 - 1) * 60.0
    mask = torch.ones(r, a, dtype=torch.bool)
    mask[:, 3] = False
    mask[6:, 0] = False
    assert float(L.polarnet_bce(logits.double(), t, mask)) == pytest.approx(0.0, abs=1e-12)
    base = L.polarnet_bce(torch.randn(1, 1, r, a, generator=torch.Generator().manual_seed(0)), t, mask)
    pert = torch.randn(1, 1, r, a, generator=torch.Generator().manual_seed(0))
    pert2 = pert.clone()
    pert2[..., ~mask] += 5.0
    assert float(L.polarnet_bce(pert2, t, mask)) == pytest.approx(float(base), abs=1e-6)


@pytest.mark.parametrize("name", ["combined", "lovasz", "cdf", "smoothed_cdf", "huber", "berhu", "radar_aware"])
def test_masked_columns_change_no_loss(name):
    r, a = 10, 8
    gen = torch.Generator().manual_seed(5)
    logits = torch.randn(2, a, r + 1, generator=gen, dtype=torch.float64)
    t = torch.randint(0, r + 1, (2, a), generator=gen)
    mask = torch.ones(r, a, dtype=torch.bool)
    mask[:, 4:6] = False  # an excluded sector
    ra = torch.rand(2, r, a, generator=gen, dtype=torch.float64)
    base = float(L.first_return_loss(name, logits, t, mask, ra))
    l2, t2, ra2 = logits.clone(), t.clone(), ra.clone()
    l2[:, 4:6] = torch.randn(2, 2, r + 1, generator=gen, dtype=torch.float64) * 5
    t2[:, 4:6] = torch.randint(0, r + 1, (2, 2), generator=gen)
    ra2[:, :, 4:6] *= 10
    assert float(L.first_return_loss(name, l2, t2, mask, ra2)) == pytest.approx(base, abs=1e-9)


def test_radar_aware_weights_definition():
    r, a = 20, 8
    t = torch.tensor([[5, 5, 5, 15, 15, 20, 5, 5]])
    mask = torch.ones(r, a, dtype=torch.bool)
    mask[:, 6] = False  # interior excluded column
    ra = torch.full((1, r, a), 0.1)
    ra[0, 5, 0] = 1.0  # radar evidence at column 0's first return
    w = L.radar_aware_weights(t, mask, ra, jump_bins=4, far_fraction=0.8, sector_cols=1)[0]
    assert w[0] == pytest.approx(2.0)  # evidence
    assert w[1] == pytest.approx(1.0)
    assert w[2] == pytest.approx(0.5)  # jump 5 → 15
    assert w[3] == pytest.approx(0.5)  # jump; 15 < 0.8·20 = 16 is not far
    assert w[4] == pytest.approx(0.5)  # jump (15 → 20 > 4 bins) counts once; 15 is not far
    assert w[5] == pytest.approx(0.125)  # no-hit (far), jump, next to the sector
    assert w[6] == 0.0
    assert w[7] == pytest.approx(0.5)  # next to the sector


def test_loss_lambda_weighs_the_two_terms():
    """`lam` = (λ_Lovász, λ_CDF): the combined loss is λ_L·L_Lovász/2 + λ_C·L_CDF/1, so
    (1, 0) and (0, 1) recover the two terms alone and the thesis' default is their mean."""
    r, a = 10, 6
    gen = torch.Generator().manual_seed(3)
    logits = torch.randn(2, a, r + 1, generator=gen, dtype=torch.float64)
    t = torch.randint(0, r + 1, (2, a), generator=gen)
    mask = torch.ones(r, a, dtype=torch.bool)
    lov = float(L.lovasz_loss(logits, t, mask))
    cdf = float(L.cdf_loss(logits, t, mask, 2.0))
    assert float(L.first_return_loss("combined", logits, t, mask, w=2.0, lam=(1.0, 0.0))) == pytest.approx(lov / 2)
    assert float(L.first_return_loss("combined", logits, t, mask, w=2.0, lam=(0.0, 1.0))) == pytest.approx(cdf)
    assert float(L.first_return_loss("combined", logits, t, mask, w=2.0)) == pytest.approx(0.5 * lov / 2 + 0.5 * cdf)
    assert float(L.first_return_loss("combined", logits, t, mask, w=2.0, lam=(0.25, 0.75))) == \
        pytest.approx(0.25 * lov / 2 + 0.75 * cdf)

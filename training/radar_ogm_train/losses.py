"""Losses of thesis §3.1.6, all restricted to the validity mask M(r, θ).

Shapes: logits (N, A, R+1) (last = no-hit); target first return `t` (N, A) int64 with R =
no-hit; mask (N, R, A) or (R, A) bool. Soft-rendered grids are (N, R, A).

* `soft_render` (eqs. 3.29–3.34): P_occ(r) = p_r, P_unknown(r) = Σ_{k<r} p_k,
  P_free(r) = 1 − Σ_{k≤r} p_k (computed as the suffix sum + no-hit mass, so no cancellation).
* `lovasz_loss`: Lovász-softmax (Berman et al. 2018) on the soft-rendered probabilities of the
  classes {free, unknown} (eq. 3.37), over all valid cells of the batch, averaged over the
  classes present in the target's valid cells (eq. 3.38).
* `cdf_loss`: smoothed CDF-L1 (eqs. 3.39–3.42), w = 2 bins; w = 0 is the plain (step) CDF-L1.
  A no-hit target has C_gt = 0 everywhere (the ramp formula would not give that at t = R).
* `combined_loss`: 0.5·L_Lovász/2.0 + 0.5·L_CDF/1.0 (eqs. 3.43–3.45).
* `huber_loss`, `berhu_loss`: regression baselines on the expected first-return index
  E[k] = Σ_k k·p_k (no-hit = index R), as a fraction of R, per valid column.
* `radar_aware_weights` + `cdf_loss(weights=…)`: per-azimuth weighting of the CDF term only,
  normalised by the weights' sum (eqs. 3.49–3.50); weights defined in that function.
* `polarnet_bce`: masked BCE with the batch-dependent open-class weight (§3.2.2).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

LOSSES = ("combined", "lovasz", "cdf", "smoothed_cdf", "huber", "berhu", "radar_aware")


def _mask3(mask: torch.Tensor, n: int) -> torch.Tensor:
    mask = mask.bool()
    return mask.expand(n, *mask.shape) if mask.dim() == 2 else mask


def soft_render(logits: torch.Tensor):
    """(N, A, R+1) logits → (free, occupied, unknown), each (N, R, A); sums to one per cell."""
    p = torch.softmax(logits, dim=-1)
    pr = p[..., :-1]
    nohit = p[..., -1:]
    incl = torch.cumsum(pr, dim=-1)  # Σ_{k≤r}
    occ = pr
    unknown = (incl - pr).clamp_min(0)  # Σ_{k<r}
    suffix = torch.flip(torch.cumsum(torch.flip(pr, [-1]), -1), [-1]) - pr  # Σ_{k>r}
    free = suffix.clamp_min(0) + nohit
    return free.transpose(1, 2), occ.transpose(1, 2), unknown.transpose(1, 2)


def hard_states(t: torch.Tensor, range_bins: int) -> torch.Tensor:
    """(N, A) first return → (N, R, A) states 0 free, 1 occupied, 2 unknown (eq. 3.35–3.36)."""
    r = torch.arange(range_bins, device=t.device).view(1, -1, 1)
    tt = t.unsqueeze(1)
    return (r >= tt).long() + (r > tt).long()


def lovasz_grad(gt_sorted: torch.Tensor) -> torch.Tensor:
    """Gradient of the Lovász extension of the Jaccard loss w.r.t. sorted errors."""
    p = gt_sorted.numel()
    gts = gt_sorted.sum()
    intersection = gts - gt_sorted.cumsum(0)
    union = gts + (1 - gt_sorted).cumsum(0)
    jaccard = 1.0 - intersection / union
    if p > 1:
        jaccard = torch.cat([jaccard[:1], jaccard[1:] - jaccard[:-1]])
    return jaccard


def lovasz_class(prob: torch.Tensor, fg: torch.Tensor) -> torch.Tensor:
    """Lovász hinge-free (softmax) loss of one class: probs and 0/1 targets, flat."""
    errors = (fg - prob).abs()
    errors_sorted, perm = torch.sort(errors, descending=True)
    return torch.dot(errors_sorted, lovasz_grad(fg[perm]))


def lovasz_loss(logits: torch.Tensor, t: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    free, _, unknown = soft_render(logits)
    n, r, _ = free.shape
    m = _mask3(mask, n)
    states = hard_states(t, r)
    losses = []
    for prob, cls in ((free, 0), (unknown, 2)):
        fg = (states == cls)[m].to(prob.dtype)
        if fg.sum() == 0:
            continue  # class absent in the valid target: not in C_present
        losses.append(lovasz_class(prob[m], fg))
    if not losses:
        return logits.sum() * 0.0
    return torch.stack(losses).mean()


def cdf_target(t: torch.Tensor, range_bins: int, w: float = 2.0) -> torch.Tensor:
    """(N, A) → (N, A, R) smoothed target CDF (eq. 3.40); a no-hit column (t = R) is all 0."""
    r = torch.arange(range_bins, device=t.device, dtype=torch.float32).view(1, 1, -1)
    tt = t.unsqueeze(-1).to(torch.float32)
    if w > 0:
        c = ((r - (tt - w)) / w).clamp(0.0, 1.0)
    else:
        c = (r >= tt).to(torch.float32)
    return torch.where(t.unsqueeze(-1) >= range_bins, torch.zeros_like(c), c)


def cdf_loss(logits: torch.Tensor, t: torch.Tensor, mask: torch.Tensor, w: float = 2.0,
             weights: torch.Tensor | None = None) -> torch.Tensor:
    """Masked mean |C_pred − C_gt| (eq. 3.42); with per-column `weights` (N, A), the weighted
    mean of the per-column means over valid columns (eq. 3.49)."""
    p = torch.softmax(logits, dim=-1)[..., :-1]
    n, a, r = p.shape
    err = (torch.cumsum(p, -1) - cdf_target(t, r, w)).abs()  # (N, A, R)
    m = _mask3(mask, n).transpose(1, 2).to(err.dtype)  # (N, A, R)
    if weights is None:
        return (err * m).sum() / m.sum().clamp_min(1.0)
    cells = m.sum(-1)
    col = (err * m).sum(-1) / cells.clamp_min(1.0)
    wv = weights * (cells > 0).to(weights.dtype)
    return (wv * col).sum() / wv.sum().clamp_min(1e-12)


def combined_loss(logits, t, mask, w: float = 2.0, weights=None, lam=(0.5, 0.5), gamma=(2.0, 1.0)):
    """L = λ_L·L_Lovász/γ_L + λ_C·L_CDF/γ_C with the thesis values (eq. 3.44)."""
    return lam[0] * lovasz_loss(logits, t, mask) / gamma[0] + lam[1] * cdf_loss(logits, t, mask, w, weights) / gamma[1]


def _expected_index(logits):
    p = torch.softmax(logits, dim=-1)
    k = torch.arange(p.shape[-1], device=p.device, dtype=p.dtype)
    return (p * k).sum(-1)  # (N, A), no-hit = R


def _column_valid(mask, n):
    return _mask3(mask, n).any(dim=1)  # (N, A)


def huber_loss(logits, t, mask, delta: float = 0.05):
    """Huber on (E[k] − t)/R over valid columns (δ = 0.05 = 5 % of the range)."""
    r = logits.shape[-1] - 1
    x = (_expected_index(logits) - t.to(logits.dtype)) / r
    v = _column_valid(mask, logits.shape[0])
    return F.huber_loss(x[v], torch.zeros_like(x[v]), delta=delta)


def berhu_loss(logits, t, mask):
    """Reverse Huber (Laina et al. 2016): |x| for |x| ≤ c, (x² + c²)/(2c) above, with
    c = 0.2·max|x| over the batch's valid columns; x = (E[k] − t)/R."""
    r = logits.shape[-1] - 1
    x = ((_expected_index(logits) - t.to(logits.dtype)) / r)[_column_valid(mask, logits.shape[0])]
    ax = x.abs()
    c = (0.2 * ax.max().detach()).clamp_min(1e-6)
    return torch.where(ax <= c, ax, (x * x + c * c) / (2 * c)).mean()


@torch.no_grad()
def radar_aware_weights(t: torch.Tensor, mask: torch.Tensor, ra_max: torch.Tensor | None = None,
                        jump_bins: int = 4, far_fraction: float = 0.8, sector_cols: int = 2,
                        evidence_window: int = 2, evidence_ratio: float = 2.0) -> torch.Tensor:
    """Per-azimuth reliability weights w_θ (N, A) of the CDF term (eq. 3.49), a product of:

    * abrupt frontier: |t_θ − t_{θ±1}| > `jump_bins` to a valid neighbour → × 0.5 (the label
      there depends on sub-bin azimuth alignment of LiDAR and radar);
    * far range or no-hit: t_θ ≥ `far_fraction`·R or t_θ = R → × 0.5 (sparse LiDAR far out);
    * next to the masked sector: within `sector_cols` columns of an invalid column that lies
      between valid columns (the excluded sector, not the grid edge) → × 0.5;
    * radar evidence near the GT first return: max over Doppler of |X| within
      ±`evidence_window` range bins of t_θ ≥ `evidence_ratio` × the column's median → × 2.

    So a column in none of these cases weighs 1, the least reliable 0.125, a column whose
    label the radar corroborates up to 2. Invalid columns weigh 0.
    `ra_max`: (N, R, A) Doppler-max magnitude (raw), optional."""
    n, a = t.shape
    m = _mask3(mask, n)
    r = m.shape[1]
    valid = m.any(dim=1)  # (N, A)
    w = torch.ones(n, a, dtype=torch.float32, device=t.device)
    tf = t.to(torch.float32)
    jump_any = torch.zeros_like(valid)
    for shift in (1, -1):
        nb = torch.roll(tf, shift, dims=1)
        nb_valid = torch.roll(valid, shift, dims=1)
        edge = torch.zeros_like(valid)
        edge[:, 0 if shift == 1 else -1] = True  # roll wraps around: no neighbour there
        jump_any |= ((tf - nb).abs() > jump_bins) & nb_valid & ~edge
    w = torch.where(jump_any, w * 0.5, w)
    far = (t >= int(far_fraction * r)) | (t >= r)
    w = torch.where(far, w * 0.5, w)
    # interior invalid columns (the excluded sector)
    cols_valid = valid[0] if valid.shape[0] else valid
    idx = torch.nonzero(cols_valid).flatten()
    if idx.numel() > 0:
        lo, hi = int(idx.min()), int(idx.max())
        interior_invalid = torch.zeros(a, dtype=torch.bool, device=t.device)
        interior_invalid[lo:hi + 1] = ~cols_valid[lo:hi + 1]
        near = torch.zeros(a, dtype=torch.bool, device=t.device)
        for s in range(-sector_cols, sector_cols + 1):
            near |= torch.roll(interior_invalid, s)
        near &= cols_valid
        w = torch.where(near.unsqueeze(0), w * 0.5, w)
    if ra_max is not None:
        med = ra_max.median(dim=1).values  # (N, A)
        rr = torch.arange(r, device=t.device).view(1, -1, 1)
        win = ((rr - t.unsqueeze(1)).abs() <= evidence_window) & (t.unsqueeze(1) < r)
        peak = torch.where(win, ra_max, torch.zeros_like(ra_max)).amax(dim=1)
        ev = peak >= evidence_ratio * med.clamp_min(1e-12)
        w = torch.where(ev & (t < r), w * 2.0, w)
    return w * valid.to(w.dtype)


def first_return_loss(name: str, logits, t, mask, ra_max=None, w: float = 2.0, lam=(0.5, 0.5)):
    """Dispatch by config name (one of LOSSES). `lam`: (λ_Lovász, λ_CDF) of the combined and
    radar-aware objectives (the thesis: 0.5, 0.5)."""
    if name == "combined":
        return combined_loss(logits, t, mask, w, lam=lam)
    if name == "radar_aware":
        return combined_loss(logits, t, mask, w, weights=radar_aware_weights(t, mask, ra_max), lam=lam)
    if name == "lovasz":
        return lovasz_loss(logits, t, mask)
    if name == "cdf":
        return cdf_loss(logits, t, mask, w=0.0)
    if name == "smoothed_cdf":
        return cdf_loss(logits, t, mask, w=w)
    if name == "huber":
        return huber_loss(logits, t, mask)
    if name == "berhu":
        return berhu_loss(logits, t, mask)
    raise ValueError(f"unknown loss `{name}`; expected one of {LOSSES}")


def open_target(t: torch.Tensor, range_bins: int) -> torch.Tensor:
    """(N, A) first return → (N, 1, R, A) open (= free) target of PolarNet (eq. 3.65)."""
    return (hard_states(t, range_bins) == 0).to(torch.float32).unsqueeze(1)


def polarnet_bce(open_logits: torch.Tensor, t: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Masked BCE; open pixels weigh n_not_open / n_open of the batch's valid cells (clamped to
    [0.1, 10]), not-open pixels 1 — so both classes carry equal total weight."""
    n, _, r, _ = open_logits.shape
    y = open_target(t, r)
    m = _mask3(mask, n).unsqueeze(1).to(y.dtype)
    n_open = (y * m).sum()
    n_closed = ((1 - y) * m).sum()
    w_open = (n_closed / n_open.clamp_min(1.0)).clamp(0.1, 10.0).detach()
    weight = torch.where(y > 0.5, w_open, torch.ones_like(y)) * m
    bce = F.binary_cross_entropy_with_logits(open_logits, y, reduction="none")
    return (bce * weight).sum() / weight.sum().clamp_min(1e-12)

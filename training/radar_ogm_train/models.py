"""The thesis' learned models (§3.1.4–3.1.7, §3.2.2), for any polar geometry.

Every model takes **raw linear magnitude** (DESIGN.md §5) and does its own normalisation and
padding:

* `InputNorm`: y = (log1p(x / s) − μ) / σ with buffers s, μ, σ fitted on training data
  (`fit_input_norm`; s = median magnitude so that log1p is not linear at the noise floor).
* `GridPad`: zero padding of the encoded (C, R, A) features by the geometry's network padding
  (far range; both azimuth sides), then more far-range bins and a symmetric azimuth split until
  both sides divide by 2^(levels−1) of the U-Net; the output is cropped back to (R, A).

First-return head (`FirstReturnHead`, eq. 3.27): the range axis is **not pooled** for the R
range logits: a 1×1 conv gives one logit per (range, azimuth) cell, the logit of "first return
at range r of column θ". The **no-hit** logit of column θ comes from the column's features
reduced over range (mean and max over the R physical rows of each channel), then a 2-layer
MLP (2C → C → 1). Output (N, A, R+1), last entry no-hit. That is `head: "softmax"` (the
default). `head: "hazard"` reads the same per-cell logit as the hazard of a discrete-time
survival model and outputs log-probabilities (`FirstReturnHead`); both keep the ONNX contract.

`mirror_average: true` (first-return models): in eval mode, and so in the exported graph, the
model also runs on the azimuth-mirrored cube (θ → −θ on the geometry's grid,
`Geometry.mirror_columns`, exactly the training augmentation `mirror_frame`) and outputs
log((p(x) + M·p(M·x)) / 2), the log of the mean of the two first-return distributions, column by
column; a column without a mirror partner keeps log p(x). In training mode it is the plain
model (the loss sees its logits). Twice the inference cost; a deviation from the thesis. A
temporal model does the same with its three frames mirrored together; its exported encoder
then gives 2C feature channels (the cube's C, then the mirrored cube's C) and its fusion head
runs fusion and backbone on each half.
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F

from .geometry import Geometry

ENCODERS = ("dse", "dse_maxskip", "roldan", "projection", "doppler_mean", "doppler_max", "descriptor")
MAXSKIP_NORMS = ("cube", "own")


# ------------------------------------------------------------------------------------------
# normalisation and padding
# ------------------------------------------------------------------------------------------
class InputNorm(nn.Module):
    """y = (log1p(x / s) − μ) / σ; s, μ, σ are buffers (saved in checkpoints and ONNX)."""

    def __init__(self):
        super().__init__()
        self.register_buffer("scale", torch.tensor(1.0))
        self.register_buffer("mean", torch.tensor(0.0))
        self.register_buffer("std", torch.tensor(1.0))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (torch.log1p(x.clamp_min(0) / self.scale) - self.mean) / self.std

    @torch.no_grad()
    def fit(self, samples: torch.Tensor) -> None:
        """Fit s, μ, σ on raw magnitudes (any shape)."""
        x = samples.detach().float().flatten()
        if x.numel() > 4_000_000:
            x = x[torch.randperm(x.numel(), generator=torch.Generator().manual_seed(0))[:4_000_000]]
        s = x.clamp_min(0).median().clamp_min(1e-12)
        y = torch.log1p(x.clamp_min(0) / s)
        self.scale.fill_(float(s))
        self.mean.fill_(float(y.mean()))
        self.std.fill_(float(y.std().clamp_min(1e-6)))


def padded_shape(geometry: Geometry, levels: int) -> tuple[int, int, int, int, int]:
    """(R', A', far range pad, left pad, right pad) of the network grid for a U-Net with
    `levels` resolutions (divisible by 2^(levels−1))."""
    m = 2 ** (levels - 1)
    r = geometry.range_bins + geometry.pad_range_far
    r_pad = geometry.pad_range_far + (-r) % m
    a = geometry.azimuth_bins + 2 * geometry.pad_azimuth_each_side
    extra = (-a) % m
    left = geometry.pad_azimuth_each_side + extra // 2
    right = geometry.pad_azimuth_each_side + extra - extra // 2
    return (geometry.range_bins + r_pad, geometry.azimuth_bins + left + right, r_pad, left, right)


class GridPad(nn.Module):
    def __init__(self, geometry: Geometry, levels: int):
        super().__init__()
        _, _, self.r_pad, self.left, self.right = padded_shape(geometry, levels)
        self.R, self.A = geometry.range_bins, geometry.azimuth_bins

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.pad(x, (self.left, self.right, 0, self.r_pad))

    def crop(self, x: torch.Tensor) -> torch.Tensor:
        return x[..., : self.R, self.left : self.left + self.A]


# ------------------------------------------------------------------------------------------
# Doppler encoders: (N, D, R, A) normalised → (N, C, R, A)
# ------------------------------------------------------------------------------------------
class DSEBranch(nn.Module):
    def __init__(self, k: int, ch: int, stride: int):
        super().__init__()
        p = (k - 1) // 2
        self.c1 = nn.Conv3d(1, ch, (k, 1, 1), stride=(stride, 1, 1), padding=(p, 0, 0), bias=False)
        self.b1 = nn.BatchNorm3d(ch)
        self.c2 = nn.Conv3d(ch, ch, (k, 1, 1), stride=(stride, 1, 1), padding=(p, 0, 0), bias=False)
        self.b2 = nn.BatchNorm3d(ch)

    def forward(self, x):
        x = F.relu(self.b1(self.c1(x)))
        return F.relu(self.b2(self.c2(x)))


class DopplerSpectrumEncoder(nn.Module):
    """The proposed range–azimuth-preserving DSE (eqs. 3.20–3.26): three branches with
    Doppler kernels {3, 7, 15}, each 2 × [Conv3d (k,1,1), stride (4,1,1), BN, ReLU],
    1 → C → C channels; concat (3C), 1×1×1 conv → C, BN, ReLU; max over the remaining
    Doppler bins (8 for D = 128). Kernels have unit range/azimuth support, so cells stay
    independent (in eval mode)."""

    def __init__(self, doppler_bins: int, channels: int = 16, kernels: Sequence[int] = (3, 7, 15), stride: int = 4):
        super().__init__()
        self.branches = nn.ModuleList([DSEBranch(k, channels, stride) for k in kernels])
        self.fuse = nn.Conv3d(channels * len(kernels), channels, 1, bias=False)
        self.bn = nn.BatchNorm3d(channels)
        self.out_channels = channels

    def forward(self, x):  # (N, D, R, A)
        x = x.unsqueeze(1)
        y = torch.cat([b(x) for b in self.branches], dim=1)
        y = F.relu(self.bn(self.fuse(y)))
        return y.amax(dim=2)  # max-pool over the remaining Doppler axis


class RoldanEncoder(nn.Module):
    """"Roldan-style" encoder (eq. 3.19): Conv3d (5,3,3) then (4,3,3), Doppler stride 4 each,
    C channels, BN + ReLU, then max over the remaining Doppler. Mixes neighbouring cells."""

    def __init__(self, doppler_bins: int, channels: int = 16):
        super().__init__()
        self.c1 = nn.Conv3d(1, channels, (5, 3, 3), stride=(4, 1, 1), padding=(2, 1, 1), bias=False)
        self.b1 = nn.BatchNorm3d(channels)
        d1 = (doppler_bins + 4 - 5) // 4 + 1
        k2 = min(4, d1)
        self.c2 = nn.Conv3d(channels, channels, (k2, 3, 3), stride=(4, 1, 1), padding=(0, 1, 1), bias=False)
        self.b2 = nn.BatchNorm3d(channels)
        self.out_channels = channels

    def forward(self, x):
        x = x.unsqueeze(1)
        x = F.relu(self.b1(self.c1(x)))
        x = F.relu(self.b2(self.c2(x)))
        return x.amax(dim=2)


class ProjectionEncoder(nn.Module):
    """1×1 conv D → C (eq. 3.18)."""

    def __init__(self, doppler_bins: int, channels: int = 16):
        super().__init__()
        self.proj = nn.Conv2d(doppler_bins, channels, 1)
        self.out_channels = channels

    def forward(self, x):
        return self.proj(x)


class DopplerDescriptor(nn.Module):
    """RadarOcc-style Doppler descriptor per cell: the top-k normalised magnitudes, their
    Doppler indices (scaled to [−1, 1)), the mean and the standard deviation over Doppler:
    2k + 2 channels (no learned weights)."""

    def __init__(self, doppler_bins: int, k: int = 4):
        super().__init__()
        self.k = min(k, doppler_bins)
        self.half = doppler_bins / 2.0
        self.out_channels = 2 * self.k + 2

    def forward(self, x):
        vals, idx = torch.topk(x, self.k, dim=1)
        idx = (idx.to(x.dtype) - self.half) / self.half
        mean = x.mean(dim=1, keepdim=True)
        std = (x - mean).pow(2).mean(dim=1, keepdim=True).sqrt()
        return torch.cat([vals, idx, mean, std], dim=1)


def make_encoder(kind: str, doppler_bins: int, channels: int = 16, descriptor_k: int = 4) -> nn.Module | None:
    if kind in ("dse", "dse_maxskip"):
        return DopplerSpectrumEncoder(doppler_bins, channels)
    if kind == "roldan":
        return RoldanEncoder(doppler_bins, channels)
    if kind == "projection":
        return ProjectionEncoder(doppler_bins, channels)
    if kind == "descriptor":
        return DopplerDescriptor(doppler_bins, descriptor_k)
    if kind in ("doppler_mean", "doppler_max"):
        return None
    raise ValueError(f"unknown encoder `{kind}`; expected one of {ENCODERS}")


class RadarFrontEnd(nn.Module):
    """Raw (N, D, R, A) → normalised, encoded (N, C, R, A) at the physical grid. For the
    Doppler-mean / max variants the reduction comes first (on raw magnitude) and the
    normalisation is fitted on the reduced map.

    `dse_maxskip` (not in the thesis; the shipped compact first-return model uses it, see
    training/README.md): the DSE's C channels plus one more, the normalised cube's maximum over
    Doppler in the same cell — a skip past the encoder, so the U-Net 3+ reads the Doppler-max
    map next to the learned spectrum features (C + 1 channels). The normalisation is monotone,
    so that channel is the normalised Doppler-max map; cells stay independent.

    `maxskip_norm` (only for `dse_maxskip`): `"cube"` (default) takes the skip channel from the
    normalised cube, i.e. norm_cube(max_D x); `"own"` gives the skip its own `InputNorm`
    (`skip_norm`) fitted on the Doppler-max map, i.e. norm_max(max_D x) — exactly the input of a
    `doppler_max` model, so that such a model's backbone can warm-start this one
    (`warm_start_from_doppler_max`)."""

    def __init__(self, geometry: Geometry, encoder: str = "dse", channels: int = 16, descriptor_k: int = 4,
                 maxskip_norm: str = "cube"):
        super().__init__()
        if encoder not in ENCODERS:
            raise ValueError(f"unknown encoder `{encoder}`; expected one of {ENCODERS}")
        if maxskip_norm not in MAXSKIP_NORMS:
            raise ValueError(f"unknown maxskip_norm `{maxskip_norm}`; expected one of {MAXSKIP_NORMS}")
        if maxskip_norm != "cube" and encoder != "dse_maxskip":
            raise ValueError(f"maxskip_norm `{maxskip_norm}` needs encoder `dse_maxskip`, not `{encoder}`")
        self.kind = encoder
        self.norm = InputNorm()
        self.encoder = make_encoder(encoder, geometry.doppler_bins, channels, descriptor_k)
        self.out_channels = 1 if self.encoder is None else self.encoder.out_channels
        self.maxskip_norm = maxskip_norm
        if encoder == "dse_maxskip":
            self.out_channels += 1
            if maxskip_norm == "own":
                self.skip_norm = InputNorm()

    def reduce(self, x):
        if self.kind == "doppler_mean":
            return x.mean(dim=1, keepdim=True)
        if self.kind == "doppler_max":
            return x.amax(dim=1, keepdim=True)
        return x

    def forward(self, raw):
        x = self.norm(self.reduce(raw))
        if self.encoder is None:
            return x
        y = self.encoder(x)
        if self.kind == "dse_maxskip":
            if self.maxskip_norm == "own":
                skip = self.skip_norm(raw.amax(dim=1, keepdim=True))
            else:
                skip = x.amax(dim=1, keepdim=True)
            y = torch.cat([y, skip], dim=1)
        return y

    @torch.no_grad()
    def fit_norm(self, raw: torch.Tensor) -> None:
        self.norm.fit(self.reduce(raw))
        if self.kind == "dse_maxskip" and self.maxskip_norm == "own":
            self.skip_norm.fit(raw.amax(dim=1, keepdim=True))


# ------------------------------------------------------------------------------------------
# U-Net 3+ (Huang et al. 2020) with full-scale skip connections
# ------------------------------------------------------------------------------------------
def conv_bn_relu(cin: int, cout: int, k: int = 3) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, padding=k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class UNet3Plus(nn.Module):
    """U-Net 3+ on the range–azimuth plane. `widths` are the encoder channels per level
    (thesis-sized 32…512, compact 8…128); every decoder level concatenates all five scales,
    each mapped by a 3×3 conv to `cat_channels` (default widths[0]) after max-pooling
    (shallower encoder levels) or bilinear upsampling (deeper levels), then a 3×3 conv to
    `levels × cat_channels`. Output: features at full resolution."""

    def __init__(self, in_channels: int, widths: Sequence[int] = (8, 16, 32, 64, 128), cat_channels: int | None = None):
        super().__init__()
        self.widths = list(widths)
        L = len(self.widths)
        if L < 2:
            raise ValueError("U-Net 3+ needs at least 2 levels")
        self.levels = L
        cat = cat_channels or self.widths[0]
        up = cat * L
        self.out_channels = up
        self.enc = nn.ModuleList()
        cin = in_channels
        for w in self.widths:
            self.enc.append(nn.Sequential(conv_bn_relu(cin, w), conv_bn_relu(w, w)))
            cin = w
        # decoder level i (0 = full resolution … L−2); level L−1 is the bottom encoder output
        self.dec_in = nn.ModuleList()
        self.dec_out = nn.ModuleList()
        for i in range(L - 1):
            branches = nn.ModuleList()
            for j in range(L):
                if j <= i:  # encoder level j, pooled down by 2^(i−j)
                    branches.append(conv_bn_relu(self.widths[j], cat))
                elif j == L - 1:  # bottom encoder
                    branches.append(conv_bn_relu(self.widths[-1], cat))
                else:  # decoder level j (deeper), upsampled
                    branches.append(conv_bn_relu(up, cat))
            self.dec_in.append(branches)
            self.dec_out.append(conv_bn_relu(up, up))

    def forward(self, x):
        L = self.levels
        e = []
        for i, blk in enumerate(self.enc):
            if i > 0:
                x = F.max_pool2d(x, 2)
            x = blk(x)
            e.append(x)
        d: dict[int, torch.Tensor] = {L - 1: e[-1]}
        for i in range(L - 2, -1, -1):
            parts = []
            for j in range(L):
                if j <= i:
                    src = e[j]
                    f = 2 ** (i - j)
                    if f > 1:
                        src = F.max_pool2d(src, f, f)
                else:
                    src = d[j]
                    src = F.interpolate(src, scale_factor=2 ** (j - i), mode="bilinear", align_corners=False)
                parts.append(self.dec_in[i][j](src))
            d[i] = self.dec_out[i](torch.cat(parts, dim=1))
        return d[0]


HEADS = ("softmax", "hazard")
HAZARD_FLOOR = -80.0


def _log_sigmoid(x: torch.Tensor) -> torch.Tensor:
    """log σ(x) = min(x, 0) − log(1 + e^−|x|), finite for every finite x. (`F.logsigmoid` is
    exported to ONNX as Log(Sigmoid(x)), which is −inf once σ(x) underflows, x < −88 in f32.)"""
    return x.clamp(max=0) - torch.log1p(torch.exp(-x.abs()))


class FirstReturnHead(nn.Module):
    """(N, C, R, A) features → (N, A, R+1) first-return logits (module docs).

    `head="softmax"`: the per-cell logits and the pooled no-hit logit are the scores; the
    distribution is their softmax over the R+1 entries of a column.

    `head="hazard"` (discrete-time survival): the per-cell logit s_r is the logit of
    h_r = P(first return at r | nothing before r), and the scores are the log-probabilities
    log p_r = log h_r + Σ_{k<r} log(1 − h_k), log p_noHit = Σ_{k<R} log(1 − h_k)
    (log-sigmoids, exclusive cumulative sum along range). Σ p = 1 exactly, so softmax of the
    scores is p and the ONNX contract (logits whose softmax is the distribution, argmax the
    hard first return) is unchanged. A cell then only has to say whether it holds structure;
    "first" comes from the product, not from competition between cells; no-hit is what is
    left after every cell (the pooled no-hit MLP is not used). The per-cell bias starts at
    logit(1/(R+1)) = −log R, so that the untrained column is a geometric distribution over
    range with about e⁻¹ no-hit mass rather than half its mass in the first bin."""

    def __init__(self, channels: int, head: str = "softmax", range_bins: int | None = None):
        super().__init__()
        if head not in HEADS:
            raise ValueError(f"unknown first-return head `{head}`; expected one of {HEADS}")
        self.kind = head
        self.range_logit = nn.Conv2d(channels, 1, 1)
        if head == "hazard" and range_bins:
            with torch.no_grad():
                self.range_logit.bias.fill_(-math.log(range_bins))
        if head == "softmax":
            self.nohit = nn.Sequential(nn.Linear(2 * channels, channels), nn.ReLU(inplace=True), nn.Linear(channels, 1))

    def forward(self, f):
        r = self.range_logit(f)[:, 0].transpose(1, 2)  # (N, A, R)
        if self.kind == "hazard":
            log_stop = _log_sigmoid(r)
            log_go = _log_sigmoid(-r)
            # Σ_{k<r} log(1 − h_k) for r = 0 … R (an exclusive cumulative sum, no subtraction);
            # constant pads keep the graph's output shape static (R+1) for ONNX consumers.
            before = torch.cumsum(F.pad(log_go, (1, 0)), dim=-1)
            # Floor at −80 (p < 2e-35, nothing a softmax or an argmax can tell from 0): unbounded
            # log-probabilities reach −10³ and beyond, where one f32 step exceeds the 1e-4 parity
            # tolerance between PyTorch and onnxruntime.
            return (F.pad(log_stop, (0, 1)) + before).clamp(min=HAZARD_FLOOR)
        pooled = torch.cat([f.mean(dim=2), f.amax(dim=2)], dim=1)  # (N, 2C, A)
        nh = self.nohit(pooled.transpose(1, 2))  # (N, A, 1)
        return torch.cat([r, nh], dim=2)


class FirstReturnBackbone(nn.Module):
    """Encoded (N, C, R, A) features → (N, A, R+1) logits: pad, U-Net 3+, crop, head."""

    def __init__(self, geometry: Geometry, in_channels: int, widths: Sequence[int], cat_channels: int | None = None,
                 head: str = "softmax"):
        super().__init__()
        self.pad = GridPad(geometry, len(widths))
        self.unet = UNet3Plus(in_channels, widths, cat_channels)
        self.head = FirstReturnHead(self.unet.out_channels, head, geometry.range_bins)

    def forward(self, f):
        return self.head(self.pad.crop(self.unet(self.pad(f))))


class MirrorAverage(nn.Module):
    """The azimuth mirror of `mirror_average` (module docstring): `cube(x)` mirrors the last
    axis of a cube or feature map (column i ← column partner[i], zero where none), and
    `combine(logits, mirrored_logits)` maps the mirrored model's (N, A, R+1) output back and
    returns log of the mean of the two distributions (log p(x) where a column has no partner)."""

    def __init__(self, geometry: Geometry):
        super().__init__()
        partner = torch.as_tensor(geometry.mirror_columns(), dtype=torch.long)
        ok = partner >= 0
        if float(ok.float().mean()) < 0.5:
            raise ValueError(f"mirror_average: geometry `{geometry.name}` has mirror partners for only "
                             f"{int(ok.sum())} of {partner.numel()} azimuth columns (needs at least half)")
        # The mapping is an involution, so the same index maps the mirrored output back.
        self.register_buffer("src", torch.where(ok, partner, torch.zeros_like(partner)), persistent=False)
        self.register_buffer("ok", ok, persistent=False)

    def cube(self, x: torch.Tensor) -> torch.Tensor:
        return x.index_select(-1, self.src) * self.ok.to(x.dtype)

    def combine(self, logits: torch.Tensor, mirrored_logits: torch.Tensor) -> torch.Tensor:
        lp = torch.log_softmax(logits, dim=-1)
        lm = torch.log_softmax(mirrored_logits.index_select(1, self.src), dim=-1)
        top = torch.maximum(lp, lm)
        avg = top + torch.log(torch.exp(lp - top) + torch.exp(lm - top)) - math.log(2.0)
        return torch.where(self.ok.view(1, -1, 1), avg, lp)


class FirstReturnModel(nn.Module):
    """Single-frame model: `radar_cube` (N, D, R, A) raw → `first_return_logits` (N, A, R+1)."""

    kind = "first_return"

    def __init__(self, geometry: Geometry, encoder: str = "dse", widths=(8, 16, 32, 64, 128), enc_channels: int = 16,
                 cat_channels: int | None = None, descriptor_k: int = 4, head: str = "softmax",
                 maxskip_norm: str = "cube", mirror_average: bool = False):
        super().__init__()
        self.geometry = geometry
        self.variant = encoder
        self.front = RadarFrontEnd(geometry, encoder, enc_channels, descriptor_k, maxskip_norm)
        self.backbone = FirstReturnBackbone(geometry, self.front.out_channels, widths, cat_channels, head)
        self.mirror = MirrorAverage(geometry) if mirror_average else None

    @property
    def mirror_average(self) -> bool:
        return self.mirror is not None

    def forward(self, radar_cube):
        logits = self.backbone(self.front(radar_cube))
        if self.mirror is None or self.training:
            return logits
        return self.mirror.combine(logits, self.backbone(self.front(self.mirror.cube(radar_cube))))


class FirstReturnEnsemble(nn.Module):
    """Several trained single-frame first-return models as one: `radar_cube` (N, D, R, A) raw →
    `first_return_logits` (N, A, R+1) = log of the mean of the members' first-return
    distributions, log((1/M) Σ_m softmax(z_m)), column by column (with `mirror_average` each
    member is first averaged with its mirror, so every one of the 2M passes weighs 1/(2M)).
    The output is a log-probability, so its argmax and its softmax are those of the mean
    distribution; the ONNX contract is that of a single `first_return` model. Members are
    trained separately (`radar_ogm_train.ensemble`), not through the ensemble."""

    kind = "first_return"

    def __init__(self, members: Sequence[FirstReturnModel]):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        for i, m in enumerate(members):
            if not isinstance(m, FirstReturnModel):
                raise ValueError(f"ensemble member {i} is a {type(m).__name__}, not a single-frame first-return model")
            g0, g = members[0].geometry, m.geometry
            if (g.doppler_bins, g.range_bins, g.azimuth_bins) != (g0.doppler_bins, g0.range_bins, g0.azimuth_bins):
                raise ValueError(f"ensemble member {i} is built for a {g.doppler_bins}×{g.range_bins}×{g.azimuth_bins} "
                                 f"cube, member 0 for {g0.doppler_bins}×{g0.range_bins}×{g0.azimuth_bins}")
        self.members = nn.ModuleList(members)
        self.geometry = members[0].geometry
        self.variant = "ensemble(" + ",".join(m.variant for m in members) + ")"

    @property
    def mirror_average(self) -> bool:
        return all(m.mirror_average for m in self.members)

    def forward(self, radar_cube):
        lp = torch.stack([torch.log_softmax(m(radar_cube), dim=-1) for m in self.members])
        return torch.logsumexp(lp, dim=0) - math.log(len(self.members))


class TemporalFusion(nn.Module):
    """Causal spatial-attention fusion (eqs. 3.53–3.59): per frame s_i = conv1×1(ReLU(conv3×3
    (C → 8))), learnable prior b_i, α = softmax over the K frames per cell, fused = Σ α_i F_i."""

    def __init__(self, channels: int, frames: int = 3, hidden: int = 8, current_prior: float = 4.0):
        super().__init__()
        self.score = nn.Sequential(nn.Conv2d(channels, hidden, 3, padding=1), nn.ReLU(inplace=True), nn.Conv2d(hidden, 1, 1))
        # Initial priors favour the current frame (α_t ≈ 0.96 while the scores are small), so
        # fusion starts from the single-frame model it is initialised from and learns how much
        # history to mix in (the thesis does not give the initial values).
        init = torch.zeros(frames)
        init[-1] = current_prior
        self.prior = nn.Parameter(init)
        self.frames = frames

    def forward(self, feats):  # (N, K, C, R, A), oldest first
        n, k, c, r, a = feats.shape
        s = self.score(feats.reshape(n * k, c, r, a)).reshape(n, k, 1, r, a)
        s = s + self.prior.view(1, k, 1, 1, 1)
        alpha = torch.softmax(s, dim=1)
        return (alpha * feats).sum(dim=1)

    def weights(self, feats):
        n, k, c, r, a = feats.shape
        s = self.score(feats.reshape(n * k, c, r, a)).reshape(n, k, 1, r, a) + self.prior.view(1, k, 1, 1, 1)
        return torch.softmax(s, dim=1)


class TemporalEncoder(nn.Module):
    """ONNX graph `encoder`: `radar_cube` (N, D, R, A) → `features` (N, C, R, A)."""

    kind = "temporal_encoder"

    def __init__(self, front: RadarFrontEnd, mirror: "MirrorAverage | None" = None):
        super().__init__()
        self.front = front
        self.mirror = mirror

    def forward(self, radar_cube):
        f = self.front(radar_cube)
        if self.mirror is None:
            return f
        # mirror_average: the features of the cube and of its mirror, 2C channels
        return torch.cat([f, self.front(self.mirror.cube(radar_cube))], dim=1)


class TemporalFusionHead(nn.Module):
    """ONNX graph `fusion_head`: `features` (N, K, C, R, A) → `first_return_logits` (N, A, R+1)."""

    kind = "temporal_fusion_head"

    def __init__(self, fusion: TemporalFusion, backbone: FirstReturnBackbone, mirror: "MirrorAverage | None" = None):
        super().__init__()
        self.fusion = fusion
        self.backbone = backbone
        self.mirror = mirror

    def forward(self, features):
        if self.mirror is None:
            return self.backbone(self.fusion(features))
        c = features.shape[2] // 2  # mirror_average: (N, K, 2C, R, A), the encoder's two halves
        return self.mirror.combine(self.backbone(self.fusion(features[:, :, :c])),
                                   self.backbone(self.fusion(features[:, :, c:])))


class TemporalModel(nn.Module):
    """Three-frame model: (N, K, D, R, A) raw, frames t−K+1 … t → (N, A, R+1). The encoder is
    shared across frames; `encoder_graph()` / `fusion_head_graph()` are the two exported parts."""

    kind = "temporal"

    def __init__(self, geometry: Geometry, encoder: str = "dse", widths=(8, 16, 32, 64, 128), enc_channels: int = 16,
                 cat_channels: int | None = None, frames: int = 3, head: str = "softmax", maxskip_norm: str = "cube",
                 mirror_average: bool = False):
        super().__init__()
        self.geometry = geometry
        self.variant = encoder
        self.frames = frames
        self.front = RadarFrontEnd(geometry, encoder, enc_channels, maxskip_norm=maxskip_norm)
        self.fusion = TemporalFusion(self.front.out_channels, frames)
        self.backbone = FirstReturnBackbone(geometry, self.front.out_channels, widths, cat_channels, head)
        self.mirror = MirrorAverage(geometry) if mirror_average else None

    @property
    def mirror_average(self) -> bool:
        return self.mirror is not None

    @classmethod
    def from_single_frame(cls, single: FirstReturnModel, frames: int = 3) -> "TemporalModel":
        """Shares the single-frame model's encoder, backbone and `mirror_average` setting."""
        m = cls.__new__(cls)
        nn.Module.__init__(m)
        m.geometry, m.variant, m.frames = single.geometry, single.variant, frames
        m.front = single.front
        m.fusion = TemporalFusion(single.front.out_channels, frames)
        m.backbone = single.backbone
        m.mirror = single.mirror
        return m

    def freeze_single_frame(self) -> None:
        """Freeze encoder and backbone (thesis §3.2.3); only the fusion module trains. The
        frozen parts are kept in eval mode (BatchNorm statistics fixed)."""
        for p in list(self.front.parameters()) + list(self.backbone.parameters()):
            p.requires_grad_(False)
        self._frozen = True

    def train(self, mode: bool = True):
        super().train(mode)
        if getattr(self, "_frozen", False):
            self.front.eval()
            self.backbone.eval()
        return self

    def _fused_logits(self, cubes):
        n, k = cubes.shape[:2]
        f = self.front(cubes.reshape(n * k, *cubes.shape[2:]))
        return self.backbone(self.fusion(f.reshape(n, k, *f.shape[1:])))

    def forward(self, cubes):  # (N, K, D, R, A)
        logits = self._fused_logits(cubes)
        if self.mirror is None or self.training:
            return logits
        return self.mirror.combine(logits, self._fused_logits(self.mirror.cube(cubes)))

    def encoder_graph(self) -> TemporalEncoder:
        return TemporalEncoder(self.front, self.mirror)

    def fusion_head_graph(self) -> TemporalFusionHead:
        return TemporalFusionHead(self.fusion, self.backbone, self.mirror)


# ------------------------------------------------------------------------------------------
# PolarNet-style reference (§3.2.2)
# ------------------------------------------------------------------------------------------
class MapStandardise(nn.Module):
    """log1p(x), then standardised per map over its R×A cells (eq. 3.64)."""

    def forward(self, x):
        y = torch.log1p(x.clamp_min(0))
        mean = y.mean(dim=(2, 3), keepdim=True)
        std = (y - mean).pow(2).mean(dim=(2, 3), keepdim=True).sqrt().clamp_min(1e-6)
        return (y - mean) / std


class AnisoBlock(nn.Module):
    """5×1 range-wise then 1×5 azimuth-wise conv, each BN + ReLU."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(cin, cout, (5, 1), padding=(2, 0), bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
            nn.Conv2d(cout, cout, (1, 5), padding=(0, 2), bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
        )

    def forward(self, x):
        return self.net(x)


class PolarNetModel(nn.Module):
    """`ra_max` (N, 1, R, A) raw Doppler-max magnitude → `open_logits` (N, 1, R, A).

    Encoder: anisotropic blocks (5×1 then 1×5) with 2× max-pooling between levels; decoder:
    bilinear upsampling, skip concatenation, two 3×3 convs; then a 31×1 range-wise smoothing
    conv and a 1×1 output conv (sigmoid > 0.5 = open)."""

    kind = "polarnet"

    def __init__(self, geometry: Geometry, widths=(16, 32, 64, 128)):
        super().__init__()
        self.geometry = geometry
        self.variant = "doppler_max"
        self.widths = list(widths)
        self.norm = MapStandardise()
        self.pad = GridPad(geometry, len(widths))
        self.enc = nn.ModuleList()
        cin = 1
        for w in widths:
            self.enc.append(AnisoBlock(cin, w))
            cin = w
        self.dec = nn.ModuleList()
        for i in range(len(widths) - 2, -1, -1):
            self.dec.append(nn.Sequential(conv_bn_relu(widths[i + 1] + widths[i], widths[i]), conv_bn_relu(widths[i], widths[i])))
        self.smooth = nn.Conv2d(widths[0], widths[0], (31, 1), padding=(15, 0))
        self.out = nn.Conv2d(widths[0], 1, 1)

    def forward(self, ra_max):
        x = self.pad(self.norm(ra_max))
        skips = []
        for i, blk in enumerate(self.enc):
            if i > 0:
                x = F.max_pool2d(x, 2)
            x = blk(x)
            skips.append(x)
        for k, blk in enumerate(self.dec):
            skip = skips[len(self.widths) - 2 - k]
            x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            x = blk(torch.cat([x, skip], dim=1))
        x = self.out(F.relu(self.smooth(x)))
        return self.pad.crop(x)


def build_model(cfg: dict, geometry: Geometry) -> nn.Module:
    """A model from a config's `model` section: {"kind": "first_return" | "temporal" |
    "polarnet", "encoder": ..., "widths": [...], "enc_channels": 16, "cat_channels": null,
    "head": "softmax" | "hazard", "maxskip_norm": "cube" | "own", "mirror_average": false}
    (`mirror_average`: first-return and temporal models), or {"kind": "ensemble", "members":
    [first-return sections]} (`FirstReturnEnsemble`)."""
    kind = cfg.get("kind", "first_return")
    widths = tuple(cfg.get("widths", (8, 16, 32, 64, 128)))
    if kind == "first_return":
        return FirstReturnModel(geometry, cfg.get("encoder", "dse"), widths, cfg.get("enc_channels", 16),
                                cfg.get("cat_channels"), cfg.get("descriptor_k", 4), cfg.get("head", "softmax"),
                                cfg.get("maxskip_norm", "cube"), bool(cfg.get("mirror_average", False)))
    if kind == "temporal":
        return TemporalModel(geometry, cfg.get("encoder", "dse"), widths, cfg.get("enc_channels", 16),
                             cfg.get("cat_channels"), cfg.get("frames", 3), cfg.get("head", "softmax"),
                             cfg.get("maxskip_norm", "cube"), bool(cfg.get("mirror_average", False)))
    if kind == "polarnet":
        return PolarNetModel(geometry, tuple(cfg.get("widths", (16, 32, 64, 128))))
    if kind == "ensemble":
        members = cfg.get("members")
        if not isinstance(members, list) or not all(isinstance(m, dict) for m in members):
            raise ValueError("ensemble: `members` must be a list of first-return model sections")
        for i, m in enumerate(members):
            if m.get("kind", "first_return") != "first_return":
                raise ValueError(f"ensemble: members[{i}] is of kind `{m.get('kind')}`, not first_return")
        return FirstReturnEnsemble([build_model(m, geometry) for m in members])
    raise ValueError(f"unknown model kind `{kind}` (first_return, temporal, polarnet, ensemble)")


@torch.no_grad()
def warm_start_from_doppler_max(model: FirstReturnModel, source: FirstReturnModel) -> None:
    """Initialise a full-cube `dse_maxskip` model (with `maxskip_norm: "own"`) from a trained
    `doppler_max` model of the same backbone, so that it starts as exactly that model: the
    backbone and head are copied; the first backbone conv reads the Doppler-max skip (the last
    input channel) with the source's weights and the DSE's C channels with zero weights; the
    skip's normalisation is the source's. The DSE and the cube normalisation keep their own
    initialisation (the first gradient step makes the DSE's weights matter). Raises
    `ValueError` if the two models do not fit together."""
    if not isinstance(model, FirstReturnModel) or not isinstance(source, FirstReturnModel):
        raise ValueError("warm start needs two single-frame first-return models")
    if source.front.kind != "doppler_max":
        raise ValueError(f"warm start needs a `doppler_max` source model, not `{source.front.kind}`")
    if model.front.kind != "dse_maxskip" or model.front.maxskip_norm != "own":
        raise ValueError("warm start from a Doppler-max model needs encoder `dse_maxskip` with maxskip_norm `own`")
    dst = model.backbone.state_dict()
    src = source.backbone.state_dict()
    if set(dst) != set(src):
        raise ValueError("warm start: the backbones differ (widths, cat_channels or head)")
    first = "unet.enc.0.0.0.weight"
    for key, value in src.items():
        if key == first:
            if dst[key].shape[1] != model.front.out_channels or value.shape[1] != 1 \
                    or dst[key].shape[0] != value.shape[0] or dst[key].shape[2:] != value.shape[2:]:
                raise ValueError(f"warm start: first conv {tuple(value.shape)} cannot seed {tuple(dst[key].shape)}")
            w = torch.zeros_like(dst[key])
            w[:, -1:] = value
            dst[key] = w
        elif dst[key].shape != value.shape:
            raise ValueError(f"warm start: backbone tensor `{key}` is {tuple(value.shape)} in the source, "
                             f"{tuple(dst[key].shape)} here")
        else:
            dst[key] = value.clone()
    model.backbone.load_state_dict(dst)
    model.front.skip_norm.load_state_dict(source.front.norm.state_dict())


def model_input(model: nn.Module, cube: torch.Tensor) -> torch.Tensor:
    """The graph input of a model from a batch of raw cubes ((N, D, R, A) or (N, K, D, R, A))."""
    if isinstance(model, PolarNetModel):
        return cube.amax(dim=1, keepdim=True)
    return cube


def count_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def math_prod(xs) -> int:
    return int(math.prod(xs))

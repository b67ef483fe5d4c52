"""Metrics of thesis §3.2.4, exactly as the core computes them (`src/metrics.rs`).

Per frame, over the valid mask M only: cells binarised into free / unfree (occupied ∪ unknown);
IoU_c = TP/(TP+FP+FN), **1 if the union is empty** (class absent in prediction and target);
mIoU = mean of the two; first-return MAE = mean over valid columns (columns with at least one
valid cell) of |t̂ − t|·Δr, no-hit = index R. Over N frames: means, and the population
variance of the per-frame MAE (two-pass). No metric is NaN: an empty mask or an empty
sequence is an error.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

FREE, OCCUPIED, UNKNOWN = 0, 1, 2


def hard_render(first_return: np.ndarray, range_bins: int) -> np.ndarray:
    """(..., A) first return → (..., R, A) states: free before, occupied at, unknown after;
    no-hit (= R) all free."""
    r = np.arange(range_bins).reshape((1,) * (first_return.ndim - 1) + (-1, 1))
    t = first_return[..., None, :]
    return ((r >= t).astype(np.int8) + (r > t).astype(np.int8)).astype(np.int8)


@dataclass
class FrameMetrics:
    iou_free: float
    iou_unfree: float
    miou: float
    mae_m: float
    free_absent: bool
    unfree_absent: bool
    free_free: int
    free_unfree: int
    unfree_free: int
    unfree_unfree: int


def _ratio_or_one(num: int, den: int) -> float:
    return 1.0 if den == 0 else num / den


def frame_metrics(pred_grid: np.ndarray, pred_fr: np.ndarray, target_fr: np.ndarray, mask: np.ndarray,
                  range_bin_m: float, target_grid: np.ndarray | None = None) -> FrameMetrics:
    """One frame. `pred_grid` (R, A) states as the method claims them; `pred_fr`,
    `target_fr` (A,) with R = no-hit; the target grid is the hard rendering of `target_fr`
    unless given."""
    mask = np.asarray(mask, dtype=bool)
    r, a = mask.shape
    if pred_grid.shape != (r, a):
        raise ValueError(f"predicted grid shape {pred_grid.shape}, expected {(r, a)}")
    if pred_fr.shape != (a,) or target_fr.shape != (a,):
        raise ValueError(f"first returns must be ({a},), got {pred_fr.shape} and {target_fr.shape}")
    cols = mask.any(axis=0)
    if not cols.any():
        raise ValueError("valid mask has no valid cell; metrics would be undefined")
    tg = hard_render(target_fr, r) if target_grid is None else target_grid
    pu = (pred_grid != FREE)[mask]
    tu = (tg != FREE)[mask]
    ff = int(np.sum(~pu & ~tu))
    fu = int(np.sum(~pu & tu))
    uf = int(np.sum(pu & ~tu))
    uu = int(np.sum(pu & tu))
    iou_free = _ratio_or_one(ff, ff + fu + uf)
    iou_unfree = _ratio_or_one(uu, uu + fu + uf)
    diff = np.abs(pred_fr.astype(np.int64) - target_fr.astype(np.int64))[cols]
    mae = float(diff.sum()) * range_bin_m / int(cols.sum())
    return FrameMetrics(iou_free, iou_unfree, 0.5 * (iou_free + iou_unfree), mae,
                        ff + fu + uf == 0, uu + fu + uf == 0, ff, fu, uf, uu)


def frame_first_returns(pred_fr: np.ndarray, target_fr: np.ndarray, mask: np.ndarray, range_bin_m: float) -> FrameMetrics:
    """Both sides first returns (both grids hard-rendered)."""
    r = np.asarray(mask).shape[0]
    return frame_metrics(hard_render(pred_fr, r), pred_fr, target_fr, mask, range_bin_m)


def summarise(frames: list[FrameMetrics]) -> dict:
    """Means over frames (eq. 3.72) and the population variance of frame MAE (eq. 3.73)."""
    n = len(frames)
    if n == 0:
        raise ValueError("no frames were evaluated; sequence means are undefined")
    mean = lambda k: sum(getattr(f, k) for f in frames) / n  # noqa: E731
    mae = mean("mae_m")
    var = sum((f.mae_m - mae) ** 2 for f in frames) / n
    return {
        "frames": n,
        "iou_free": mean("iou_free"),
        "iou_unfree": mean("iou_unfree"),
        "miou": mean("miou"),
        "mae_m": mae,
        "mae_var_m2": var,
        "frames_without_free": sum(f.free_absent for f in frames),
        "frames_without_unfree": sum(f.unfree_absent for f in frames),
    }


class SequenceMetrics:
    """Accumulates per-frame metrics of batches of first returns (hard-rendered)."""

    def __init__(self, range_bin_m: float):
        self.range_bin_m = range_bin_m
        self.frames: list[FrameMetrics] = []

    def add_first_returns(self, pred: np.ndarray, target: np.ndarray, mask: np.ndarray) -> None:
        """`pred`, `target` (N, A); `mask` (R, A) or (N, R, A)."""
        for i in range(pred.shape[0]):
            m = mask if mask.ndim == 2 else mask[i]
            self.frames.append(frame_first_returns(pred[i], target[i], m, self.range_bin_m))

    def add_grids(self, grids: np.ndarray, pred: np.ndarray, target: np.ndarray, mask: np.ndarray) -> None:
        for i in range(pred.shape[0]):
            m = mask if mask.ndim == 2 else mask[i]
            self.frames.append(frame_metrics(grids[i], pred[i], target[i], m, self.range_bin_m))

    def summary(self) -> dict:
        return summarise(self.frames)


def first_return_from_logits(logits: np.ndarray) -> np.ndarray:
    """(N, A, R+1) → (N, A) argmax, ties → lowest index (eq. 3.28; numpy's argmax does that)."""
    return np.argmax(logits, axis=-1)


def first_return_from_open(open_prob: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """PolarNet: nearest non-open valid cell per column; all open → no-hit (R). `open_prob`
    (N, R, A) sigmoid outputs (> 0.5 = open)."""
    n, r, a = open_prob.shape
    m = np.broadcast_to(mask, (n, r, a)) if mask.ndim == 2 else mask
    closed = (open_prob <= 0.5) & m
    has = closed.any(axis=1)
    first = np.argmax(closed, axis=1)
    return np.where(has, first, r)


def as_dict(f: FrameMetrics) -> dict:
    return asdict(f)

"""The polar geometry as written by the Rust core (`PolarGeometry` JSON, `scene.json`).

Only the serialised spec is trusted; bin centres are recomputed here with the core's formulas
(`src/geometry.rs`): row r has range (r + range_offset_bins)·Δr; column i has
sin θ_i = (N/2 − azimuth_offset_bins − i) / (N·d) (column 0 leftmost, θ positive left);
Doppler bin d has v = (d − D/2)·Δv.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

SPEC_KEYS = (
    "name",
    "range_bins",
    "range_bin_m",
    "range_offset_bins",
    "doppler_bins",
    "doppler_bin_mps",
    "azimuth_bins",
    "azimuth_fft_size",
    "azimuth_offset_bins",
    "element_spacing_wavelengths",
    "padding",
    "excluded_sectors",
)


class GeometryError(ValueError):
    """A geometry description that is missing a field or inconsistent."""


@dataclass
class Geometry:
    """A `PolarGeometry` spec (the fields the Rust core serialises)."""

    name: str
    range_bins: int
    range_bin_m: float
    range_offset_bins: int
    doppler_bins: int
    doppler_bin_mps: float
    azimuth_bins: int
    azimuth_fft_size: int
    azimuth_offset_bins: int
    element_spacing_wavelengths: float
    pad_range_far: int = 0
    pad_azimuth_each_side: int = 0
    excluded_sectors: list[tuple[float, float]] = field(default_factory=list)

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict[str, Any], where: str = "geometry") -> "Geometry":
        missing = [k for k in SPEC_KEYS if k not in d]
        if missing:
            raise GeometryError(f"{where}: missing field(s) {missing}")
        pad = d["padding"] or {}
        try:
            g = cls(
                name=str(d["name"]),
                range_bins=int(d["range_bins"]),
                range_bin_m=float(d["range_bin_m"]),
                range_offset_bins=int(d["range_offset_bins"]),
                doppler_bins=int(d["doppler_bins"]),
                doppler_bin_mps=float(d["doppler_bin_mps"]),
                azimuth_bins=int(d["azimuth_bins"]),
                azimuth_fft_size=int(d["azimuth_fft_size"]),
                azimuth_offset_bins=int(d["azimuth_offset_bins"]),
                element_spacing_wavelengths=float(d["element_spacing_wavelengths"]),
                pad_range_far=int(pad.get("range_far", 0)),
                pad_azimuth_each_side=int(pad.get("azimuth_each_side", 0)),
                excluded_sectors=[(float(s["min_deg"]), float(s["max_deg"])) for s in d["excluded_sectors"]],
            )
        except (TypeError, KeyError, ValueError) as e:
            raise GeometryError(f"{where}: bad field: {e}") from e
        g.validate(where)
        return g

    @classmethod
    def from_json(cls, text: str, where: str = "geometry") -> "Geometry":
        return cls.from_dict(json.loads(text), where)

    def validate(self, where: str = "geometry") -> None:
        for k in ("range_bins", "doppler_bins", "azimuth_bins", "azimuth_fft_size"):
            if getattr(self, k) <= 0:
                raise GeometryError(f"{where}: {k} must be > 0, got {getattr(self, k)}")
        if not (self.range_bin_m > 0 and math.isfinite(self.range_bin_m)):
            raise GeometryError(f"{where}: range_bin_m must be > 0, got {self.range_bin_m}")
        if not (self.element_spacing_wavelengths > 0):
            raise GeometryError(f"{where}: element_spacing_wavelengths must be > 0")
        for lo, hi in self.excluded_sectors:
            if not lo < hi:
                raise GeometryError(f"{where}: excluded sector min_deg {lo} >= max_deg {hi}")

    def to_dict(self) -> dict[str, Any]:
        """The spec in the core's JSON layout (plus derived centres, as the core writes)."""
        return {
            "name": self.name,
            "range_bins": self.range_bins,
            "range_bin_m": self.range_bin_m,
            "range_offset_bins": self.range_offset_bins,
            "doppler_bins": self.doppler_bins,
            "doppler_bin_mps": self.doppler_bin_mps,
            "azimuth_bins": self.azimuth_bins,
            "azimuth_fft_size": self.azimuth_fft_size,
            "azimuth_offset_bins": self.azimuth_offset_bins,
            "element_spacing_wavelengths": self.element_spacing_wavelengths,
            "padding": {"range_far": self.pad_range_far, "azimuth_each_side": self.pad_azimuth_each_side},
            "excluded_sectors": [{"min_deg": lo, "max_deg": hi} for lo, hi in self.excluded_sectors],
            "range_centres_m": self.range_centres().tolist(),
            "azimuth_centres_rad": self.azimuth_centres().tolist(),
            "doppler_velocities_mps": self.doppler_velocities().tolist(),
        }

    # ---- shipped geometries (same numbers as src/geometry.rs) ---------------------------
    @classmethod
    def radelft(cls) -> "Geometry":
        return cls(
            name="radelft",
            range_bins=500,
            range_bin_m=0.100438,
            range_offset_bins=10,
            doppler_bins=128,
            doppler_bin_mps=0.046071,
            azimuth_bins=240,
            azimuth_fft_size=256,
            azimuth_offset_bins=8,
            element_spacing_wavelengths=0.4972,
            pad_range_far=12,
            pad_azimuth_each_side=8,
            excluded_sectors=[(-63.0, -37.0)],
        )

    @classmethod
    def tiny(cls, range_bins: int = 16, doppler_bins: int = 8, azimuth_bins: int = 12, name: str = "tiny") -> "Geometry":
        """A small test geometry (mirror-symmetric azimuth grid about column A/2)."""
        return cls(
            name=name,
            range_bins=range_bins,
            range_bin_m=0.4,
            range_offset_bins=1,
            doppler_bins=doppler_bins,
            doppler_bin_mps=0.1,
            azimuth_bins=azimuth_bins,
            azimuth_fft_size=azimuth_bins + 4,
            azimuth_offset_bins=2,
            element_spacing_wavelengths=0.5,
            excluded_sectors=[(-40.0, -25.0)],
        )

    # ---- derived quantities -------------------------------------------------------------
    def cube_shape(self) -> tuple[int, int, int]:
        """(R, D, A), the order of `cubes.npy` frames."""
        return (self.range_bins, self.doppler_bins, self.azimuth_bins)

    def grid_shape(self) -> tuple[int, int]:
        return (self.range_bins, self.azimuth_bins)

    def range_centres(self) -> np.ndarray:
        return (np.arange(self.range_bins) + self.range_offset_bins) * self.range_bin_m

    def azimuth_sines(self) -> np.ndarray:
        n, d = self.azimuth_fft_size, self.element_spacing_wavelengths
        return (n / 2 - self.azimuth_offset_bins - np.arange(self.azimuth_bins)) / (n * d)

    def azimuth_centres(self) -> np.ndarray:
        return np.arcsin(np.clip(self.azimuth_sines(), -1.0, 1.0))

    def doppler_velocities(self) -> np.ndarray:
        return (np.arange(self.doppler_bins) - self.doppler_bins // 2) * self.doppler_bin_mps

    def valid_columns(self) -> np.ndarray:
        deg = np.degrees(self.azimuth_centres())
        ok = np.ones(self.azimuth_bins, dtype=bool)
        for lo, hi in self.excluded_sectors:
            ok &= ~((deg >= lo) & (deg <= hi))
        return ok

    def valid_mask(self) -> np.ndarray:
        """(R, A) bool: the physical grid minus excluded sectors (the core's `ValidMask::from_geometry`)."""
        return np.broadcast_to(self.valid_columns()[None, :], self.grid_shape()).copy()

    def mirror_columns(self) -> np.ndarray:
        """Column j with sin θ_j = −sin θ_i for each column i, or −1 where none exists.

        sin θ_i = (N/2 − o − i)/(N d), so the partner is j = N − 2o − i; columns whose partner
        falls outside [0, A) cannot be mirrored exactly (they are masked out after mirroring).
        """
        j = self.azimuth_fft_size - 2 * self.azimuth_offset_bins - np.arange(self.azimuth_bins)
        return np.where((j >= 0) & (j < self.azimuth_bins), j, -1)

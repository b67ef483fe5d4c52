//! The concentric zone model (CZM): horizontal range and azimuth → patch.
//!
//! Four zones with starts m₀, (7m₀+M)/8, (3m₀+M)/4, (m₀+M)/2 and outer edge M; each zone has
//! its own ring and sector counts. Patches are numbered in processing order
//! (zone → ring → sector), so a counting sort by patch id gives the traversal order.
#![allow(
    clippy::indexing_slicing,
    reason = "zone/ring/sector indices come from clamped divisions over the validated concentric zone model, whose tables are allocated for them"
)]

use std::f64::consts::PI;

use super::params::PatchworkParams;

/// Where a point falls in the zone model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PatchIndex {
    /// Zone 0..4.
    pub zone: usize,
    /// Ring within the zone.
    pub ring: usize,
    /// Sector within the zone.
    pub sector: usize,
}

/// The zone model built from the parameters once.
#[derive(Clone, Debug)]
pub struct ConcentricZoneModel {
    min_range: f64,
    max_range: f64,
    /// Zone starts, m (horizontal range).
    zone_starts: [f64; 4],
    ring_sizes: [f64; 4],
    sector_sizes: [f64; 4],
    rings: [usize; 4],
    sectors: [usize; 4],
    /// First patch id of each zone.
    patch_base: [usize; 4],
    /// First concentric ring index of each zone.
    ring_base: [usize; 4],
    patches: usize,
}

impl ConcentricZoneModel {
    /// Build from validated parameters (exactly four zones).
    pub fn new(params: &PatchworkParams) -> Self {
        let (m0, m) = (params.min_range, params.max_range);
        let zone_starts = [m0, (7.0 * m0 + m) / 8.0, (3.0 * m0 + m) / 4.0, (m0 + m) / 2.0];
        let ends = [zone_starts[1], zone_starts[2], zone_starts[3], m];
        let mut rings = [0; 4];
        let mut sectors = [0; 4];
        let mut ring_sizes = [0.0; 4];
        let mut sector_sizes = [0.0; 4];
        let mut patch_base = [0; 4];
        let mut ring_base = [0; 4];
        let (mut p, mut r) = (0, 0);
        for z in 0..4 {
            rings[z] = params.num_rings_each_zone[z];
            sectors[z] = params.num_sectors_each_zone[z];
            ring_sizes[z] = (ends[z] - zone_starts[z]) / rings[z] as f64;
            sector_sizes[z] = 2.0 * PI / sectors[z] as f64;
            patch_base[z] = p;
            ring_base[z] = r;
            p += rings[z] * sectors[z];
            r += rings[z];
        }
        ConcentricZoneModel {
            min_range: m0,
            max_range: m,
            zone_starts,
            ring_sizes,
            sector_sizes,
            rings,
            sectors,
            patch_base,
            ring_base,
            patches: p,
        }
    }

    /// Total number of patches (504 at the defaults).
    pub fn patch_count(&self) -> usize {
        self.patches
    }

    /// Total number of concentric rings (14 at the defaults).
    pub fn ring_count(&self) -> usize {
        self.rings.iter().sum()
    }

    /// Zone starts, m.
    pub fn zone_starts(&self) -> [f64; 4] {
        self.zone_starts
    }

    /// Rings in zone `z`.
    pub fn rings(&self, zone: usize) -> usize {
        self.rings[zone]
    }

    /// Sectors in zone `z`.
    pub fn sectors(&self, zone: usize) -> usize {
        self.sectors[zone]
    }

    /// Patch id of (zone, ring, sector).
    pub fn patch_id(&self, idx: PatchIndex) -> usize {
        self.patch_base[idx.zone] + idx.ring * self.sectors[idx.zone] + idx.sector
    }

    /// Global concentric ring index of (zone, ring).
    pub fn concentric_ring(&self, zone: usize, ring: usize) -> usize {
        self.ring_base[zone] + ring
    }

    /// The patch of a point (LiDAR frame, m), or `None` outside min_range < r ≤ max_range.
    ///
    /// r = hypot(x, y) and θ = atan2(y, x) mapped into [0, 2π), both in double from the float
    /// coordinates (as pypatchworkpp 1.4.1 does); zone tests use strict `<` against the next
    /// zone start; ring and sector indices are truncated and capped at the last one.
    #[inline]
    pub fn locate(&self, x: f32, y: f32) -> Option<PatchIndex> {
        let (x, y) = (x as f64, y as f64);
        let r = x.hypot(y);
        if !(r <= self.max_range && r > self.min_range) {
            return None;
        }
        let zone = if r < self.zone_starts[1] {
            0
        } else if r < self.zone_starts[2] {
            1
        } else if r < self.zone_starts[3] {
            2
        } else {
            3
        };
        let ring = (((r - self.zone_starts[zone]) / self.ring_sizes[zone]) as usize).min(self.rings[zone] - 1);
        let sector = self.sector_of(x, y, zone);
        Some(PatchIndex { zone, ring, sector })
    }

    /// Sector index ⌊θ / width⌋ (capped) with θ = atan2(y, x) in [0, 2π), exactly as with the
    /// libm `atan2`, but cheaply: a polynomial θ (error < 3e-7 rad) decides unless it lies
    /// within 1e-5 rad of a sector boundary, where the exact `atan2` is computed.
    #[inline]
    fn sector_of(&self, x: f64, y: f64, zone: usize) -> usize {
        let w = self.sector_sizes[zone];
        let last = self.sectors[zone] - 1;
        let approx = fast_theta(x, y);
        let f = approx / w;
        let margin = APPROX_MARGIN_RAD / w;
        // f ≥ 0, so truncation is floor (and avoids a libm `floor` call without SSE4.1).
        let k = f as usize;
        let frac = f - k as f64;
        if frac > margin && 1.0 - frac > margin && approx > APPROX_MARGIN_RAD {
            return k.min(last);
        }
        let mut theta = y.atan2(x);
        if theta < 0.0 {
            theta += 2.0 * PI;
        }
        ((theta / w) as usize).min(last)
    }
}

/// Bound used around sector boundaries for the polynomial azimuth (10× its error).
const APPROX_MARGIN_RAD: f64 = 1e-5;

/// atan2(y, x) mapped into [0, 2π) to about 3e-7 rad: octant reduction and a degree-13
/// odd polynomial for atan on [0, 1].
#[inline]
fn fast_theta(x: f64, y: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if mx == 0.0 {
        return 0.0;
    }
    let a = mn / mx;
    let s = a * a;
    // Least-squares fit of atan(a)/a in s = a² on Chebyshev nodes; max error 2.7e-7 rad.
    const C: [f64; 7] = [
        0.999_996_634_619_214_5,
        -0.333_183_026_056_757_76,
        0.198_132_107_048_163_23,
        -0.132_475_116_950_990_07,
        0.079_810_996_780_772_44,
        -0.033_725_753_083_084_03,
        0.006_842_562_354_744_361_4,
    ];
    let p = C[6];
    let p = p * s + C[5];
    let p = p * s + C[4];
    let p = p * s + C[3];
    let p = p * s + C[2];
    let p = p * s + C[1];
    let p = p * s + C[0];
    let mut r = p * a;
    if ay > ax {
        r = std::f64::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        r = 2.0 * PI - r;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_zone_edges_and_counts() {
        let czm = ConcentricZoneModel::new(&PatchworkParams::default());
        let s = czm.zone_starts();
        assert!((s[1] - 12.3625).abs() < 1e-12 && (s[2] - 22.025).abs() < 1e-12 && (s[3] - 41.35).abs() < 1e-12);
        assert_eq!(czm.patch_count(), 504);
        assert_eq!(czm.ring_count(), 14);
    }

    #[test]
    fn fast_sector_equals_exact_atan2_sector() {
        let czm = ConcentricZoneModel::new(&PatchworkParams::default());
        let mut worst = 0.0f64;
        for k in 0..200_000 {
            let t = k as f64 * 2.0 * PI / 200_000.0;
            let (x, y) = ((30.0 * t.cos()) as f32 as f64, (30.0 * t.sin()) as f32 as f64);
            let mut exact = y.atan2(x);
            if exact < 0.0 {
                exact += 2.0 * PI;
            }
            worst = worst.max((fast_theta(x, y) - exact).abs().min(2.0 * PI - (fast_theta(x, y) - exact).abs()));
            for zone in 0..4 {
                let w = czm.sector_sizes[zone];
                assert_eq!(czm.sector_of(x, y, zone), ((exact / w) as usize).min(czm.sectors[zone] - 1), "{x} {y}");
            }
        }
        assert!(worst < 5e-7, "polynomial error {worst}");
        // Exactly on the axes and at boundaries.
        for (x, y) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, -0.0), (1.0, 1.0)] {
            let mut exact = f64::atan2(y, x);
            if exact < 0.0 {
                exact += 2.0 * PI;
            }
            assert_eq!(czm.sector_of(x, y, 2), ((exact / czm.sector_sizes[2]) as usize).min(53));
        }
    }

    #[test]
    fn locate_boundaries() {
        let czm = ConcentricZoneModel::new(&PatchworkParams::default());
        assert_eq!(czm.locate(2.69, 0.0), None, "inside min_range");
        assert!(czm.locate(2.71, 0.0).is_some());
        assert_eq!(czm.locate(80.0, 0.0).map(|p| (p.zone, p.ring)), Some((3, 3)), "r = max_range is included");
        assert_eq!(czm.locate(80.01, 0.0), None);
        // θ = 0 is sector 0 (1.4.1: [0, 2π)).
        assert_eq!(czm.locate(5.0, 0.0), Some(PatchIndex { zone: 0, ring: 0, sector: 0 }));
        // Just below the x axis: the last sector.
        assert_eq!(czm.locate(5.0, -1e-3).map(|p| p.sector), Some(15));
        assert_eq!(czm.locate(12.3625, 0.0).map(|p| (p.zone, p.ring)), Some((1, 0)));
        assert_eq!(czm.locate(-0.1, 8.0), Some(PatchIndex { zone: 0, ring: 1, sector: 4 }));
        let id = czm.patch_id(PatchIndex { zone: 1, ring: 0, sector: 6 });
        assert_eq!(id, 32 + 6);
        assert_eq!(czm.concentric_ring(1, 1), 3);
    }
}

//! [`PolarGeometry`]: one sensor's polar range–azimuth(–Doppler) grid — range-bin centres,
//! non-uniform azimuth-bin centres (uniform in sin θ), Doppler-bin velocities, network padding
//! and excluded sectors — with O(1) nearest-bin look-ups that invert the arcsine, and its JSON
//! form. Built from a [`GeometrySpec`]; `SensorConfig::geometry` derives that spec from a sensor.
#![allow(
    clippy::indexing_slicing,
    reason = "the centre tables have one entry per bin of a validated geometry (≥ 1 bin, checked by `from_spec`); the look-ups clamp to [0, n − 1]"
)]

use serde::{Deserialize, Serialize};

use super::{MAX_CELLS, MAX_FFT_SIZE};
use crate::check;
use crate::error::{Error, Result};

/// Zero padding the networks add around the physical grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Padding {
    /// Range bins appended at the far end.
    pub range_far: usize,
    /// Azimuth bins added on each side.
    pub azimuth_each_side: usize,
}

/// An azimuth sector excluded from supervision and metrics (e.g. occluded by the radar mount).
/// Degrees, θ positive to the left; `min_deg < max_deg`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AzimuthSector {
    /// Lower bound, degrees.
    pub min_deg: f64,
    /// Upper bound, degrees.
    pub max_deg: f64,
}

impl AzimuthSector {
    /// Whether an azimuth (radians) lies inside the sector (bounds included).
    pub fn contains_rad(&self, azimuth_rad: f64) -> bool {
        let deg = azimuth_rad.to_degrees();
        deg >= self.min_deg && deg <= self.max_deg
    }
}

/// The parameters that define a [`PolarGeometry`] (what is serialised).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    /// Geometry name.
    pub name: String,
    /// Number of range bins R.
    pub range_bins: usize,
    /// Range bin size Δr, m.
    pub range_bin_m: f64,
    /// FFT bin index of range row 0 (row r has range (r + offset)·Δr).
    pub range_offset_bins: usize,
    /// Number of Doppler bins D (bin d has velocity (d − D/2)·Δv).
    pub doppler_bins: usize,
    /// Doppler bin size Δv, m/s (v > 0: range increasing).
    pub doppler_bin_mps: f64,
    /// Number of azimuth bins A.
    pub azimuth_bins: usize,
    /// Azimuth FFT size N.
    pub azimuth_fft_size: usize,
    /// Fftshifted FFT index of column 0.
    pub azimuth_offset_bins: usize,
    /// Element spacing d, wavelengths.
    pub element_spacing_wavelengths: f64,
    /// Network padding.
    pub padding: Padding,
    /// Excluded azimuth sectors.
    pub excluded_sectors: Vec<AzimuthSector>,
}

/// JSON form of a geometry: the spec plus the derived bin centres, for independent tools.
#[derive(Serialize)]
struct GeometryRepr {
    #[serde(flatten)]
    spec: GeometrySpec,
    range_centres_m: Vec<f64>,
    azimuth_centres_rad: Vec<f64>,
    doppler_velocities_mps: Vec<f64>,
}

/// What a geometry is read from: the spec's fields (unknown fields refused; `flatten` would
/// silently accept them) and, optionally, the derived centres we write, which are recomputed.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryIn {
    name: String,
    range_bins: usize,
    range_bin_m: f64,
    range_offset_bins: usize,
    doppler_bins: usize,
    doppler_bin_mps: f64,
    azimuth_bins: usize,
    azimuth_fft_size: usize,
    azimuth_offset_bins: usize,
    element_spacing_wavelengths: f64,
    padding: Padding,
    excluded_sectors: Vec<AzimuthSector>,
    #[serde(default, rename = "range_centres_m")]
    _range_centres_m: serde::de::IgnoredAny,
    #[serde(default, rename = "azimuth_centres_rad")]
    _azimuth_centres_rad: serde::de::IgnoredAny,
    #[serde(default, rename = "doppler_velocities_mps")]
    _doppler_velocities_mps: serde::de::IgnoredAny,
}

/// One sensor's polar grid: range-bin centres, non-uniform azimuth-bin centres, Doppler-bin
/// velocities, network padding and excluded sectors.
///
/// Grids over this geometry are (R, A) arrays, range rows, azimuth columns. All look-ups are
/// O(1): the azimuth mapping is inverted through the arcsine, never scanned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GeometryIn", into = "GeometryRepr")]
pub struct PolarGeometry {
    spec: GeometrySpec,
    range_centres: Vec<f64>,
    azimuth_centres: Vec<f64>,
    azimuth_sin: Vec<f64>,
    doppler_velocities: Vec<f64>,
    valid_columns: Vec<bool>,
}

impl TryFrom<GeometryIn> for PolarGeometry {
    type Error = Error;
    fn try_from(r: GeometryIn) -> Result<Self> {
        PolarGeometry::from_spec(GeometrySpec {
            name: r.name,
            range_bins: r.range_bins,
            range_bin_m: r.range_bin_m,
            range_offset_bins: r.range_offset_bins,
            doppler_bins: r.doppler_bins,
            doppler_bin_mps: r.doppler_bin_mps,
            azimuth_bins: r.azimuth_bins,
            azimuth_fft_size: r.azimuth_fft_size,
            azimuth_offset_bins: r.azimuth_offset_bins,
            element_spacing_wavelengths: r.element_spacing_wavelengths,
            padding: r.padding,
            excluded_sectors: r.excluded_sectors,
        })
    }
}

impl From<PolarGeometry> for GeometryRepr {
    fn from(g: PolarGeometry) -> Self {
        GeometryRepr {
            range_centres_m: g.range_centres,
            azimuth_centres_rad: g.azimuth_centres,
            doppler_velocities_mps: g.doppler_velocities,
            spec: g.spec,
        }
    }
}

impl PolarGeometry {
    /// Build a geometry from its parameters, validating them.
    pub fn from_spec(spec: GeometrySpec) -> Result<Self> {
        check::int_in_range("geometry.range_bins", spec.range_bins, 1, MAX_FFT_SIZE)?;
        check::int_in_range("geometry.doppler_bins", spec.doppler_bins, 1, MAX_FFT_SIZE)?;
        check::int_in_range("geometry.azimuth_bins", spec.azimuth_bins, 1, MAX_FFT_SIZE)?;
        check::int_in_range("geometry.azimuth_fft_size", spec.azimuth_fft_size, 1, MAX_FFT_SIZE)?;
        check::int_in_range("geometry.range_offset_bins", spec.range_offset_bins, 0, MAX_FFT_SIZE)?;
        check::int_in_range("geometry.azimuth_offset_bins", spec.azimuth_offset_bins, 0, MAX_FFT_SIZE)?;
        let cells = check::checked_product(
            "geometry.range_bins × doppler_bins × azimuth_bins",
            &[spec.range_bins, spec.doppler_bins, spec.azimuth_bins],
        )?;
        check::at_most("geometry.range_bins × doppler_bins × azimuth_bins", cells, MAX_CELLS, "cube cells")?;
        check::positive("geometry.range_bin_m", spec.range_bin_m)?;
        check::positive("geometry.doppler_bin_mps", spec.doppler_bin_mps)?;
        check::positive("geometry.element_spacing_wavelengths", spec.element_spacing_wavelengths)?;
        for (k, sector) in spec.excluded_sectors.iter().enumerate() {
            check::ordered(&format!("geometry.excluded_sectors[{k}]"), sector.min_deg, sector.max_deg, true)?;
        }
        let n = spec.azimuth_fft_size as f64;
        let half = (spec.azimuth_fft_size / 2) as f64;
        let mut azimuth_sin = Vec::with_capacity(spec.azimuth_bins);
        for i in 0..spec.azimuth_bins {
            let s = (half - spec.azimuth_offset_bins as f64 - i as f64) / (n * spec.element_spacing_wavelengths);
            if s.abs() >= 1.0 {
                return Err(Error::params("geometry.azimuth", format!("column {i} has |sin θ| = {s:.4} ≥ 1")));
            }
            azimuth_sin.push(s);
        }
        let azimuth_centres: Vec<f64> = azimuth_sin.iter().map(|s| s.asin()).collect();
        let range_centres =
            (0..spec.range_bins).map(|r| (r + spec.range_offset_bins) as f64 * spec.range_bin_m).collect();
        let half_d = (spec.doppler_bins / 2) as f64;
        let doppler_velocities = (0..spec.doppler_bins).map(|d| (d as f64 - half_d) * spec.doppler_bin_mps).collect();
        let valid_columns =
            azimuth_centres.iter().map(|&a| !spec.excluded_sectors.iter().any(|s| s.contains_rad(a))).collect();
        Ok(PolarGeometry { spec, range_centres, azimuth_centres, azimuth_sin, doppler_velocities, valid_columns })
    }
    /// The parameters.
    pub fn spec(&self) -> &GeometrySpec {
        &self.spec
    }
    /// Geometry name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }
    /// Number of range bins R.
    pub fn range_bins(&self) -> usize {
        self.spec.range_bins
    }
    /// Number of Doppler bins D.
    pub fn doppler_bins(&self) -> usize {
        self.spec.doppler_bins
    }
    /// Number of azimuth bins A.
    pub fn azimuth_bins(&self) -> usize {
        self.spec.azimuth_bins
    }
    /// (R, D, A).
    pub fn cube_shape(&self) -> (usize, usize, usize) {
        (self.spec.range_bins, self.spec.doppler_bins, self.spec.azimuth_bins)
    }
    /// (R, A) of a polar grid.
    pub fn grid_shape(&self) -> (usize, usize) {
        (self.spec.range_bins, self.spec.azimuth_bins)
    }
    /// Range bin size Δr, m.
    pub fn range_bin_m(&self) -> f64 {
        self.spec.range_bin_m
    }
    /// Doppler bin size Δv, m/s.
    pub fn doppler_bin_mps(&self) -> f64 {
        self.spec.doppler_bin_mps
    }
    /// Network padding.
    pub fn padding(&self) -> Padding {
        self.spec.padding
    }
    /// Padded (R, A) used by networks.
    pub fn padded_grid_shape(&self) -> (usize, usize) {
        (
            self.spec.range_bins + self.spec.padding.range_far,
            self.spec.azimuth_bins + 2 * self.spec.padding.azimuth_each_side,
        )
    }
    /// Excluded azimuth sectors.
    pub fn excluded_sectors(&self) -> &[AzimuthSector] {
        &self.spec.excluded_sectors
    }

    /// Range-bin centres, m (slant range).
    pub fn range_centres(&self) -> &[f64] {
        &self.range_centres
    }
    /// Range of bin `r`, m.
    pub fn range_of(&self, range_bin: usize) -> f64 {
        (range_bin + self.spec.range_offset_bins) as f64 * self.spec.range_bin_m
    }
    /// Azimuth-bin centres, radians (positive left; column 0 leftmost).
    pub fn azimuth_centres(&self) -> &[f64] {
        &self.azimuth_centres
    }
    /// sin θ of each azimuth-bin centre.
    pub fn azimuth_sines(&self) -> &[f64] {
        &self.azimuth_sin
    }
    /// Doppler-bin velocities, m/s (v > 0: range increasing).
    pub fn doppler_velocities(&self) -> &[f64] {
        &self.doppler_velocities
    }
    /// Whether azimuth column `a` lies outside every excluded sector.
    pub fn column_is_valid(&self, azimuth_bin: usize) -> bool {
        self.valid_columns.get(azimuth_bin).copied().unwrap_or(false)
    }
    /// Per-column validity (false inside excluded sectors).
    pub fn valid_columns(&self) -> &[bool] {
        &self.valid_columns
    }

    /// Fractional range index of a range (m): 0.0 at bin 0's centre. Any finite input.
    pub fn fractional_range_bin(&self, range_m: f64) -> f64 {
        range_m / self.spec.range_bin_m - self.spec.range_offset_bins as f64
    }

    /// Nearest range bin, or `None` if the range lies outside [first − Δr/2, last + Δr/2).
    pub fn nearest_range_bin(&self, range_m: f64) -> Option<usize> {
        let f = self.fractional_range_bin(range_m);
        if !(f >= -0.5 && f < self.spec.range_bins as f64 - 0.5) {
            return None;
        }
        Some(((f + 0.5).floor() as usize).min(self.spec.range_bins - 1))
    }

    /// Fractional azimuth index of sin θ (linear in sin θ: the grid is uniform there).
    /// Column `i` has index exactly `i`.
    pub fn fractional_azimuth_bin_of_sin(&self, sin_azimuth: f64) -> f64 {
        let n = self.spec.azimuth_fft_size as f64;
        let half = (self.spec.azimuth_fft_size / 2) as f64;
        half - self.spec.azimuth_offset_bins as f64 - n * self.spec.element_spacing_wavelengths * sin_azimuth
    }

    /// Fractional azimuth index of an azimuth in radians (through sin θ).
    pub fn fractional_azimuth_bin(&self, azimuth_rad: f64) -> f64 {
        self.fractional_azimuth_bin_of_sin(azimuth_rad.sin())
    }

    /// The azimuth field of view [min, max] in radians: the grid's outermost centres widened by
    /// half of the outermost bin spacing (in angle).
    pub fn azimuth_limits(&self) -> (f64, f64) {
        let a = &self.azimuth_centres;
        let n = a.len();
        if n == 1 {
            return (a[0], a[0]);
        }
        let max = a[0] + 0.5 * (a[0] - a[1]);
        let min = a[n - 1] - 0.5 * (a[n - 2] - a[n - 1]);
        (min, max)
    }

    /// Nearest azimuth bin **in angle** on the non-uniform grid, or `None` outside
    /// [`azimuth_limits`](Self::azimuth_limits). O(1): the arcsine mapping gives the two
    /// neighbouring columns; the closer centre (in radians) wins, ties to the lower index.
    pub fn nearest_azimuth_bin(&self, azimuth_rad: f64) -> Option<usize> {
        if !azimuth_rad.is_finite() {
            return None;
        }
        let (min, max) = self.azimuth_limits();
        if azimuth_rad < min || azimuth_rad > max || azimuth_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return None;
        }
        let a = self.spec.azimuth_bins;
        let f = self.fractional_azimuth_bin(azimuth_rad).clamp(0.0, (a - 1) as f64);
        let lo = f.floor() as usize;
        let hi = (lo + 1).min(a - 1);
        let (dl, dh) = ((azimuth_rad - self.azimuth_centres[lo]).abs(), (azimuth_rad - self.azimuth_centres[hi]).abs());
        Some(if dh < dl { hi } else { lo })
    }

    /// Nearest (range, azimuth) bin of a point in the radar frame (x forward, y left, z up):
    /// slant range and atan2(y, x). `None` outside the grid.
    pub fn nearest_bin_of_point(&self, x: f64, y: f64, z: f64) -> Option<(usize, usize)> {
        let r = (x * x + y * y + z * z).sqrt();
        Some((self.nearest_range_bin(r)?, self.nearest_azimuth_bin(y.atan2(x))?))
    }

    /// Doppler bin of a radial velocity (m/s), folded into 0..D (TDM ambiguity):
    /// D/2 + round(v/Δv) mod D.
    pub fn folded_doppler_bin(&self, velocity_mps: f64) -> usize {
        let d = self.spec.doppler_bins as i64;
        let k = (velocity_mps / self.spec.doppler_bin_mps).round() as i64 + d / 2;
        k.rem_euclid(d) as usize
    }

    /// Whether two geometries describe the same grid (spec equality).
    pub fn same_grid(&self, other: &PolarGeometry) -> bool {
        self.spec == other.spec
    }

    /// Error unless `other` has the same grid.
    pub fn check_same(&self, what: &str, other: &PolarGeometry) -> Result<()> {
        if self.same_grid(other) {
            Ok(())
        } else {
            Err(Error::GeometryMismatch { what: what.into(), expected: self.describe(), found: other.describe() })
        }
    }

    /// `name R×D×A`.
    pub fn describe(&self) -> String {
        format!("{} {}×{}×{}", self.spec.name, self.spec.range_bins, self.spec.doppler_bins, self.spec.azimuth_bins)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::SensorConfig;

    #[test]
    fn radelft_matches_design_numbers() {
        let g = PolarGeometry::radelft();
        assert_eq!(g.cube_shape(), (500, 128, 240));
        for r in [0usize, 1, 250, 499] {
            let expected = (r + 10) as f64 * 0.100438;
            assert!((g.range_of(r) - expected).abs() < 1e-4, "row {r}: {} vs {expected}", g.range_of(r));
        }
        for i in [0usize, 1, 120, 200, 239] {
            let expected = (120.0 - i as f64) / (256.0 * 0.4972);
            assert!((g.azimuth_sines()[i] - expected).abs() < 1e-12);
        }
        assert!((g.azimuth_centres()[0].to_degrees() - 70.52).abs() < 0.01);
        assert_eq!(g.azimuth_centres()[120], 0.0);
        for d in [0usize, 64, 127] {
            let expected = (d as f64 - 64.0) * 0.046071;
            assert!((g.doppler_velocities()[d] - expected).abs() < 1e-4);
        }
        assert!((g.doppler_bin_mps() - 0.046_070_584_558_319_36).abs() < 1e-15);
        assert_eq!(g.padded_grid_shape(), (512, 256));
        let invalid: Vec<usize> = (0..240).filter(|&a| !g.column_is_valid(a)).collect();
        assert!(!invalid.is_empty());
        for &a in &invalid {
            let deg = g.azimuth_centres()[a].to_degrees();
            assert!((-63.0..=-37.0).contains(&deg));
        }
    }

    #[test]
    fn compact_is_consistent() {
        let g = PolarGeometry::compact();
        assert_eq!(g.cube_shape(), (128, 32, 64));
        assert!((g.range_bin_m() - 0.4).abs() < 1e-9);
        assert!(g.range_of(127) > 50.0);
        assert!(g.azimuth_centres()[0].to_degrees() > 70.0);
        assert_eq!(SensorConfig::compact().virtual_array.overlap_pairs().len(), 2);
    }

    #[test]
    fn geometry_json_round_trip() {
        let g = PolarGeometry::radelft();
        let json = serde_json::to_string(&g).unwrap();
        assert!(json.contains("azimuth_centres_rad"));
        let back: PolarGeometry = serde_json::from_str(&json).unwrap();
        assert_eq!(g, back);
    }

    #[test]
    fn nearest_bins_at_centres_and_outside() {
        let g = PolarGeometry::radelft();
        for a in 0..240 {
            assert_eq!(g.nearest_azimuth_bin(g.azimuth_centres()[a]), Some(a));
        }
        for r in 0..500 {
            assert_eq!(g.nearest_range_bin(g.range_centres()[r]), Some(r));
        }
        assert_eq!(g.nearest_range_bin(0.5), None);
        assert_eq!(g.nearest_range_bin(60.0), None);
        assert_eq!(g.nearest_azimuth_bin(80f64.to_radians()), None);
        assert_eq!(g.nearest_azimuth_bin(f64::NAN), None);
    }
}

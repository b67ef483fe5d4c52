//! Sensor configuration and the polar range–azimuth(–Doppler) grid it produces.
//!
//! A [`SensorConfig`] holds the physical chirp and array parameters and the FFT sizes and
//! crops of the processing chain; [`SensorConfig::geometry`] derives the [`PolarGeometry`]
//! from them. Nothing is typed in as a table: the `radelft` and `compact` geometries and any
//! user geometry come out of the same code.
//!
//! Conventions (DESIGN.md §2): radar frame x forward, y left, z up, metres. Azimuth
//! θ = atan2(y, x), positive to the left. Range is slant range. The azimuth grid is uniform in
//! sin θ (the angle-FFT spatial-frequency grid), so it is **not** uniform in θ: column `i`
//! has sin θ_i = (N/2 − crop_start − i) / (N·d) for an N-point azimuth FFT and element spacing
//! d wavelengths, i.e. column 0 is the most positive (leftmost) angle.

use serde::{Deserialize, Serialize};

use crate::check;
use crate::error::{Error, Result};

/// Speed of light used by the chain, m/s. The RaDelft devkit uses 3e8 (module_param.m), and
/// its range cell 0.100438 m follows from it.
pub const SPEED_OF_LIGHT: f64 = 3.0e8;

/// Largest FFT size and largest bin count per axis a configuration may ask for (2^16): far above
/// any automotive radar (RaDelft's largest FFT is 512), far below what would exhaust memory.
pub const MAX_FFT_SIZE: usize = 1 << 16;

/// Largest number of cube cells (R·D·A) or ADC samples per frame a configuration may imply
/// (2^28, 1 GiB of f32): refuses configurations that would need unbounded memory or work.
pub const MAX_CELLS: usize = 1 << 28;

/// A contiguous run of FFT bins kept by a crop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinCrop {
    /// First kept bin (0-based; for the azimuth crop, in the fftshifted order).
    pub start: usize,
    /// Number of kept bins.
    pub len: usize,
}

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

/// MIMO virtual array: TX and RX element positions in units of the element spacing d.
///
/// Virtual channel `v = tx_slot · rx_count + rx` (both 0-based, TX in transmission order, RX in
/// array order) sits at horizontal position `tx_azimuth[tx] + rx_azimuth[rx]` and vertical
/// position `tx_elevation[tx] + rx_elevation[rx]`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VirtualArray {
    /// Horizontal position of each TX slot.
    pub tx_azimuth: Vec<i32>,
    /// Vertical position of each TX slot.
    pub tx_elevation: Vec<i32>,
    /// Horizontal position of each RX.
    pub rx_azimuth: Vec<i32>,
    /// Vertical position of each RX.
    pub rx_elevation: Vec<i32>,
}

impl VirtualArray {
    /// Number of TX slots (TDM).
    pub fn tx_slots(&self) -> usize {
        self.tx_azimuth.len()
    }
    /// Number of receivers.
    pub fn rx_count(&self) -> usize {
        self.rx_azimuth.len()
    }
    /// Number of virtual channels.
    pub fn channels(&self) -> usize {
        self.tx_slots() * self.rx_count()
    }
    /// Channel index of (TX slot, RX).
    pub fn channel(&self, tx_slot: usize, rx: usize) -> usize {
        tx_slot * self.rx_count() + rx
    }
    /// TX slot of a channel.
    pub fn tx_slot_of(&self, channel: usize) -> usize {
        channel / self.rx_count()
    }
    /// (horizontal, vertical) position of a channel, in element spacings.
    pub fn position(&self, channel: usize) -> (i32, i32) {
        let (t, r) = (channel / self.rx_count(), channel % self.rx_count());
        (self.tx_azimuth[t] + self.rx_azimuth[r], self.tx_elevation[t] + self.rx_elevation[r])
    }

    fn validate(&self) -> Result<()> {
        if self.tx_azimuth.is_empty() || self.rx_azimuth.is_empty() {
            return Err(Error::params("virtual_array", "needs at least one TX and one RX"));
        }
        if self.tx_elevation.len() != self.tx_azimuth.len() {
            return Err(Error::params(
                "virtual_array.tx_elevation",
                format!("has {} entries, tx_azimuth has {}", self.tx_elevation.len(), self.tx_azimuth.len()),
            ));
        }
        if self.rx_elevation.len() != self.rx_azimuth.len() {
            return Err(Error::params(
                "virtual_array.rx_elevation",
                format!("has {} entries, rx_azimuth has {}", self.rx_elevation.len(), self.rx_azimuth.len()),
            ));
        }
        self.azimuth_only_channels().map(|_| ())
    }

    /// The azimuth-only ULA (RaDelft's `antenna_azimuthonly`): among channels on vertical row
    /// 0, the first (lowest channel id) at each distinct horizontal position, ordered by
    /// position. The positions must form a gap-free run starting at the lowest one; a gap is a
    /// configuration error (the azimuth FFT assumes a filled ULA).
    pub fn azimuth_only_channels(&self) -> Result<Vec<usize>> {
        let mut by_position: std::collections::BTreeMap<i32, usize> = Default::default();
        for v in 0..self.channels() {
            let (h, e) = self.position(v);
            if e == 0 {
                by_position.entry(h).or_insert(v);
            }
        }
        let Some((&first, _)) = by_position.iter().next() else {
            return Err(Error::params("virtual_array", "no virtual channel on elevation row 0"));
        };
        for (k, (&pos, _)) in by_position.iter().enumerate() {
            if pos != first + k as i32 {
                return Err(Error::params(
                    "virtual_array",
                    format!("azimuth row 0 has a gap: position {} is missing", first + k as i32),
                ));
            }
        }
        Ok(by_position.into_values().collect())
    }

    /// Overlapping channel pairs of consecutive TX slots (same horizontal and vertical
    /// position, slot k and k+1), ordered by k then by the RX of slot k. These drive the TDMA
    /// Doppler-hypothesis test; for the RaDelft array this yields the devkit's 32 pairs
    /// (`overlapAntenna_ID_1TX.mat`). Returned as (channel of slot k, channel of slot k+1).
    pub fn overlap_pairs(&self) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for k in 0..self.tx_slots().saturating_sub(1) {
            for ra in 0..self.rx_count() {
                let a = self.channel(k, ra);
                let pa = self.position(a);
                for rb in 0..self.rx_count() {
                    let b = self.channel(k + 1, rb);
                    if self.position(b) == pa {
                        pairs.push((a, b));
                    }
                }
            }
        }
        pairs
    }
}

/// Physical and processing parameters of one FMCW MIMO radar and its chain.
///
/// The ADC model (DESIGN.md §2): a scatterer at range R, radial velocity v (> 0 receding) and
/// azimuth θ gives virtual channel (TX slot s, RX k) at horizontal position p, chirp loop l and
/// sample n the phase 2π·[S·(2R/c)·n/f_s + (2v/λ)·(N_tx·l + s)·T_c − d·p·sin θ].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Sensor name; becomes the geometry name (`"radelft"`, `"compact"`, …).
    pub name: String,
    /// Carrier (centre) frequency f_c, Hz; λ = c / f_c.
    pub carrier_frequency_hz: f64,
    /// Chirp slope S, Hz/s.
    pub chirp_slope_hz_per_s: f64,
    /// ADC sample rate f_s, samples/s.
    pub sample_rate_hz: f64,
    /// ADC samples per chirp.
    pub samples_per_chirp: usize,
    /// Chirp loops per frame (each loop fires every TX slot once).
    pub chirp_loops: usize,
    /// Time between the starts of consecutive chirps (TX slots), s.
    pub chirp_interval_s: f64,
    /// Element spacing d, wavelengths.
    pub element_spacing_wavelengths: f64,
    /// The MIMO virtual array.
    pub virtual_array: VirtualArray,
    /// Range FFT size (zero padded from `samples_per_chirp`).
    pub range_fft_size: usize,
    /// Doppler FFT size (zero padded from `chirp_loops`); all bins are kept.
    pub doppler_fft_size: usize,
    /// Azimuth FFT size (zero padded from the azimuth-only ULA).
    pub azimuth_fft_size: usize,
    /// Range bins kept (FFT bin indices).
    pub range_crop: BinCrop,
    /// Azimuth bins kept (indices after fftshift).
    pub azimuth_crop: BinCrop,
    /// Network padding.
    pub padding: Padding,
    /// Azimuth sectors excluded from supervision and metrics.
    pub excluded_sectors: Vec<AzimuthSector>,
}

impl SensorConfig {
    /// The RaDelft TI MMWCAS cascade (12 TX TDM, 16 RX, 86-element azimuth ULA) and its
    /// devkit chain: 256 samples → 512-point range FFT, bins 10..509 kept; 128 loops →
    /// 128-point Doppler FFT; 256-point azimuth FFT, fftshifted bins 8..247 kept.
    ///
    /// f_s = 12 Msps and S = 35.003 MHz/µs are the calibration capture's (radelft.md §1, §6);
    /// f_c = 2·0.4972·76.8 GHz follows from the stated element spacing d = 0.4972 λ of a
    /// λ/2-at-76.8 GHz array; T_c is solved from the stated velocity bin 0.04607058455831936 m/s.
    pub fn radelft() -> Self {
        let d = 0.4972;
        let carrier = 2.0 * d * 76.8e9;
        let wavelength = SPEED_OF_LIGHT / carrier;
        let velocity_bin = 0.046_070_584_558_319_36;
        let (loops, tx) = (128usize, 12usize);
        SensorConfig {
            name: "radelft".into(),
            carrier_frequency_hz: carrier,
            chirp_slope_hz_per_s: 35.003e12,
            sample_rate_hz: 12.0e6,
            samples_per_chirp: 256,
            chirp_loops: loops,
            chirp_interval_s: wavelength / (2.0 * loops as f64 * tx as f64 * velocity_bin),
            element_spacing_wavelengths: d,
            virtual_array: VirtualArray {
                tx_azimuth: vec![0, 4, 8, 12, 16, 20, 24, 28, 32, 9, 10, 11],
                tx_elevation: vec![0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 4, 6],
                rx_azimuth: vec![0, 1, 2, 3, 11, 12, 13, 14, 46, 47, 48, 49, 50, 51, 52, 53],
                rx_elevation: vec![0; 16],
            },
            range_fft_size: 512,
            doppler_fft_size: 128,
            azimuth_fft_size: 256,
            range_crop: BinCrop { start: 10, len: 500 },
            azimuth_crop: BinCrop { start: 8, len: 240 },
            padding: Padding { range_far: 12, azimuth_each_side: 8 },
            excluded_sectors: vec![AzimuthSector { min_deg: -63.0, max_deg: -37.0 }],
        }
    }

    /// A single-chip-class sensor (3 TX TDM, 4 RX) sized so that learned models train on two
    /// CPU cores: R = 128, D = 32, A = 64 over about ±70° and 1.2–52 m.
    ///
    /// 128 samples at 10 Msps with S = 14.6484375 MHz/µs (B = 187.5 MHz, resolution 0.8 m),
    /// 256-point range FFT (bin 0.4 m), FFT bins 3..130 kept; 32 loops of 3 TX slots at
    /// T_c = 40 µs (Δv ≈ 0.51 m/s, native ambiguity ≈ ±8.2 m/s, so static clutter still folds
    /// at urban speeds); TX at 0, 3, 6 and RX at 0..3 element spacings (d = 0.5 λ) give a
    /// 10-element filled ULA with two overlapping pairs for the TDMA test; 68-point azimuth
    /// FFT, fftshifted bins 2..65 kept (sin θ_i = (32 − i)/34: +70.2° … −65.7°). No network
    /// padding (128 and 64 are divisible by 16). Same excluded sector as RaDelft's rig.
    pub fn compact() -> Self {
        SensorConfig {
            name: "compact".into(),
            carrier_frequency_hz: 76.5e9,
            chirp_slope_hz_per_s: 14.648_437_5e12,
            sample_rate_hz: 10.0e6,
            samples_per_chirp: 128,
            chirp_loops: 32,
            chirp_interval_s: 40e-6,
            element_spacing_wavelengths: 0.5,
            virtual_array: VirtualArray {
                tx_azimuth: vec![0, 3, 6],
                tx_elevation: vec![0, 0, 0],
                rx_azimuth: vec![0, 1, 2, 3],
                rx_elevation: vec![0; 4],
            },
            range_fft_size: 256,
            doppler_fft_size: 32,
            azimuth_fft_size: 68,
            range_crop: BinCrop { start: 3, len: 128 },
            azimuth_crop: BinCrop { start: 2, len: 64 },
            padding: Padding { range_far: 0, azimuth_each_side: 0 },
            excluded_sectors: vec![AzimuthSector { min_deg: -63.0, max_deg: -37.0 }],
        }
    }

    /// Look a shipped sensor up by name (`"radelft"` or `"compact"`).
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "radelft" => Ok(Self::radelft()),
            "compact" => Ok(Self::compact()),
            other => Err(Error::params("sensor", format!("unknown sensor `{other}` (known: radelft, compact)"))),
        }
    }

    /// Wavelength λ = c / f_c, m.
    pub fn wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT / self.carrier_frequency_hz
    }
    /// Number of TX slots.
    pub fn tx_slots(&self) -> usize {
        self.virtual_array.tx_slots()
    }
    /// Number of receivers.
    pub fn rx_count(&self) -> usize {
        self.virtual_array.rx_count()
    }
    /// Number of virtual channels.
    pub fn virtual_channels(&self) -> usize {
        self.virtual_array.channels()
    }
    /// Range of one range-FFT bin, m: c·f_s / (2·S·N_range_fft).
    pub fn range_bin_m(&self) -> f64 {
        SPEED_OF_LIGHT * self.sample_rate_hz / (2.0 * self.chirp_slope_hz_per_s * self.range_fft_size as f64)
    }
    /// Velocity of one Doppler bin, m/s: λ / (2·N_doppler_fft·N_tx·T_c).
    pub fn doppler_bin_mps(&self) -> f64 {
        self.wavelength_m() / (2.0 * self.doppler_fft_size as f64 * self.tx_slots() as f64 * self.chirp_interval_s)
    }
    /// Time of one full frame of chirps (N_loops · N_tx · T_c), s.
    pub fn frame_duration_s(&self) -> f64 {
        self.chirp_loops as f64 * self.tx_slots() as f64 * self.chirp_interval_s
    }

    /// Check the configuration for internal consistency.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("carrier_frequency_hz", self.carrier_frequency_hz),
            ("chirp_slope_hz_per_s", self.chirp_slope_hz_per_s),
            ("sample_rate_hz", self.sample_rate_hz),
            ("chirp_interval_s", self.chirp_interval_s),
            ("element_spacing_wavelengths", self.element_spacing_wavelengths),
        ];
        for (field, v) in positive {
            check::positive(field, v)?;
        }
        let sizes = [
            ("samples_per_chirp", self.samples_per_chirp),
            ("chirp_loops", self.chirp_loops),
            ("range_fft_size", self.range_fft_size),
            ("doppler_fft_size", self.doppler_fft_size),
            ("azimuth_fft_size", self.azimuth_fft_size),
        ];
        for (field, v) in sizes {
            check::int_in_range(field, v, 1, MAX_FFT_SIZE)?;
        }
        if self.range_fft_size < self.samples_per_chirp {
            return Err(Error::params(
                "range_fft_size",
                format!("{} is smaller than samples_per_chirp {}", self.range_fft_size, self.samples_per_chirp),
            ));
        }
        if self.doppler_fft_size < self.chirp_loops {
            return Err(Error::params(
                "doppler_fft_size",
                format!("{} is smaller than chirp_loops {}", self.doppler_fft_size, self.chirp_loops),
            ));
        }
        check::crop("range_crop", self.range_crop.start, self.range_crop.len, self.range_fft_size)?;
        check::crop("azimuth_crop", self.azimuth_crop.start, self.azimuth_crop.len, self.azimuth_fft_size)?;
        let cube = check::checked_product(
            "range_crop.len × doppler_fft_size × azimuth_crop.len",
            &[self.range_crop.len, self.doppler_fft_size, self.azimuth_crop.len],
        )?;
        check::at_most("range_crop.len × doppler_fft_size × azimuth_crop.len", cube, MAX_CELLS, "cube cells")?;
        self.virtual_array.validate()?;
        let adc = check::checked_product(
            "samples_per_chirp × chirp_loops × virtual channels",
            &[self.samples_per_chirp, self.chirp_loops, self.virtual_channels()],
        )?;
        check::at_most("samples_per_chirp × chirp_loops × virtual channels", adc, MAX_CELLS, "ADC samples")?;
        let ula = self.virtual_array.azimuth_only_channels()?.len();
        if ula > self.azimuth_fft_size {
            return Err(Error::params(
                "azimuth_fft_size",
                format!("{} is smaller than the {ula}-element azimuth ULA", self.azimuth_fft_size),
            ));
        }
        let n = self.azimuth_fft_size as f64;
        let half = (self.azimuth_fft_size / 2) as f64;
        for i in [0usize, self.azimuth_crop.len - 1] {
            let s = (half - self.azimuth_crop.start as f64 - i as f64) / (n * self.element_spacing_wavelengths);
            if s.abs() >= 1.0 {
                return Err(Error::params(
                    "azimuth_crop",
                    format!("column {i} has |sin θ| = {s:.4} ≥ 1 (beyond the visible region)"),
                ));
            }
        }
        for (k, s) in self.excluded_sectors.iter().enumerate() {
            check::ordered(&format!("excluded_sectors[{k}]"), s.min_deg, s.max_deg, true)?;
        }
        Ok(())
    }

    /// Derive the polar grid this sensor and chain produce.
    pub fn geometry(&self) -> Result<PolarGeometry> {
        self.validate()?;
        PolarGeometry::from_spec(GeometrySpec {
            name: self.name.clone(),
            range_bins: self.range_crop.len,
            range_bin_m: self.range_bin_m(),
            range_offset_bins: self.range_crop.start,
            doppler_bins: self.doppler_fft_size,
            doppler_bin_mps: self.doppler_bin_mps(),
            azimuth_bins: self.azimuth_crop.len,
            azimuth_fft_size: self.azimuth_fft_size,
            azimuth_offset_bins: self.azimuth_crop.start,
            element_spacing_wavelengths: self.element_spacing_wavelengths,
            padding: self.padding,
            excluded_sectors: self.excluded_sectors.clone(),
        })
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

    /// The RaDelft geometry (R 500, D 128, A 240).
    pub fn radelft() -> Self {
        SensorConfig::radelft().geometry().expect("the shipped radelft sensor config is valid")
    }

    /// The compact synthetic geometry (R 128, D 32, A 64).
    pub fn compact() -> Self {
        SensorConfig::compact().geometry().expect("the shipped compact sensor config is valid")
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
    fn radelft_overlap_pairs_match_devkit() {
        let cfg = SensorConfig::radelft();
        let pairs = cfg.virtual_array.overlap_pairs();
        assert_eq!(pairs.len(), 32);
        // devkit [1b]: channel (k−1)·16 + 12 + r with k·16 + 8 + r, k = 1..8, r = 1..4.
        for k in 1..=8usize {
            for r in 1..=4usize {
                let idx = (k - 1) * 4 + (r - 1);
                assert_eq!(pairs[idx], ((k - 1) * 16 + 12 + r - 1, k * 16 + 8 + r - 1));
            }
        }
        let ula = cfg.virtual_array.azimuth_only_channels().unwrap();
        assert_eq!(ula.len(), 86);
        let devkit_1b = [1usize, 2, 3, 4, 17, 18, 19, 20, 33, 34, 35, 5, 6, 7, 8];
        for (k, &c) in devkit_1b.iter().enumerate() {
            assert_eq!(ula[k], c - 1);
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
    fn unknown_fields_and_huge_sizes_are_refused() {
        let mut json = serde_json::to_value(SensorConfig::compact()).unwrap();
        json["samples_per_chrip"] = 64.into();
        let e = serde_json::from_value::<SensorConfig>(json).unwrap_err().to_string();
        assert!(e.contains("unknown field `samples_per_chrip`"), "{e}");
        let mut json = serde_json::to_value(PolarGeometry::compact()).unwrap();
        assert!(serde_json::from_value::<PolarGeometry>(json.clone()).is_ok());
        json["azimuth_bin"] = 3.into();
        assert!(serde_json::from_value::<PolarGeometry>(json).unwrap_err().to_string().contains("azimuth_bin"));
        // 10^12 azimuth bins: refused with the figure and the limit, nothing allocated.
        let mut spec = PolarGeometry::compact().spec().clone();
        spec.azimuth_bins = 1_000_000_000_000;
        let e = PolarGeometry::from_spec(spec).unwrap_err().to_string();
        assert!(e.contains("geometry.azimuth_bins") && e.contains("1000000000000"), "{e}");
        let mut c = SensorConfig::compact();
        c.azimuth_crop.start = usize::MAX;
        assert!(c.geometry().unwrap_err().to_string().contains("overflows"));
    }

    #[test]
    fn bad_configs_are_typed_errors() {
        let mut c = SensorConfig::radelft();
        c.range_crop.len = 600;
        assert!(matches!(c.geometry(), Err(Error::InvalidParams { .. })));
        let mut c = SensorConfig::radelft();
        c.virtual_array.rx_azimuth[3] = 5;
        assert!(c.validate().is_err());
        let mut c = SensorConfig::compact();
        c.azimuth_fft_size = 4;
        assert!(c.validate().is_err());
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

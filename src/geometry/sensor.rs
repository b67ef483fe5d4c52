//! [`SensorConfig`]: the physical chirp and array parameters of one FMCW MIMO radar and the FFT
//! sizes and crops of its processing chain, the shipped `radelft` and `compact` presets, and
//! the derivation of the [`PolarGeometry`] they produce ([`SensorConfig::geometry`]).
#![allow(
    clippy::indexing_slicing,
    reason = "channel indices are < virtual_channels() (the caller's contract, as for slice indexing); the arrays are validated by `validate`"
)]

use serde::{Deserialize, Serialize};

use super::polar::{AzimuthSector, GeometrySpec, Padding, PolarGeometry};
use super::{MAX_CELLS, MAX_FFT_SIZE};
use crate::check;
use crate::error::{Error, Result};

/// Speed of light used by the chain, m/s. The RaDelft devkit uses 3e8 (module_param.m), and
/// its range cell 0.100438 m follows from it.
pub const SPEED_OF_LIGHT: f64 = 3.0e8;

/// A contiguous run of FFT bins kept by a crop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinCrop {
    /// First kept bin (0-based; for the azimuth crop, in the fftshifted order).
    pub start: usize,
    /// Number of kept bins.
    pub len: usize,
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

/// The geometries of the shipped sensor presets.
impl PolarGeometry {
    /// The RaDelft geometry (R 500, D 128, A 240).
    #[allow(clippy::expect_used, reason = "a constant preset, validated by the unit tests of this module")]
    pub fn radelft() -> Self {
        SensorConfig::radelft().geometry().expect("the shipped radelft sensor config is valid")
    }

    /// The compact synthetic geometry (R 128, D 32, A 64).
    #[allow(clippy::expect_used, reason = "a constant preset, validated by the unit tests of this module")]
    pub fn compact() -> Self {
        SensorConfig::compact().geometry().expect("the shipped compact sensor config is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}

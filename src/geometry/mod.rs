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
//!
//! Two files, one job each: `sensor.rs` holds the radar and its chain ([`SensorConfig`]:
//! chirp, virtual array, FFT sizes and crops, with the `radelft` and `compact` presets) and
//! derives the grid; `polar.rs` holds the grid itself ([`PolarGeometry`]: bin centres, O(1)
//! nearest-bin look-ups, padding, excluded sectors), which depends on no sensor type.

mod polar;
mod sensor;

pub use polar::{AzimuthSector, GeometrySpec, Padding, PolarGeometry};
pub use sensor::{BinCrop, SensorConfig, VirtualArray, SPEED_OF_LIGHT};

/// Largest FFT size and largest bin count per axis a configuration may ask for (2^16): far above
/// any automotive radar (RaDelft's largest FFT is 512), far below what would exhaust memory.
pub const MAX_FFT_SIZE: usize = 1 << 16;

/// Largest number of cube cells (R·D·A) or ADC samples per frame a configuration may imply
/// (2^28, 1 GiB of f32): refuses configurations that would need unbounded memory or work.
pub const MAX_CELLS: usize = 1 << 28;

//! Raw ADC frames.

use ndarray::Array3;
use num_complex::Complex32;

use crate::error::{Error, Result};
use crate::geometry::SensorConfig;

/// One frame of complex baseband ADC samples, shape (samples, chirp loops, virtual channels),
/// with virtual channel `v = rx_count · tx_slot + rx` (both 0-based, TX in transmission order,
/// RX in array order) — the RaDelft devkit's order after calibration (`radelft.md` §1).
#[derive(Clone, Debug, PartialEq)]
pub struct AdcFrame {
    /// The samples, (samples, loops, channels).
    pub data: Array3<Complex32>,
}

impl AdcFrame {
    /// A zero frame sized for a sensor.
    pub fn zeros(sensor: &SensorConfig) -> Self {
        AdcFrame { data: Array3::zeros((sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels())) }
    }
    /// Wrap samples, checking shape and finiteness against a sensor config.
    pub fn new(data: Array3<Complex32>, sensor: &SensorConfig) -> Result<Self> {
        let f = AdcFrame { data };
        f.check(sensor)?;
        Ok(f)
    }
    /// (samples, loops, channels).
    pub fn dim(&self) -> (usize, usize, usize) {
        self.data.dim()
    }
    /// Error unless the frame's shape (samples, loops, channels) fits the sensor; the message
    /// names the axis that is wrong.
    pub fn check_shape(&self, sensor: &SensorConfig) -> Result<()> {
        let expected = (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels());
        if self.dim() != expected {
            let (s, l, c) = self.dim();
            let field = if s != expected.0 {
                "sample count"
            } else if l != expected.1 {
                "chirp-loop count"
            } else {
                "virtual-channel count"
            };
            return Err(Error::shape(
                format!("ADC frame for sensor `{}` ({field})", sensor.name),
                format!("{expected:?} (samples, loops, channels)"),
                format!("({s}, {l}, {c})"),
            ));
        }
        Ok(())
    }
    /// Error unless the frame's shape fits the sensor and every sample is finite.
    pub fn check(&self, sensor: &SensorConfig) -> Result<()> {
        self.check_shape(sensor)?;
        if let Some(((s, l, c), v)) = self.data.indexed_iter().find(|(_, v)| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(Error::NonFinite {
                what: "ADC sample".into(),
                location: format!("(sample {s}, loop {l}, channel {c})"),
                value: if v.re.is_finite() { v.im as f64 } else { v.re as f64 },
            });
        }
        Ok(())
    }
}

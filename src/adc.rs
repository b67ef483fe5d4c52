//! Raw ADC frames.

use ndarray::Array3;
use num_complex::Complex32;

use crate::error::{Error, Result};
use crate::geometry::SensorConfig;

/// Largest |re| or |im| of an ADC sample a frontend accepts: 1e9. A 16-bit ADC gives at most
/// 32 768 counts and a 24-bit one 8.4 M, so anything larger is corrupt data; the bound keeps the
/// chain's output finite, since its FFTs (gain ≤ the product of the FFT sizes, 1.7e7 for RaDelft's
/// 512 × 128 × 256 with windows ≤ 1) and the magnitude's square stay ~10^6 below f32's 3.4e38.
pub const MAX_ADC_SAMPLE: f32 = 1.0e9;

/// Whether `x` is a sample a frontend accepts: both parts finite and at most [`MAX_ADC_SAMPLE`]
/// in absolute value (a NaN fails the comparison).
#[inline(always)]
pub fn sample_in_range(x: Complex32) -> bool {
    (x.re.abs() <= MAX_ADC_SAMPLE) & (x.im.abs() <= MAX_ADC_SAMPLE)
}

/// The typed error for a sample that fails [`sample_in_range`] at (sample, loop, channel).
pub fn sample_error(x: Complex32, (s, l, c): (usize, usize, usize)) -> Error {
    let location = format!("(sample {s}, loop {l}, channel {c})");
    if !(x.re.is_finite() && x.im.is_finite()) {
        Error::NonFinite {
            what: "ADC sample".into(),
            location,
            value: if x.re.is_finite() { x.im as f64 } else { x.re as f64 },
        }
    } else {
        Error::InvalidValue {
            what: "ADC sample".into(),
            location,
            value: if x.re.abs() > MAX_ADC_SAMPLE { x.re as f64 } else { x.im as f64 },
            requirement: format!("|re| and |im| must be ≤ {MAX_ADC_SAMPLE:e} (MAX_ADC_SAMPLE)"),
        }
    }
}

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
    /// Error unless the frame's shape fits the sensor and every sample is finite and within
    /// [`MAX_ADC_SAMPLE`] ([`Error::NonFinite`] or [`Error::InvalidValue`] naming the sample).
    pub fn check(&self, sensor: &SensorConfig) -> Result<()> {
        self.check_shape(sensor)?;
        if let Some((at, v)) = self.data.indexed_iter().find(|(_, v)| !sample_in_range(**v)) {
            return Err(sample_error(*v, at));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_beyond_the_bound_are_refused_naming_the_sample() {
        let sensor = SensorConfig::compact();
        let mut f = AdcFrame::zeros(&sensor);
        f.data[(3, 1, 2)] = Complex32::new(MAX_ADC_SAMPLE, -MAX_ADC_SAMPLE);
        f.check(&sensor).unwrap();
        f.data[(5, 0, 7)] = Complex32::new(0.0, -2.0 * MAX_ADC_SAMPLE);
        let e = f.check(&sensor).unwrap_err();
        assert!(matches!(e, Error::InvalidValue { .. }), "{e}");
        assert!(
            e.to_string().contains("(sample 5, loop 0, channel 7)") && e.to_string().contains("MAX_ADC_SAMPLE"),
            "{e}"
        );
        f.data[(0, 0, 0)] = Complex32::new(f32::NAN, 0.0);
        let e = f.check(&sensor).unwrap_err();
        assert!(matches!(e, Error::NonFinite { .. }) && e.to_string().contains("(sample 0, loop 0, channel 0)"), "{e}");
        assert!(!sample_in_range(Complex32::new(f32::INFINITY, 0.0)));
        assert!(!sample_in_range(Complex32::new(0.0, f32::NAN)));
    }
}

//! [`RadarFrontend`]: ADC frame → range–Doppler–azimuth cube.

use crate::adc::AdcFrame;
use crate::cube::RdaCube;
use crate::error::Result;
use crate::geometry::PolarGeometry;

/// Turns an ADC frame into an [`RdaCube`] on one [`PolarGeometry`].
///
/// Plans (FFT plans, windows) are built once at construction; [`process`](Self::process)
/// writes into a caller-owned cube and does not allocate per frame.
pub trait RadarFrontend: Send {
    /// The geometry of the cubes produced.
    fn geometry(&self) -> &PolarGeometry;
    /// Process one frame into `out` (which must have the geometry's shape).
    fn process(&mut self, adc: &AdcFrame, out: &mut RdaCube) -> Result<()>;
}

impl<T: RadarFrontend + ?Sized> RadarFrontend for Box<T> {
    fn geometry(&self) -> &PolarGeometry {
        (**self).geometry()
    }
    fn process(&mut self, adc: &AdcFrame, out: &mut RdaCube) -> Result<()> {
        (**self).process(adc, out)
    }
}

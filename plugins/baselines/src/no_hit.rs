//! `always-no-hit`: every column no-hit, i.e. the whole column free (eq. 3.36). No radar.

use radar_ogm::render::polar::render_hard_into;
use radar_ogm::{Estimate, EstimatorInput, FirstReturn, OccupancyEstimator, PolarGeometry};

/// Registry name.
pub const ALWAYS_NO_HIT: &str = "always-no-hit";

/// Every column no-hit (index R) on `geometry`.
pub fn always_no_hit(geometry: &PolarGeometry) -> FirstReturn {
    FirstReturn::all_no_hit(geometry.azimuth_bins(), geometry.range_bins())
}

/// The `always-no-hit` estimator: ignores its input (the cube is still checked against the
/// geometry, like any estimator's).
#[derive(Clone, Debug)]
pub struct AlwaysNoHit {
    geometry: PolarGeometry,
    first_return: FirstReturn,
}

impl AlwaysNoHit {
    /// For `geometry`.
    pub fn new(geometry: &PolarGeometry) -> Self {
        AlwaysNoHit { geometry: geometry.clone(), first_return: always_no_hit(geometry) }
    }
}

/// Write a constant first return and its hard rendering into `out`.
pub(crate) fn constant_estimate(
    geometry: &PolarGeometry,
    input: &EstimatorInput<'_>,
    first_return: &FirstReturn,
    out: &mut Estimate,
) -> radar_ogm::Result<()> {
    input.cube.check_geometry(geometry)?;
    out.prepare(geometry);
    out.first_return.clone_from(first_return);
    render_hard_into(&out.first_return, &mut out.grid)?;
    out.distribution = None;
    out.log_odds = None;
    Ok(())
}

impl OccupancyEstimator for AlwaysNoHit {
    fn name(&self) -> &str {
        ALWAYS_NO_HIT
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        constant_estimate(&self.geometry, input, &self.first_return, out)
    }
    fn reset(&mut self) {}
}

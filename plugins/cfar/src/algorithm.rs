//! [`CfarIsm`]: the odometry-compensated multi-frame inverse sensor model (thesis §3.2.2) as an
//! [`OccupancyEstimator`].

use nalgebra::Isometry3;
use ndarray::Array2;
use radar_ogm::accumulate::LogOddsAccumulator;
use radar_ogm::convert::{log_odds_to_states_into, nearest_occupied_into};
use radar_ogm::render::{render_hard_into_with, NoHit};
use radar_ogm::{CellState, Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, ThreeStateGrid};

use crate::error::CfarIsmError;
use crate::ism::InverseSensorModel;
use crate::oscfar::TwoStageDetector;
use crate::params::{CfarIsmParams, GridOutput, NoHitRendering};

/// Registry name.
pub const NAME: &str = "cfar-ism";

/// Two-stage OS-CFAR → per-frame ISM → K-frame odometry-compensated log-odds accumulation →
/// three states → first return.
///
/// Per frame ([`OccupancyEstimator::estimate_into`]; after the first frame into a reused
/// [`Estimate`] it allocates nothing — the plans, the K-frame ring buffer and the scratch grids
/// are built once):
/// 1. 2-D OS-CFAR on the Doppler-integrated power map; 1-D OS-CFAR along each candidate's
///    Doppler spectrum; per column the nearest confirmed detection is the first hit.
/// 2. ISM evidence (log-odds) in the current radar frame.
/// 3. Push it with the radar pose (world ← radar, [`EstimatorInput::radar_pose`]) into a
///    [`LogOddsAccumulator`] of the last K frames; warp all into the current frame, sum, clamp.
/// 4. Threshold into free / occupied / unknown; the nearest occupied cell per column is the first
///    return (none → no-hit); the grid is the rendered first return (the core's hard renderer,
///    [`render_hard_into_with`], no-hit columns unknown by default, the thesis' configuration)
///    or the thresholded states. The accumulated log-odds are written into the estimate's
///    `log_odds` buffer; there is no distribution.
///
/// History is reset, with a `log::warn!`, when the time step exceeds `max_gap_s`, when time does
/// not increase, or when the pose is missing (a frame without a pose is estimated on its own and
/// not combined with posed frames before or after it) — warping without valid motion would
/// smear evidence.
pub struct CfarIsm {
    params: CfarIsmParams,
    geometry: PolarGeometry,
    detector: TwoStageDetector,
    ism: InverseSensorModel,
    accumulator: LogOddsAccumulator,
    first_hits: Vec<usize>,
    evidence: Array2<f32>,
    /// Thresholded states, scratch for [`GridOutput::FirstReturn`].
    states: ThreeStateGrid,
    /// Whether the stored history came from frames without a pose.
    poseless_history: bool,
}

impl std::fmt::Debug for CfarIsm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CfarIsm")
            .field("geometry", &self.geometry.name())
            .field("params", &self.params)
            .field("frames_stored", &self.accumulator.len())
            .finish()
    }
}

impl CfarIsm {
    /// Validate the parameters and build the plans for `geometry`.
    pub fn new(params: CfarIsmParams, geometry: &PolarGeometry) -> Result<Self, CfarIsmError> {
        params.validate()?;
        let detector = TwoStageDetector::new(params.cfar2d, params.doppler, params.integration)?;
        let (r, d, a) = geometry.cube_shape();
        // Check the windows against the geometry once, here, rather than on the first frame.
        detector.doppler().check_len(d)?;
        let p = params.cfar2d;
        let edge_ok = |n: usize, h: usize| match p.edge {
            crate::params::EdgeMode::Symmetric => h <= n,
            crate::params::EdgeMode::Circular => 2 * h < n,
        };
        if !edge_ok(r, p.half_range()) || !edge_ok(a, p.half_azimuth()) {
            return Err(CfarIsmError::params(
                "cfar2d.train_*",
                format!("window half-sizes {}×{} do not fit the {r}×{a} grid", p.half_range(), p.half_azimuth()),
            ));
        }
        Ok(CfarIsm {
            ism: InverseSensorModel::new(params.ism)?,
            accumulator: LogOddsAccumulator::new(geometry, params.frames, params.bounds)?,
            params,
            geometry: geometry.clone(),
            detector,
            first_hits: vec![r; a],
            evidence: Array2::zeros((r, a)),
            states: ThreeStateGrid::filled(r, a, CellState::Unknown),
            poseless_history: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CfarIsmParams {
        &self.params
    }
    /// Number of frames in the history (≤ K).
    pub fn frames_stored(&self) -> usize {
        self.accumulator.len()
    }
    /// The first hits (range bin per column, R = none) of the last frame.
    pub fn last_first_hits(&self) -> &[usize] {
        &self.first_hits
    }
    /// The per-frame ISM evidence (log-odds, (R, A)) of the last frame.
    pub fn last_evidence(&self) -> &Array2<f32> {
        &self.evidence
    }

    fn drop_history(&mut self, why: std::fmt::Arguments<'_>) {
        if !self.accumulator.is_empty() {
            log::warn!("cfar-ism: resetting history of {} frame(s): {why}", self.accumulator.len());
        }
        self.accumulator.reset();
    }

    fn step(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<(), CfarIsmError> {
        input.cube.check_geometry(&self.geometry)?;
        let t = input.timestamp;
        if !t.is_finite() {
            return Err(radar_ogm::Error::NonFinite {
                what: "estimator input timestamp".into(),
                location: "cfar-ism".into(),
                value: t,
            }
            .into());
        }
        let pose = match input.radar_pose() {
            Some(p) => {
                if self.poseless_history {
                    self.drop_history(format_args!("frame at {t} s has a pose, the history has none"));
                    self.poseless_history = false;
                }
                p
            }
            None => {
                self.drop_history(format_args!("no pose at {t} s"));
                self.poseless_history = true;
                Isometry3::identity()
            }
        };
        if let Some(previous) = self.accumulator.latest_timestamp() {
            if t <= previous {
                self.drop_history(format_args!("time went back from {previous} s to {t} s"));
            } else if t - previous > self.params.max_gap_s {
                let max_gap = self.params.max_gap_s;
                self.drop_history(format_args!("gap of {:.3} s exceeds max_gap_s = {max_gap} s", t - previous));
            }
        }
        self.detector.first_hits_into(input.cube.view(), &mut self.first_hits)?;
        self.ism.evidence_into(&self.first_hits, self.evidence.view_mut())?;
        self.accumulator.push(self.evidence.view(), &pose, t)?;
        // Everything below writes into `out`'s own buffers (reused when their shape fits).
        let (r, a) = self.geometry.grid_shape();
        out.prepare(&self.geometry);
        out.distribution = None;
        self.accumulator.accumulate_into(out.log_odds_buffer(r, a).view_mut())?;
        // Field borrows (not a method call), so the grid and first return stay writable.
        let accumulated = match out.log_odds.as_ref() {
            Some(l) => l.view(),
            None => {
                return Err(radar_ogm::Error::shape("cfar-ism log-odds buffer", format!("({r}, {a})"), "none").into())
            }
        };
        match self.params.grid {
            GridOutput::Thresholded => {
                log_odds_to_states_into(accumulated, &self.params.thresholds, &mut out.grid)?;
                nearest_occupied_into(&out.grid, &mut out.first_return);
            }
            GridOutput::FirstReturn => {
                log_odds_to_states_into(accumulated, &self.params.thresholds, &mut self.states)?;
                nearest_occupied_into(&self.states, &mut out.first_return);
                render_hard_into_with(&out.first_return, no_hit_state(self.params.no_hit), &mut out.grid)?;
            }
        }
        Ok(())
    }
}

/// The core renderer's no-hit choice for the plugin's parameter.
fn no_hit_state(no_hit: NoHitRendering) -> NoHit {
    match no_hit {
        NoHitRendering::Unknown => NoHit::Unknown,
        NoHitRendering::Free => NoHit::Free,
    }
}

impl OccupancyEstimator for CfarIsm {
    fn name(&self) -> &str {
        NAME
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        self.step(input, out).map_err(Into::into)
    }
    fn reset(&mut self) {
        self.accumulator.reset();
        self.poseless_history = false;
    }
}

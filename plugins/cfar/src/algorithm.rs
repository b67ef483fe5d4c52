//! [`CfarIsm`]: the odometry-compensated multi-frame inverse sensor model (thesis §3.2.2) as an
//! [`OccupancyEstimator`].

use nalgebra::Isometry3;
use ndarray::Array2;
use radar_ogm::accumulate::LogOddsAccumulator;
use radar_ogm::convert::{log_odds_to_states, nearest_occupied};
use radar_ogm::{CellState, Estimate, EstimatorInput, FirstReturn, OccupancyEstimator, PolarGeometry, ThreeStateGrid};

use crate::error::CfarIsmError;
use crate::ism::InverseSensorModel;
use crate::oscfar::TwoStageDetector;
use crate::params::{CfarIsmParams, GridOutput, NoHitRendering};

/// Registry name.
pub const NAME: &str = "cfar-ism";

/// Two-stage OS-CFAR → per-frame ISM → K-frame odometry-compensated log-odds accumulation →
/// three states → first return.
///
/// Per frame ([`OccupancyEstimator::estimate`]):
/// 1. 2-D OS-CFAR on the Doppler-integrated power map; 1-D OS-CFAR along each candidate's
///    Doppler spectrum; per column the nearest confirmed detection is the first hit.
/// 2. ISM evidence (log-odds) in the current radar frame.
/// 3. Push it with the radar pose (world ← radar, [`EstimatorInput::radar_pose`]) into a
///    [`LogOddsAccumulator`] of the last K frames; warp all into the current frame, sum, clamp.
/// 4. Threshold into free / occupied / unknown; the nearest occupied cell per column is the first
///    return (none → no-hit); the grid is the rendered first return (no-hit columns unknown by
///    default, the thesis' configuration) or the thresholded states.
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
    accumulated: Array2<f32>,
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
            accumulated: Array2::zeros((r, a)),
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

    fn step(&mut self, input: &EstimatorInput<'_>) -> Result<Estimate, CfarIsmError> {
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
        self.accumulator.accumulate_into(self.accumulated.view_mut())?;
        let states = log_odds_to_states(&self.accumulated, &self.params.thresholds)?;
        let first_return = nearest_occupied(&states);
        let grid = match self.params.grid {
            GridOutput::Thresholded => states,
            GridOutput::FirstReturn => render_first_return(&first_return, self.params.no_hit),
        };
        Ok(Estimate { first_return, grid, distribution: None, log_odds: Some(self.accumulated.clone()) })
    }
}

/// Hard render of a first return: free before, occupied at, unknown behind; a no-hit column is
/// all `no_hit`.
pub fn render_first_return(first_return: &FirstReturn, no_hit: NoHitRendering) -> ThreeStateGrid {
    let (r, a) = (first_return.range_bins(), first_return.azimuth_bins());
    let no_hit_state = match no_hit {
        NoHitRendering::Unknown => CellState::Unknown,
        NoHitRendering::Free => CellState::Free,
    };
    let bins = first_return.bins();
    ThreeStateGrid {
        cells: Array2::from_shape_fn((r, a), |(row, col)| {
            let hit = bins[col];
            if hit >= r {
                no_hit_state
            } else if row < hit {
                CellState::Free
            } else if row == hit {
                CellState::Occupied
            } else {
                CellState::Unknown
            }
        }),
    }
}

impl OccupancyEstimator for CfarIsm {
    fn name(&self) -> &str {
        NAME
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate(&mut self, input: &EstimatorInput<'_>) -> radar_ogm::Result<Estimate> {
        self.step(input).map_err(Into::into)
    }
    fn reset(&mut self) {
        self.accumulator.reset();
        self.poseless_history = false;
    }
}

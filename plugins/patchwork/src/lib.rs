//! # radar-ogm-patchwork
//!
//! A port of **Patchwork++** ground segmentation (Lee, Lim, Myung, IROS 2022), behaving as
//! the PyPI `pypatchworkpp` 1.4.1 build does.
//!
//! Stages of one sweep (see `reference/patchworkpp.md`):
//! 1. [RNR](rnr): reflected-noise removal (needs intensity).
//! 2. [CZM](czm): points binned into 504 polar patches over 4 zones; points outside
//!    min_range < r ≤ max_range are non-ground.
//! 3. Per patch in zone → ring → sector order: sort by z; R-VPF (zone 0: peel off vertical
//!    planes reaching below the ground); R-GPF ([plane]: seed selection by lowest point
//!    representative, PCA plane, three one-sided inlier refinements); GLE (uprightness,
//!    elevation, flatness, heading).
//! 4. End of each ring: TGR decides the undecided candidates from the ring's flatness
//!    statistics.
//! 5. End of the sweep: A-GLE adapts the thresholds and the sensor height ([adaptive]).
//!
//! Where 1.4.1 differs from the older C++ snapshot we follow 1.4.1: the ring flatness list is
//! cleared after every ring, the plane fit accumulates moments in double and solves a
//! symmetric eigenproblem, and azimuth maps to [0, 2π) with r = hypot(x, y).
//!
//! [`Patchwork`] implements the core's [`GroundSegmenter`], so a
//! [`Labeler`](radar_ogm::labels::Labeler) can take it; [`PatchworkParams`] are its serde
//! parameters (upstream defaults), [`PatchworkError`] its error (wrapping
//! [`radar_ogm::Error`]) and [`NAME`] its label.
//!
//! ```
//! use radar_ogm_patchwork::{Patchwork, PatchworkMode, PatchworkParams};
//! // A flat road 1.7 m below the sensor, ring by ring (x forward, y left, z up, intensity).
//! let sweep: Vec<[f32; 4]> = (0..100)
//!     .flat_map(|r| (0..360).map(move |a| (3.0 + 0.3 * r as f32, (a as f32).to_radians())))
//!     .map(|(r, a)| [r * a.cos(), r * a.sin(), -1.7, 0.5])
//!     .collect();
//! let mut pw = Patchwork::new(PatchworkParams::with_sensor_height(1.7), PatchworkMode::PerSweep)?;
//! let mut is_ground = Vec::new();
//! pw.segment_into(&sweep, true, &mut is_ground)?;
//! assert!(is_ground.iter().filter(|&&g| g).count() > 35_000);
//! # Ok::<(), radar_ogm_patchwork::PatchworkError>(())
//! ```
//!
//! [`Patchwork`] implements [`GroundSegmenter`]. In [`PatchworkMode::PerSweep`] every call
//! starts from the initial parameters (a fresh segmenter per sweep); in
//! [`PatchworkMode::Sequential`] the A-GLE state carries across calls, as the upstream object
//! does when fed a sequence.

#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod adaptive;
pub mod czm;
pub mod error;
pub mod params;
pub mod plane;
pub mod rnr;

use serde::Deserialize;

pub use adaptive::AdaptiveState;
pub use czm::ConcentricZoneModel;
pub use error::PatchworkError;
pub use params::PatchworkParams;
pub use plane::{PatchPoint, PlaneFit};
/// Whether the adaptive state carries over between sweeps (the core's
/// [`SegmenterMode`](radar_ogm::ground::SegmenterMode), the `patchwork_mode` of the label
/// parameters).
pub use radar_ogm::ground::SegmenterMode as PatchworkMode;

use adaptive::RevertCandidate;
use plane::{fit_plane, seed_prefix, Moments};
use radar_ogm::error::Error;
use radar_ogm::ground::{GroundLabels, GroundSegmenter};
use radar_ogm::labels::LabelParams;
use radar_ogm::pointcloud::PointCloud;

/// The plugin's label (its name in parameter paths and errors).
pub const NAME: &str = "patchwork";

/// Results of this crate.
pub type Result<T> = std::result::Result<T, PatchworkError>;

const NOT_BINNED: u32 = u32::MAX;

/// Per-sweep diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PatchworkReport {
    /// Points removed as reflected noise.
    pub reflected_noise: usize,
    /// Points outside the zone model's range.
    pub out_of_range: usize,
    /// Ground points.
    pub ground: usize,
    /// Centres (mean of the final fit, LiDAR frame, m) of every fitted patch, processing order.
    pub centres: Vec<[f32; 3]>,
    /// Unit normals of the same patches.
    pub normals: Vec<[f32; 3]>,
    /// Sensor-height estimate after the sweep, m.
    pub sensor_height: f64,
}

/// Patchwork++ ground segmenter. Plans (zone model) and buffers are built once; a sweep
/// allocates nothing once the buffers have grown to the sweep size.
#[derive(Clone, Debug)]
pub struct Patchwork {
    params: PatchworkParams,
    mode: PatchworkMode,
    czm: ConcentricZoneModel,
    state: AdaptiveState,
    /// The last plane fit; upstream keeps it in members, so an empty fit reuses it.
    fit: PlaneFit,
    patch_of: Vec<u32>,
    patch_starts: Vec<usize>,
    binned: Vec<PatchPoint>,
    work: Vec<PatchPoint>,
    ground_buf: Vec<u32>,
    cursor: Vec<usize>,
    candidate_points: Vec<u32>,
    candidates: Vec<RevertCandidate>,
    ring_flatness: Vec<f64>,
    report: PatchworkReport,
}

#[allow(
    clippy::indexing_slicing,
    reason = "bin, patch and point indices come from the segmenter's own tables, allocated for the validated \
              zone model and for the cloud being segmented (the mask is resized to it first)"
)]
impl Patchwork {
    /// Build a segmenter; the parameters are validated here.
    pub fn new(params: PatchworkParams, mode: PatchworkMode) -> Result<Self> {
        params.validate()?;
        let czm = ConcentricZoneModel::new(&params);
        let state = AdaptiveState::new(&params);
        Ok(Patchwork {
            czm,
            state,
            mode,
            fit: PlaneFit::default(),
            patch_of: Vec::new(),
            patch_starts: Vec::new(),
            binned: Vec::new(),
            work: Vec::new(),
            ground_buf: Vec::new(),
            cursor: Vec::new(),
            candidate_points: Vec::new(),
            candidates: Vec::new(),
            ring_flatness: Vec::new(),
            report: PatchworkReport::default(),
            params,
        })
    }

    /// Default parameters, per-sweep mode.
    pub fn with_defaults() -> Self {
        match Self::new(PatchworkParams::default(), PatchworkMode::PerSweep) {
            Ok(p) => p,
            // The defaults are checked by a unit test; this arm is unreachable.
            Err(e) => unreachable!("default Patchwork++ parameters are invalid: {e}"),
        }
    }

    /// Build the segmenter a label pipeline asks for: the `patchwork` section of
    /// [`LabelParams`] (any subset of [`PatchworkParams`]' fields, JSON; `{}` or `null` = the
    /// defaults) in the mode `patchwork_mode`. An unknown or mistyped field is
    /// [`PatchworkError::InvalidParams`] naming `labels.patchwork`.
    pub fn from_label_params(labels: &LabelParams) -> Result<Self> {
        let params = params_from_json(&labels.patchwork)?;
        Self::new(params, labels.patchwork_mode)
    }

    /// The parameters.
    pub fn params(&self) -> &PatchworkParams {
        &self.params
    }

    /// The mode.
    pub fn mode(&self) -> PatchworkMode {
        self.mode
    }

    /// The adaptive state (thresholds, sensor-height estimate, histories).
    pub fn adaptive_state(&self) -> &AdaptiveState {
        &self.state
    }

    /// Diagnostics of the last sweep.
    pub fn report(&self) -> &PatchworkReport {
        &self.report
    }

    /// Segment a sweep (LiDAR frame, x forward, y left, z up, m; sensor at the origin) into a
    /// per-point ground mask in input order, written into `mask` (resized to the sweep).
    ///
    /// `has_intensity = false` skips RNR (as upstream does for N×3 input). Non-finite
    /// coordinates (or intensity, when used) are an error naming the first offending point.
    pub fn segment_into(&mut self, points: &[[f32; 4]], has_intensity: bool, mask: &mut Vec<bool>) -> Result<()> {
        let fields = if has_intensity { 4 } else { 3 };
        if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !p.iter().take(fields).all(|v| v.is_finite())) {
            let value = p.iter().take(fields).copied().find(|v| !v.is_finite()).unwrap_or(f32::NAN);
            return Err(Error::NonFinite {
                what: "LiDAR point given to Patchwork++".into(),
                location: format!("point {i}"),
                value: value as f64,
            }
            .into());
        }
        if points.len() >= NOT_BINNED as usize {
            return Err(Error::shape("LiDAR sweep", format!("fewer than {NOT_BINNED} points"), points.len()).into());
        }
        if self.mode == PatchworkMode::PerSweep {
            self.reset();
        }
        mask.clear();
        mask.resize(points.len(), false);
        self.report.centres.clear();
        self.report.normals.clear();
        self.report.reflected_noise = 0;
        self.report.out_of_range = 0;
        self.bin(points, has_intensity);
        self.process_patches(mask);
        self.state.update(&self.params);
        self.report.sensor_height = self.state.sensor_height;
        self.report.ground = mask.iter().filter(|&&g| g).count();
        Ok(())
    }

    /// RNR and the zone model: fill `binned` with the in-range points grouped by patch id
    /// (input order within a patch) and `patch_starts` with the group boundaries.
    fn bin(&mut self, points: &[[f32; 4]], has_intensity: bool) {
        let patches = self.czm.patch_count();
        self.patch_of.clear();
        self.patch_of.reserve(points.len());
        self.patch_starts.clear();
        self.patch_starts.resize(patches + 1, 0);
        let rnr = self.params.enable_rnr && has_intensity;
        let (h, ang, inten) = (self.state.sensor_height, self.params.rnr_ver_angle_thr, self.params.rnr_intensity_thr);
        for p in points {
            if rnr && rnr::is_reflected_noise(p, h, ang, inten) {
                self.report.reflected_noise += 1;
                self.patch_of.push(NOT_BINNED);
                continue;
            }
            match self.czm.locate(p[0], p[1]) {
                Some(idx) => {
                    let id = self.czm.patch_id(idx);
                    self.patch_starts[id + 1] += 1;
                    self.patch_of.push(id as u32);
                }
                None => {
                    self.report.out_of_range += 1;
                    self.patch_of.push(NOT_BINNED);
                }
            }
        }
        for k in 0..patches {
            self.patch_starts[k + 1] += self.patch_starts[k];
        }
        let total = self.patch_starts[patches];
        self.binned.clear();
        self.binned.resize(total, PatchPoint { x: 0.0, y: 0.0, z: 0.0, index: 0 });
        // Counting sort (stable: input order within a patch, as upstream appends).
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.patch_starts[..patches]);
        for (i, (p, &id)) in points.iter().zip(&self.patch_of).enumerate() {
            if id != NOT_BINNED {
                let slot = &mut self.cursor[id as usize];
                self.binned[*slot] = PatchPoint { x: p[0], y: p[1], z: p[2], index: i as u32 };
                *slot += 1;
            }
        }
    }

    fn process_patches(&mut self, mask: &mut [bool]) {
        let num_min_pts = self.params.num_min_pts;
        let mut binned = std::mem::take(&mut self.binned);
        self.candidates.clear();
        self.candidate_points.clear();
        self.ring_flatness.clear();
        for zone in 0..4 {
            for ring in 0..self.czm.rings(zone) {
                let k = self.czm.concentric_ring(zone, ring);
                for sector in 0..self.czm.sectors(zone) {
                    let id = self.czm.patch_id(czm::PatchIndex { zone, ring, sector });
                    let patch = &mut binned[self.patch_starts[id]..self.patch_starts[id + 1]];
                    if patch.len() < num_min_pts {
                        continue; // non-ground, not fitted
                    }
                    patch.sort_unstable_by_key(|q| z_key(q.z));
                    self.fit_patch(zone, patch);
                    self.judge_patch(k, mask);
                }
                self.end_of_ring(k, mask);
            }
        }
        self.binned = binned;
    }

    /// R-VPF and R-GPF on one z-sorted patch: leaves the final fit in `self.fit` and the
    /// patch's ground part (input indices) in `self.ground_buf`.
    fn fit_patch(&mut self, zone: usize, patch: &[PatchPoint]) {
        let p = &self.params;
        let skip = (zone == 0).then_some(p.adaptive_seed_selection_margin * self.state.sensor_height);
        self.work.clear();
        self.work.extend_from_slice(patch);
        // R-VPF. Outside zone 0 its single fit is overwritten by R-GPF's first fit and nothing
        // is removed, so it is skipped there (same result).
        if p.enable_rvpf && zone == 0 {
            for _ in 0..p.num_iter {
                let n_seeds = seed_prefix(&self.work, skip, p.num_lpr, p.th_seeds_v);
                if let Some(f) = fit_plane(&Moments::of(&self.work[..n_seeds])) {
                    self.fit = f;
                }
                if (self.fit.normal[2] as f64) < p.uprightness_thr {
                    let (fit, th) = (self.fit, p.th_dist_v as f32);
                    // Points on the vertical plane go to non-ground (the default label).
                    self.work.retain(|q| fit.signed_distance(q).abs() >= th);
                } else {
                    break;
                }
            }
        }
        // R-GPF.
        let n_seeds = seed_prefix(&self.work, skip, p.num_lpr, p.th_seeds);
        if let Some(f) = fit_plane(&Moments::of(&self.work[..n_seeds])) {
            self.fit = f;
        }
        self.ground_buf.clear();
        for i in 0..p.num_iter {
            let fit = self.fit;
            let mut m = Moments::default();
            let last = i + 1 == p.num_iter;
            for q in &self.work {
                if fit.is_inlier(q, p.th_dist) {
                    m.add(q);
                    if last {
                        self.ground_buf.push(q.index);
                    }
                }
            }
            if let Some(f) = fit_plane(&m) {
                self.fit = f;
            }
        }
    }

    /// GLE on the last fit: ground, non-ground or TGR candidate for `self.ground_buf`.
    fn judge_patch(&mut self, ring: usize, mask: &mut [bool]) {
        let p = &self.params;
        let f = &self.fit;
        self.report.centres.push(f.mean);
        self.report.normals.push(f.normal);
        let uprightness = f.normal[2] as f64;
        let elevation = f.mean[2] as f64;
        let flatness = f.singular_values[2] as f64;
        let line_variable =
            if f.singular_values[1] != 0.0 { (f.singular_values[0] / f.singular_values[1]) as f64 } else { f64::MAX };
        let heading: f64 = (0..3).map(|i| (f.mean[i] * f.normal[i]) as f64).sum();
        let upright = uprightness > p.uprightness_thr;
        let near = ring < p.num_rings_of_interest;
        let not_elevated = near && elevation < self.state.elevation_thr[ring];
        let flat = near && flatness < self.state.flatness_thr[ring];
        let heading_outside = heading < 0.0;
        if upright && not_elevated && near {
            self.state.elevation_history[ring].push(elevation);
            self.state.flatness_history[ring].push(flatness);
            self.ring_flatness.push(flatness);
        }
        if !upright {
            // non-ground
        } else if !near {
            mark(mask, &self.ground_buf);
        } else if !heading_outside {
            // non-ground
        } else if not_elevated || flat {
            mark(mask, &self.ground_buf);
        } else {
            let start = self.candidate_points.len();
            self.candidate_points.extend_from_slice(&self.ground_buf);
            self.candidates.push(RevertCandidate { flatness, line_variable, start, end: self.candidate_points.len() });
        }
    }

    /// TGR at the end of a ring; both lists are cleared after every ring (1.4.1 behaviour).
    fn end_of_ring(&mut self, _ring: usize, mask: &mut [bool]) {
        if !self.candidates.is_empty() && self.params.enable_tgr {
            let (m, s) = adaptive::mean_stdev(&self.ring_flatness);
            for c in &self.candidates {
                if adaptive::revert(c, m, s, self.params.th_dist) {
                    mark(mask, &self.candidate_points[c.start..c.end]);
                }
            }
        }
        self.candidates.clear();
        self.candidate_points.clear();
        self.ring_flatness.clear();
    }
}

/// An unsigned key with the order of `f32::total_cmp` (ascending z; finite input).
#[inline]
fn z_key(z: f32) -> u32 {
    let b = z.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Set `mask[i]` for every index (point indices of the cloud the mask was sized for).
fn mark(mask: &mut [bool], indices: &[u32]) {
    for &i in indices {
        if let Some(m) = mask.get_mut(i as usize) {
            *m = true;
        }
    }
}

/// [`PatchworkParams`] from a JSON value (any subset of the fields; `null` = the defaults),
/// validated.
pub fn params_from_json(value: &serde_json::Value) -> Result<PatchworkParams> {
    let params: PatchworkParams = if value.is_null() {
        PatchworkParams::default()
    } else {
        PatchworkParams::deserialize(value)
            .map_err(|e| PatchworkError::params("labels.patchwork", format!("not valid Patchwork++ parameters: {e}")))?
    };
    params.validate()?;
    Ok(params)
}

impl GroundSegmenter for Patchwork {
    /// Segment a sweep; intensity is used for RNR (KITTI 0–1 scale; a source without
    /// intensity stores 0, which makes low points eligible for RNR — build the segmenter with
    /// `enable_rnr = false` or call [`Patchwork::segment_into`] with `has_intensity = false`).
    fn segment(&mut self, cloud: &PointCloud) -> radar_ogm::Result<GroundLabels> {
        let mut is_ground = Vec::new();
        self.segment_into(&cloud.points, true, &mut is_ground)?;
        Ok(GroundLabels { is_ground })
    }

    fn reset(&mut self) {
        self.state = AdaptiveState::new(&self.params);
        self.fit = PlaneFit::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat road at z = −1.7 on a polar grid plus a box-shaped wall.
    fn synthetic_scene() -> Vec<[f32; 4]> {
        let mut pts = Vec::new();
        for ri in 0..200 {
            let r = 3.0 + ri as f32 * 0.3;
            for ai in 0..360 {
                let a = (ai as f32).to_radians();
                pts.push([r * a.cos(), r * a.sin(), -1.7, 0.5]);
            }
        }
        for zi in 0..40 {
            for yi in 0..40 {
                pts.push([10.0, -2.0 + yi as f32 * 0.1, -1.6 + zi as f32 * 0.1, 0.5]);
            }
        }
        pts
    }

    #[test]
    fn flat_road_is_ground_and_wall_is_not() {
        let pts = synthetic_scene();
        let mut pw = Patchwork::with_defaults();
        let mut mask = Vec::new();
        pw.segment_into(&pts, true, &mut mask).unwrap();
        let road = 200 * 360;
        let road_ground = mask[..road].iter().filter(|&&g| g).count();
        assert!(road_ground as f64 > 0.99 * road as f64, "{road_ground} of {road}");
        // Wall points well above the road (> 0.3 m) are never ground.
        let high_wall = pts[road..].iter().zip(&mask[road..]).filter(|(p, _)| p[2] > -1.4).collect::<Vec<_>>();
        assert!(high_wall.iter().all(|(_, &g)| !g));
        assert_eq!(pw.report().ground, mask.iter().filter(|&&g| g).count());
    }

    #[test]
    fn per_sweep_mode_is_repeatable_and_sequential_adapts() {
        let pts = synthetic_scene();
        let mut fresh = Patchwork::with_defaults();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        fresh.segment_into(&pts, true, &mut a).unwrap();
        fresh.segment_into(&pts, true, &mut b).unwrap();
        assert_eq!(a, b);
        let mut seq = Patchwork::new(PatchworkParams::default(), PatchworkMode::Sequential).unwrap();
        seq.segment_into(&pts, true, &mut b).unwrap();
        assert!((seq.adaptive_state().sensor_height - 1.7).abs() < 1e-3);
        assert!(seq.adaptive_state().elevation_thr[0] != 0.0);
        seq.reset();
        assert_eq!(seq.adaptive_state(), &AdaptiveState::new(&PatchworkParams::default()));
    }

    #[test]
    fn label_params_section_maps_onto_the_plugin() {
        let labels: LabelParams =
            serde_json::from_str(r#"{"patchwork": {"sensor_height": 1.85}, "patchwork_mode": "sequential"}"#).unwrap();
        let pw = Patchwork::from_label_params(&labels).unwrap();
        assert_eq!(pw.params(), &PatchworkParams::with_sensor_height(1.85));
        assert_eq!(pw.mode(), PatchworkMode::Sequential);
        // The default section is `{}`: the upstream defaults, per sweep.
        let pw = Patchwork::from_label_params(&LabelParams::default()).unwrap();
        assert_eq!((pw.params(), pw.mode()), (&PatchworkParams::default(), PatchworkMode::PerSweep));
        assert_eq!(params_from_json(&serde_json::Value::Null).unwrap(), PatchworkParams::default());
        // A misspelt field is refused, naming the section and the field.
        let bad: LabelParams = serde_json::from_str(r#"{"patchwork": {"sensor_hieght": 1.85}}"#).unwrap();
        let err = Patchwork::from_label_params(&bad).unwrap_err();
        assert!(
            matches!(&err, PatchworkError::InvalidParams { field, reason }
            if field == "labels.patchwork" && reason.contains("sensor_hieght")),
            "{err}"
        );
    }

    #[test]
    fn invalid_params_are_one_variant_and_convert_to_the_core() {
        let err = Patchwork::new(PatchworkParams { th_dist: -1.0, ..Default::default() }, PatchworkMode::PerSweep)
            .unwrap_err();
        assert!(matches!(&err, PatchworkError::InvalidParams { field, .. } if field == "th_dist"), "{err}");
        assert!(err.to_string().starts_with("invalid patchwork parameter `th_dist`"), "{err}");
        let core: radar_ogm::Error = err.into();
        assert!(matches!(&core, radar_ogm::Error::InvalidParams { field, .. } if field == "patchwork.th_dist"));
        // Input errors stay the core's.
        let mut pw = Patchwork::with_defaults();
        let err = pw.segment_into(&[[f32::NAN, 0.0, 0.0, 0.0]], true, &mut Vec::new()).unwrap_err();
        assert!(matches!(radar_ogm::Error::from(err), radar_ogm::Error::NonFinite { .. }));
    }

    #[test]
    fn empty_and_nan_and_out_of_range() {
        let mut pw = Patchwork::with_defaults();
        let mut mask = vec![true; 3];
        pw.segment_into(&[], true, &mut mask).unwrap();
        assert!(mask.is_empty());
        let err = pw.segment_into(&[[0.0, 0.0, 0.0, 0.0], [1.0, f32::NAN, 0.0, 0.0]], true, &mut mask).unwrap_err();
        assert!(err.to_string().contains("point 1"), "{err}");
        // Intensity NaN is ignored without RNR.
        pw.segment_into(&[[1.0, 1.0, 0.0, f32::NAN]], false, &mut mask).unwrap();
        assert_eq!(mask, vec![false]);
        // Few points: every patch below num_min_pts → all non-ground.
        let pts: Vec<_> = (0..5).map(|i| [5.0 + i as f32, 0.0, -1.7, 0.5]).collect();
        pw.segment_into(&pts, true, &mut mask).unwrap();
        assert!(mask.iter().all(|&g| !g));
    }
}

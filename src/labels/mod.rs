//! LiDAR supervision: the radar-aligned first-return target (thesis §3.1.2).
//!
//! ```text
//! LiDAR sweep ─► GroundSegmenter, e.g. Patchwork++ (LiDAR frame) ─► ground / non-ground
//!   ─► radar frame (extrinsic, default Rz(−7°)) ─► FoV crop, ego box (both sets)
//!   ─► local ground plane z = ax+by+c from the ground set (refinement, acceptance, fallback)
//!   ─► non-ground with 0.1 m ≤ h ≤ 2.5 m above it ─► nearest (range, azimuth) bin
//!   ─► binary obstacle map O(r, θ) ─► first return per column (no-hit = R)
//! ```
//!
//! Every stage is a public function ([`spatial`], [`ground_plane`], [`project`]); a
//! [`Labeler`] runs them frame by frame around any [`GroundSegmenter`] (the Patchwork++ port
//! is the plugin `radar-ogm-patchwork`), keeping the ground-plane fallback state and
//! (optionally, [`SegmenterMode::Sequential`]) the segmenter's state across sweeps, and exposes the intermediate products of the last
//! frame ([`LabelProducts`]). The validity mask is the geometry's
//! ([`ValidMask::from_geometry`]): padding is outside the (R, A) grid, excluded sectors are
//! masked.
#![allow(
    clippy::indexing_slicing,
    reason = "per-column buffers sized by the geometry at construction; points are projected to clamped bins first"
)]

pub mod ground_plane;
pub mod io;
pub mod params;
pub mod project;
pub mod spatial;

use nalgebra::Isometry3;
use ndarray::Array2;

pub use ground_plane::{GroundPlane, GroundPlaneTracker, PlaneEstimate, PlaneRejection, PlaneSource};
pub use params::{EgoBox, ExtrinsicParams, FovParams, GroundPlaneParams, HeightBand, LabelParams};
pub use spatial::FieldOfView;

use crate::error::{Error, Result};
use crate::first_return::FirstReturn;
use crate::geometry::PolarGeometry;
use crate::grid::ValidMask;
use crate::ground::{GroundSegmenter, SegmenterMode};
use crate::pointcloud::PointCloud;
use crate::source::FrameSource;

/// The intermediate products of one labelled sweep (radar frame unless stated).
#[derive(Clone, Debug, Default)]
pub struct LabelProducts {
    /// Per-point ground mask of the input sweep, input order (LiDAR frame rows).
    pub ground_mask: Vec<bool>,
    /// Ground points after the FoV crop and ego-box removal, m.
    pub ground: Vec<[f32; 3]>,
    /// Non-ground points after the FoV crop and ego-box removal, m.
    pub nonground: Vec<[f32; 3]>,
    /// Non-ground points inside the relative-height band (the obstacle evidence), m.
    pub obstacles: Vec<[f32; 3]>,
    /// The binary obstacle map O(r, θ), (R, A).
    pub obstacle_map: Array2<bool>,
    /// The ground plane used and which fallback step produced it.
    pub plane: Option<PlaneEstimate>,
    /// Points dropped by the crop (FoV and ego box), ground and non-ground together.
    pub cropped: usize,
}

/// One labelled frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameLabel {
    /// The first-return target per azimuth column (no-hit = R).
    pub first_return: FirstReturn,
    /// The plane used and its provenance.
    pub plane: PlaneEstimate,
}

/// Runs the label pipeline frame by frame.
pub struct Labeler {
    params: LabelParams,
    geometry: PolarGeometry,
    fov: FieldOfView,
    radar_from_lidar: Isometry3<f64>,
    segmenter: Box<dyn GroundSegmenter>,
    tracker: GroundPlaneTracker,
    frame: usize,
    products: LabelProducts,
}

impl Labeler {
    /// Build a labeller around any ground segmenter (e.g.
    /// `radar_ogm_patchwork::Patchwork::from_label_params(&params)?`). The label parameters
    /// are validated here; the segmenter validated its own at construction. In
    /// [`SegmenterMode::PerSweep`] (`params.patchwork_mode`) the segmenter is reset before
    /// every sweep.
    pub fn new(params: LabelParams, geometry: PolarGeometry, segmenter: Box<dyn GroundSegmenter>) -> Result<Self> {
        params.validate()?;
        let fov = FieldOfView::new(&geometry, &params.fov);
        let radar_from_lidar = params.extrinsic.isometry();
        let products =
            LabelProducts { obstacle_map: Array2::from_elem(geometry.grid_shape(), false), ..Default::default() };
        Ok(Labeler {
            params,
            geometry,
            fov,
            radar_from_lidar,
            segmenter,
            tracker: GroundPlaneTracker::new(),
            frame: 0,
            products,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &LabelParams {
        &self.params
    }

    /// The geometry labels are made on.
    pub fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }

    /// The validity mask of the geometry.
    pub fn valid_mask(&self) -> ValidMask {
        ValidMask::from_geometry(&self.geometry)
    }

    /// The radar ← LiDAR transform in use.
    pub fn radar_from_lidar(&self) -> &Isometry3<f64> {
        &self.radar_from_lidar
    }

    /// Replace the radar ← LiDAR transform (e.g. from a scene's metadata).
    pub fn set_radar_from_lidar(&mut self, radar_from_lidar: Isometry3<f64>) {
        self.radar_from_lidar = radar_from_lidar;
    }

    /// Intermediate products of the last labelled sweep.
    pub fn products(&self) -> &LabelProducts {
        &self.products
    }

    /// The ground-plane fallback state.
    pub fn tracker(&self) -> &GroundPlaneTracker {
        &self.tracker
    }

    /// Frames labelled since construction or the last reset.
    pub fn frames_labelled(&self) -> usize {
        self.frame
    }

    /// Forget all state: segmenter, ground-plane fallback, frame counter.
    pub fn reset(&mut self) {
        self.segmenter.reset();
        self.tracker.reset();
        self.frame = 0;
    }

    /// Label one sweep (LiDAR frame). An empty sweep gives an all-no-hit target (documented:
    /// no evidence means no obstacle) with the fallback plane.
    pub fn label_sweep(&mut self, cloud: &PointCloud) -> Result<FrameLabel> {
        if self.params.patchwork_mode == SegmenterMode::PerSweep {
            self.segmenter.reset();
        }
        let labels = self.segmenter.segment(cloud)?;
        if labels.is_ground.len() != cloud.len() {
            return Err(Error::shape("ground labels", cloud.len(), labels.is_ground.len()));
        }
        self.label_segmented(cloud, &labels.is_ground)
    }

    /// Label a sweep whose ground mask is already known (input order).
    pub fn label_segmented(&mut self, cloud: &PointCloud, ground_mask: &[bool]) -> Result<FrameLabel> {
        if ground_mask.len() != cloud.len() {
            return Err(Error::shape("ground mask", cloud.len(), ground_mask.len()));
        }
        if let Some(i) = cloud.points.iter().position(|p| !p[..3].iter().all(|v| v.is_finite())) {
            return Err(Error::NonFinite {
                what: "LiDAR point".into(),
                location: format!("frame {}, point {i}", self.frame),
                value: cloud.points[i][..3].iter().copied().find(|v| !v.is_finite()).unwrap_or(f32::NAN) as f64,
            });
        }
        let pr = &mut self.products;
        pr.ground_mask.clear();
        pr.ground_mask.extend_from_slice(ground_mask);
        pr.ground.clear();
        pr.nonground.clear();
        pr.obstacles.clear();
        let pts = &cloud.points;
        spatial::to_radar_frame(
            pts,
            (0..pts.len()).filter(|&i| ground_mask[i]),
            &self.radar_from_lidar,
            &mut pr.ground,
        );
        spatial::to_radar_frame(
            pts,
            (0..pts.len()).filter(|&i| !ground_mask[i]),
            &self.radar_from_lidar,
            &mut pr.nonground,
        );
        pr.cropped = spatial::crop(&mut pr.ground, &self.fov, &self.params.ego_box)
            + spatial::crop(&mut pr.nonground, &self.fov, &self.params.ego_box);
        let plane = self.tracker.estimate(&pr.ground, self.frame, &self.params.ground_plane);
        project::relative_height_filter(&pr.nonground, &plane.plane, &self.params.height, &mut pr.obstacles);
        project::obstacle_map(&self.geometry, &pr.obstacles, &mut pr.obstacle_map);
        let first_return = project::first_return_of_map(&pr.obstacle_map)?;
        pr.plane = Some(plane);
        self.frame += 1;
        Ok(FrameLabel { first_return, plane })
    }

    /// Label every frame of a source, in order, returning the first returns. Every frame must
    /// carry a LiDAR sweep (an error names the first that does not). With
    /// `extrinsic_from_source` the source's radar_extrinsic⁻¹ · lidar_extrinsic is used. The
    /// source's geometry must equal the labeller's. `progress` is called after each frame with
    /// (frames done, total if known).
    pub fn label_source_with_progress(
        &mut self,
        source: &mut dyn FrameSource,
        mut progress: impl FnMut(usize, Option<usize>),
    ) -> Result<Vec<FirstReturn>> {
        self.geometry.check_same(&format!("label source `{}`", source.name()), source.geometry())?;
        if self.params.extrinsic_from_source {
            self.radar_from_lidar = source.radar_extrinsic().inverse() * source.lidar_extrinsic();
        }
        let total = source.len_hint();
        let mut out = Vec::with_capacity(total.unwrap_or(0));
        while let Some(frame) = source.next_frame()? {
            let Some(sweep) = frame.lidar.as_ref() else {
                return Err(Error::params(
                    format!("source `{}` frame {}", source.name(), frame.index),
                    "has no LiDAR sweep; a first-return label needs one",
                ));
            };
            out.push(self.label_sweep(&sweep.cloud)?.first_return);
            progress(out.len(), total);
        }
        Ok(out)
    }

    /// [`label_source_with_progress`](Self::label_source_with_progress) without progress.
    pub fn label_source(&mut self, source: &mut dyn FrameSource) -> Result<Vec<FirstReturn>> {
        self.label_source_with_progress(source, |_, _| {})
    }
}

impl std::fmt::Debug for Labeler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Labeler")
            .field("params", &self.params)
            .field("geometry", &self.geometry.describe())
            .field("frame", &self.frame)
            .finish()
    }
}

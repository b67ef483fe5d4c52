//! [`LabelParams`]: every number of the LiDAR → first-return target pipeline (thesis §3.1.2).
#![allow(clippy::indexing_slicing, reason = "ego-box bounds are [f64; 3] indexed by k < 3")]

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::check;
use crate::error::{Error, Result};
use crate::ground::SegmenterMode;

/// A rigid transform radar ← LiDAR as yaw/pitch/roll (degrees, applied as Rz·Ry·Rx) and a
/// translation (m, radar frame). p_radar = R·p_lidar + t.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtrinsicParams {
    /// Rotation about z, degrees (positive turns x towards y).
    pub yaw_deg: f64,
    /// Rotation about y, degrees.
    pub pitch_deg: f64,
    /// Rotation about x, degrees.
    pub roll_deg: f64,
    /// Translation, m.
    pub translation_m: [f64; 3],
}

impl Default for ExtrinsicParams {
    /// RaDelft: a pure yaw, p_radar = Rz(−7°)·p_lidar (radelft.md §8.4).
    fn default() -> Self {
        ExtrinsicParams { yaw_deg: -7.0, pitch_deg: 0.0, roll_deg: 0.0, translation_m: [0.0; 3] }
    }
}

impl ExtrinsicParams {
    /// The isometry radar ← LiDAR.
    pub fn isometry(&self) -> Isometry3<f64> {
        let rot = UnitQuaternion::from_euler_angles(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        );
        let t = self.translation_m;
        Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rot)
    }
}

/// The ego-vehicle box (radar frame, m): points inside are returns from the vehicle's own body
/// and chassis and are dropped. The default is RaDelft's rule "x < 1 m and |y| < 1 m"
/// (radelft.md §8.5), bounded to ±10 m so that the box is finite and serialisable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoBox {
    /// Lower corner (x, y, z), m.
    pub min_m: [f64; 3],
    /// Upper corner (x, y, z), m.
    pub max_m: [f64; 3],
}

impl Default for EgoBox {
    fn default() -> Self {
        EgoBox { min_m: [-10.0, -1.0, -10.0], max_m: [1.0, 1.0, 10.0] }
    }
}

impl EgoBox {
    /// Whether a point lies strictly inside the box.
    #[inline]
    pub fn contains(&self, p: &[f32; 3]) -> bool {
        (0..3).all(|k| (p[k] as f64) > self.min_m[k] && (p[k] as f64) < self.max_m[k])
    }
}

/// The radar field-of-view crop (radar frame). Azimuth limits always come from the geometry
/// ([`PolarGeometry::azimuth_limits`](crate::PolarGeometry::azimuth_limits)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct FovParams {
    /// Maximum slant range, m; `None` = the outer edge of the last range bin.
    pub max_range_m: Option<f64>,
    /// Maximum |elevation| = |asin(z/r)|, degrees; `None` = no elevation limit (the thesis
    /// does not give one; RaDelft's own cleaning uses 15°).
    pub max_elevation_deg: Option<f64>,
}

/// The local ground plane z = ax + by + c (thesis eq. 3.1) and its acceptance tests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundPlaneParams {
    /// Points whose absolute normal residual to the first fit exceeds this are dropped, m.
    /// Thesis: 0.08.
    pub residual_threshold_m: f64,
    /// The refit needs at least this many inliers. Thesis: 20.
    pub min_inliers: usize,
    /// Accept only if the residual RMSE is at most this, m. Thesis: 0.08.
    pub max_rmse_m: f64,
    /// Accept only if the median absolute residual is at most this, m. Thesis: 0.05.
    pub max_median_m: f64,
    /// Constant ground height used when no plane was ever accepted, m (radar frame).
    /// Thesis: −1.8223.
    pub fallback_height_m: f64,
}

impl Default for GroundPlaneParams {
    fn default() -> Self {
        GroundPlaneParams {
            residual_threshold_m: 0.08,
            min_inliers: 20,
            max_rmse_m: 0.08,
            max_median_m: 0.05,
            fallback_height_m: -1.8223,
        }
    }
}

/// The relative-height band of obstacle evidence (thesis eqs. 3.3–3.4), m above the local
/// ground plane, inclusive at both ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeightBand {
    /// h_min, m. Thesis: 0.1.
    pub min_m: f64,
    /// h_max, m. Thesis: 2.5.
    pub max_m: f64,
}

impl Default for HeightBand {
    fn default() -> Self {
        HeightBand { min_m: 0.1, max_m: 2.5 }
    }
}

/// Parameters of the whole label pipeline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LabelParams {
    /// Parameters of the ground segmenter (LiDAR frame), kept as opaque JSON: the core does
    /// not know the segmenter. Whoever builds the segmenter reads it — the CLI maps it onto the
    /// Patchwork++ plugin's `PatchworkParams` (`radar_ogm_patchwork::Patchwork::from_label_params`);
    /// any subset of those fields, `{}` = the defaults. Must be a JSON object or `null`.
    pub patchwork: serde_json::Value,
    /// Fresh segmenter state per sweep (the [`Labeler`](super::Labeler) resets the segmenter
    /// before each), or adaptive state kept across the sequence.
    pub patchwork_mode: SegmenterMode,
    /// Radar ← LiDAR extrinsic. Default RaDelft's Rz(−7°).
    pub extrinsic: ExtrinsicParams,
    /// In [`Labeler::label_source`](super::Labeler::label_source), take the extrinsic from
    /// the source (radar_extrinsic⁻¹ · lidar_extrinsic) instead of `extrinsic`.
    pub extrinsic_from_source: bool,
    /// Field-of-view crop.
    pub fov: FovParams,
    /// Ego-vehicle box.
    pub ego_box: EgoBox,
    /// Local ground plane.
    pub ground_plane: GroundPlaneParams,
    /// Relative-height band.
    pub height: HeightBand,
}

impl Default for LabelParams {
    fn default() -> Self {
        LabelParams {
            patchwork: serde_json::Value::Object(serde_json::Map::new()),
            patchwork_mode: SegmenterMode::PerSweep,
            extrinsic: ExtrinsicParams::default(),
            extrinsic_from_source: false,
            fov: FovParams::default(),
            ego_box: EgoBox::default(),
            ground_plane: GroundPlaneParams::default(),
            height: HeightBand::default(),
        }
    }
}

impl LabelParams {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        if !(self.patchwork.is_object() || self.patchwork.is_null()) {
            return Err(Error::params(
                "labels.patchwork",
                format!("must be a JSON object of segmenter parameters, got `{}`", self.patchwork),
            ));
        }
        let e = &self.extrinsic;
        for (n, v) in [("yaw_deg", e.yaw_deg), ("pitch_deg", e.pitch_deg), ("roll_deg", e.roll_deg)] {
            check::finite(&format!("labels.extrinsic.{n}"), v)?;
        }
        check::all_finite("labels.extrinsic.translation_m", &e.translation_m)?;
        if let Some(r) = self.fov.max_range_m {
            check::positive("labels.fov.max_range_m", r)?;
        }
        if let Some(a) = self.fov.max_elevation_deg {
            check::in_left_open_range("labels.fov.max_elevation_deg", a, 0.0, 90.0)?;
        }
        for k in 0..3 {
            check::ordered(&format!("labels.ego_box[{k}]"), self.ego_box.min_m[k], self.ego_box.max_m[k], false)?;
        }
        let g = &self.ground_plane;
        for (n, v) in [
            ("residual_threshold_m", g.residual_threshold_m),
            ("max_rmse_m", g.max_rmse_m),
            ("max_median_m", g.max_median_m),
        ] {
            check::non_negative(&format!("labels.ground_plane.{n}"), v)?;
        }
        check::finite("labels.ground_plane.fallback_height_m", g.fallback_height_m)?;
        if g.min_inliers < 3 {
            return Err(Error::params("labels.ground_plane.min_inliers", "a plane needs at least 3 points"));
        }
        check::ordered("labels.height", self.height.min_m, self.height.max_m, false)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_thesis_numbers() {
        let p = LabelParams::default();
        p.validate().unwrap();
        assert_eq!(p.ground_plane.residual_threshold_m, 0.08);
        assert_eq!(p.ground_plane.min_inliers, 20);
        assert_eq!(p.ground_plane.max_rmse_m, 0.08);
        assert_eq!(p.ground_plane.max_median_m, 0.05);
        assert_eq!(p.ground_plane.fallback_height_m, -1.8223);
        assert_eq!((p.height.min_m, p.height.max_m), (0.1, 2.5));
        // Rz(−7°): the LiDAR x axis appears at −7° azimuth in the radar frame.
        let q = p.extrinsic.isometry() * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((q.y.atan2(q.x).to_degrees() + 7.0).abs() < 1e-12);
    }

    #[test]
    fn serde_and_validation() {
        let p: LabelParams = serde_json::from_str(r#"{"height": {"min_m": 0.2}}"#).unwrap();
        assert_eq!((p.height.min_m, p.height.max_m), (0.2, 2.5));
        let back: LabelParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        let bad = LabelParams { height: HeightBand { min_m: 3.0, max_m: 2.5 }, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("labels.height"));
        let bad = LabelParams {
            ground_plane: GroundPlaneParams { min_inliers: 2, ..Default::default() },
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("min_inliers"));
        // The segmenter section is opaque to the core but must be an object.
        let p: LabelParams = serde_json::from_str(r#"{"patchwork": {"sensor_height": 1.85}}"#).unwrap();
        p.validate().unwrap();
        assert_eq!(p.patchwork["sensor_height"], 1.85);
        let bad = LabelParams { patchwork: serde_json::json!(1.85), ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("labels.patchwork"));
        let p: LabelParams = serde_json::from_str(r#"{"patchwork_mode": "sequential"}"#).unwrap();
        assert_eq!(p.patchwork_mode, SegmenterMode::Sequential);
    }
}

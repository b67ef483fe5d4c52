//! [`PatchworkParams`]: every Patchwork++ parameter with the upstream default.
//!
//! Defaults are those of the Patchwork++ `Params` struct (identical in the PyPI
//! `pypatchworkpp` 1.4.1 wheel). Lengths are metres in the LiDAR frame (x forward, y left,
//! z up, sensor at the origin); angles are degrees; flatness values are variances, m².

use serde::{Deserialize, Serialize};

use radar_ogm::check;

use crate::error::PatchworkError;

type Result<T> = std::result::Result<T, PatchworkError>;

/// Largest `num_iter` accepted (upstream uses 3): bounds the work per patch.
pub const MAX_ITERATIONS: usize = 100;
/// Largest sector or ring count per zone accepted (upstream's largest is 54).
pub const MAX_BINS_PER_ZONE: usize = 4096;
/// Largest point count accepted for `num_lpr`, `num_min_pts` and the history caps.
pub const MAX_POINT_COUNT: usize = 1_000_000;

/// Patchwork++ parameters (serde; every field has the upstream default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PatchworkParams {
    /// Reflected-noise removal (needs intensity). Default true.
    pub enable_rnr: bool,
    /// Region-wise vertical plane fitting (acts in zone 0 only). Default true.
    pub enable_rvpf: bool,
    /// Temporal ground revert; when off every TGR candidate becomes non-ground. Default true.
    pub enable_tgr: bool,
    /// PCA refinement iterations of R-GPF, also the cap on R-VPF iterations. Default 3.
    pub num_iter: usize,
    /// Maximum number of points averaged for the lowest-point representative. Default 20.
    pub num_lpr: usize,
    /// Patches with fewer points are non-ground without a fit. Default 10.
    pub num_min_pts: usize,
    /// Number of concentric zones; the zone boundaries assume exactly 4. Default 4.
    pub num_zones: usize,
    /// Number of innermost concentric rings that get the elevation/flatness tests and TGR.
    /// Default 4.
    pub num_rings_of_interest: usize,
    /// RNR: vertical-angle limit, degrees (noise lies below it). Default −15.
    pub rnr_ver_angle_thr: f64,
    /// RNR: intensity limit (KITTI 0–1 reflectance scale). Default 0.2.
    pub rnr_intensity_thr: f64,
    /// Initial sensor height above the ground, m (KITTI 1.723); A-GLE re-estimates it.
    pub sensor_height: f64,
    /// Seed margin above the LPR for ground seeds, m. Default 0.125.
    pub th_seeds: f64,
    /// Ground thickness: inlier bound on the signed point-to-plane distance, m. Default 0.125.
    pub th_dist: f64,
    /// Seed margin inside R-VPF, m. Default 0.25.
    pub th_seeds_v: f64,
    /// Vertical-structure thickness (absolute distance) in R-VPF, m. Default 0.1.
    pub th_dist_v: f64,
    /// Outer radius of the concentric zone model (horizontal range), m. Default 80.
    pub max_range: f64,
    /// Inner radius of the concentric zone model (horizontal range), m. Default 2.7.
    pub min_range: f64,
    /// Minimum z component of a ground patch's unit normal. Default 0.707 (≈ 45°).
    pub uprightness_thr: f64,
    /// Zone-0 LPR skips points with z < margin × sensor_height. Default −1.2.
    pub adaptive_seed_selection_margin: f64,
    /// Sectors per zone. Default {16, 32, 54, 32}.
    pub num_sectors_each_zone: Vec<usize>,
    /// Rings per zone. Default {2, 4, 4, 4}.
    pub num_rings_each_zone: Vec<usize>,
    /// History cap per ring for flatness samples. Default 1000.
    pub max_flatness_storage: usize,
    /// History cap per ring for elevation samples. Default 1000.
    pub max_elevation_storage: usize,
    /// Initial per-ring elevation thresholds, m (sensor frame), adapted by A-GLE. Default 0.
    pub elevation_thr: Vec<f64>,
    /// Initial per-ring flatness thresholds, m², adapted by A-GLE. Default 0.
    pub flatness_thr: Vec<f64>,
}

impl Default for PatchworkParams {
    fn default() -> Self {
        PatchworkParams {
            enable_rnr: true,
            enable_rvpf: true,
            enable_tgr: true,
            num_iter: 3,
            num_lpr: 20,
            num_min_pts: 10,
            num_zones: 4,
            num_rings_of_interest: 4,
            rnr_ver_angle_thr: -15.0,
            rnr_intensity_thr: 0.2,
            sensor_height: 1.723,
            th_seeds: 0.125,
            th_dist: 0.125,
            th_seeds_v: 0.25,
            th_dist_v: 0.1,
            max_range: 80.0,
            min_range: 2.7,
            uprightness_thr: 0.707,
            adaptive_seed_selection_margin: -1.2,
            num_sectors_each_zone: vec![16, 32, 54, 32],
            num_rings_each_zone: vec![2, 4, 4, 4],
            max_flatness_storage: 1000,
            max_elevation_storage: 1000,
            elevation_thr: vec![0.0; 4],
            flatness_thr: vec![0.0; 4],
        }
    }
}

impl PatchworkParams {
    /// The defaults with another initial sensor height (m).
    pub fn with_sensor_height(sensor_height: f64) -> Self {
        PatchworkParams { sensor_height, ..Default::default() }
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        let finite = [
            ("rnr_ver_angle_thr", self.rnr_ver_angle_thr),
            ("rnr_intensity_thr", self.rnr_intensity_thr),
            ("sensor_height", self.sensor_height),
            ("th_seeds", self.th_seeds),
            ("th_dist", self.th_dist),
            ("th_seeds_v", self.th_seeds_v),
            ("th_dist_v", self.th_dist_v),
            ("max_range", self.max_range),
            ("min_range", self.min_range),
            ("uprightness_thr", self.uprightness_thr),
            ("adaptive_seed_selection_margin", self.adaptive_seed_selection_margin),
        ];
        for (name, v) in finite {
            check::finite(name, v)?;
        }
        if self.num_zones != 4 {
            return Err(PatchworkError::params(
                "num_zones",
                format!("the concentric zone model is defined for exactly 4 zones, got {}", self.num_zones),
            ));
        }
        for (name, v) in
            [("num_sectors_each_zone", &self.num_sectors_each_zone), ("num_rings_each_zone", &self.num_rings_each_zone)]
        {
            if v.len() != self.num_zones {
                return Err(PatchworkError::params(
                    name,
                    format!("needs one entry per zone ({}), got {}", self.num_zones, v.len()),
                ));
            }
            for (i, &n) in v.iter().enumerate() {
                check::int_in_range(&format!("{name}[{i}]"), n, 1, MAX_BINS_PER_ZONE)?;
            }
        }
        if !(self.min_range >= 0.0 && self.max_range > self.min_range) {
            return Err(PatchworkError::params(
                "max_range",
                format!("need 0 ≤ min_range < max_range, got {} and {}", self.min_range, self.max_range),
            ));
        }
        check::int_in_range("num_iter", self.num_iter, 1, MAX_ITERATIONS)?;
        check::int_in_range("num_lpr", self.num_lpr, 1, MAX_POINT_COUNT)?;
        check::int_in_range("num_min_pts", self.num_min_pts, 0, MAX_POINT_COUNT)?;
        check::int_in_range("max_flatness_storage", self.max_flatness_storage, 0, MAX_POINT_COUNT)?;
        check::int_in_range("max_elevation_storage", self.max_elevation_storage, 0, MAX_POINT_COUNT)?;
        for (name, v) in
            [("th_dist", self.th_dist), ("th_dist_v", self.th_dist_v), ("sensor_height", self.sensor_height)]
        {
            check::non_negative(name, v)?;
        }
        let rings: usize = self.num_rings_each_zone.iter().sum();
        if self.num_rings_of_interest > rings {
            return Err(PatchworkError::params(
                "num_rings_of_interest",
                format!("{} exceeds the number of concentric rings ({rings})", self.num_rings_of_interest),
            ));
        }
        for (name, v) in [("elevation_thr", &self.elevation_thr), ("flatness_thr", &self.flatness_thr)] {
            if v.len() < self.num_rings_of_interest {
                return Err(PatchworkError::params(
                    name,
                    format!("needs num_rings_of_interest = {} entries, got {}", self.num_rings_of_interest, v.len()),
                ));
            }
            check::all_finite(name, v)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_upstream_and_valid() {
        let p = PatchworkParams::default();
        p.validate().unwrap();
        assert_eq!(p.num_sectors_each_zone, vec![16, 32, 54, 32]);
        assert_eq!(p.num_rings_each_zone, vec![2, 4, 4, 4]);
        assert_eq!((p.num_iter, p.num_lpr, p.num_min_pts), (3, 20, 10));
        assert_eq!((p.th_seeds, p.th_dist, p.th_seeds_v, p.th_dist_v), (0.125, 0.125, 0.25, 0.1));
        assert_eq!((p.min_range, p.max_range, p.sensor_height), (2.7, 80.0, 1.723));
    }

    #[test]
    fn serde_round_trip_and_partial_json() {
        let p: PatchworkParams = serde_json::from_str(r#"{"sensor_height": 1.88}"#).unwrap();
        assert_eq!(p.sensor_height, 1.88);
        assert_eq!(p.th_dist, 0.125);
        let back: PatchworkParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        assert!(serde_json::from_str::<PatchworkParams>(r#"{"sensor_hieght": 1.88}"#).is_err());
    }

    #[test]
    fn validation_names_the_field() {
        let p = PatchworkParams { num_zones: 3, ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("num_zones"));
        let p = PatchworkParams { num_sectors_each_zone: vec![16, 0, 54, 32], ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("num_sectors_each_zone[1]"));
        let p = PatchworkParams { min_range: 90.0, ..Default::default() };
        assert!(p.validate().is_err());
        let p = PatchworkParams { th_dist: f64::NAN, ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("th_dist"));
    }
}

//! Reflected-noise removal (RNR).
//!
//! Multipath reflections off the road show up as points well below the ground, at steep
//! downward angles and with low intensity. A point is reflected noise when all three hold:
//! vertical angle atan2(z, √(x²+y²)) below `rnr_ver_angle_thr` (°), z below
//! −sensor_height − 0.8 m, and intensity below `rnr_intensity_thr`.

/// Fixed height margin below the (adapted) ground level, m (a constant in Patchwork++).
pub const RNR_HEIGHT_MARGIN_M: f64 = 0.8;

/// Whether a point (LiDAR frame, m; KITTI-scale intensity) is reflected noise.
///
/// The cheap height and intensity tests run first; the angle is only computed for points
/// that pass them (the three tests are a conjunction, so the order does not matter).
#[inline]
pub fn is_reflected_noise(p: &[f32; 4], sensor_height: f64, ver_angle_thr_deg: f64, intensity_thr: f64) -> bool {
    let z = p[2] as f64;
    if !(z < -sensor_height - RNR_HEIGHT_MARGIN_M && (p[3] as f64) < intensity_thr) {
        return false;
    }
    let r = ((p[0] * p[0] + p[1] * p[1]) as f64).sqrt();
    z.atan2(r).to_degrees() < ver_angle_thr_deg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_three_conditions_are_needed() {
        // 3 m below a 1.723 m sensor at 5 m: angle −31°, z < −2.523, low intensity.
        assert!(is_reflected_noise(&[5.0, 0.0, -3.0, 0.1], 1.723, -15.0, 0.2));
        assert!(!is_reflected_noise(&[5.0, 0.0, -3.0, 0.3], 1.723, -15.0, 0.2), "bright");
        assert!(!is_reflected_noise(&[5.0, 0.0, -2.0, 0.1], 1.723, -15.0, 0.2), "not low enough");
        assert!(!is_reflected_noise(&[30.0, 0.0, -3.0, 0.1], 1.723, -15.0, 0.2), "shallow angle");
    }
}

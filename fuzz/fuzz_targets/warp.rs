//! Fuzz target: polar warping of an arbitrary log-odds grid under an arbitrary rigid motion.
//!
//! Invariants: the identity motion gives the grid back exactly (every target cell centre is a
//! source cell centre); any finite motion gives finite values, each either the fill (outside the
//! source field of view) or a bilinear blend of source values, so within the source's [min, max]
//! (bilinear warping interpolates, never extrapolates); a constant source warps to that constant
//! or the fill; a non-finite motion is refused.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use nalgebra::{Isometry3, Vector3};
use ndarray::Array2;
use radar_ogm::warp::PolarWarper;
use radar_ogm::PolarGeometry;

static WARPER: OnceLock<PolarWarper> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let warper = WARPER.get_or_init(|| PolarWarper::new(&PolarGeometry::compact()));
    let (r, a) = warper.geometry().grid_shape();
    let body = &data[4..];
    let source = Array2::from_shape_fn((r, a), |(i, j)| {
        body.get((i * a + j) % body.len().max(1)).map(|&b| (b as f32 - 128.0) * 0.05).unwrap_or(0.0)
    });
    let fill = -0.25f32;
    let mut out = Array2::<f32>::zeros((r, a));
    warper.warp_into(source.view(), &Isometry3::identity(), fill, out.view_mut()).expect("identity warp");
    assert_eq!(out, source, "the identity warp changed the grid");

    let motion = |b: u8, scale: f64| if b == 0xFF { f64::NAN } else { (b as f64 - 128.0) * scale };
    let t = Isometry3::new(
        Vector3::new(motion(data[0], 0.05), motion(data[1], 0.05), 0.0),
        Vector3::new(0.0, 0.0, motion(data[2], 0.005)),
    );
    let finite = t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|v| v.is_finite());
    match warper.warp_into(source.view(), &t, fill, out.view_mut()) {
        Ok(()) => {
            assert!(finite, "a non-finite motion was accepted");
            let lo = source.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = source.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            // Weights sum to 1 up to rounding: a few ulps of the largest |value|.
            let slack = 4.0 * f32::EPSILON * lo.abs().max(hi.abs());
            for v in out.iter() {
                assert!(v.is_finite());
                assert!(
                    *v == fill || (lo - slack..=hi + slack).contains(v),
                    "warped value {v} is neither the fill nor within the source's [{lo}, {hi}]"
                );
            }
            let constant = Array2::from_elem((r, a), 0.7f32);
            warper.warp_into(constant.view(), &t, fill, out.view_mut()).expect("constant source");
            for v in out.iter() {
                assert!(*v == fill || (v - 0.7).abs() <= 4.0 * f32::EPSILON, "a constant source warped to {v}");
            }
        }
        Err(e) => assert!(!finite, "a finite motion was refused: {e}"),
    }
});

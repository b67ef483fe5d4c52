//! Shared per-frame steps: cube checks and layout conversion, logits → distribution → grid.
#![allow(
    clippy::indexing_slicing,
    reason = "layout conversion of a cube checked against the geometry (`check_input`); the ranges are rows of its (R, D, A) shape"
)]

use ndarray::ArrayView2;
use radar_ogm::render::polar::{render_hard_into_with, NoHit};
use radar_ogm::{Estimate, EstimatorInput, FirstReturnDistribution, PolarGeometry};

use crate::error::Result;

/// Check the input cube (geometry; finite, non-negative linear magnitudes) and the timestamp.
/// The models' normalisation takes log(1 + x), so a negative magnitude would give NaN or −∞
/// inside the graph rather than an error naming the cell.
pub(crate) fn check_input(name: &str, input: &EstimatorInput<'_>, geometry: &PolarGeometry) -> Result<()> {
    input.cube.check_geometry(geometry)?;
    if !input.timestamp.is_finite() {
        return Err(radar_ogm::Error::NonFinite {
            what: "estimator input timestamp".into(),
            location: name.into(),
            value: input.timestamp,
        }
        .into());
    }
    let (_, d, a) = input.cube.dim();
    if let Some((i, v)) = input.cube.as_slice().iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let (r, rest) = (i / (d * a), i % (d * a));
        return Err(radar_ogm::Error::NonFinite {
            what: format!("{name} input cube"),
            location: format!("(range {r}, doppler {}, azimuth {})", rest / a, rest % a),
            value: *v as f64,
        }
        .into());
    }
    if let Some((i, v)) = input.cube.as_slice().iter().enumerate().find(|(_, v)| **v < 0.0) {
        let (r, rest) = (i / (d * a), i % (d * a));
        return Err(radar_ogm::Error::InvalidValue {
            what: format!("{name} input cube"),
            location: format!("(range {r}, doppler {}, azimuth {})", rest / a, rest % a),
            value: *v as f64,
            requirement: "a linear magnitude must be ≥ 0".into(),
        }
        .into());
    }
    Ok(())
}

/// Cube (R, D, A) → the networks' (D, R, A), row-major, into `out` (length R·D·A).
pub(crate) fn cube_to_dra(cube: &[f32], (r, d, a): (usize, usize, usize), out: &mut [f32]) {
    debug_assert_eq!(cube.len(), r * d * a);
    debug_assert_eq!(out.len(), r * d * a);
    for ri in 0..r {
        for di in 0..d {
            let src = &cube[(ri * d + di) * a..(ri * d + di + 1) * a];
            out[(di * r + ri) * a..(di * r + ri + 1) * a].copy_from_slice(src);
        }
    }
}

/// Cube (R, D, A) → max over Doppler (R, A), row-major, into `out` (length R·A).
pub(crate) fn doppler_max(cube: &[f32], (r, d, a): (usize, usize, usize), out: &mut [f32]) {
    for ri in 0..r {
        let row = &mut out[ri * a..(ri + 1) * a];
        row.copy_from_slice(&cube[ri * d * a..ri * d * a + a]);
        for di in 1..d {
            let src = &cube[(ri * d + di) * a..(ri * d + di + 1) * a];
            for (o, &v) in row.iter_mut().zip(src) {
                *o = o.max(v);
            }
        }
    }
}

/// A × (R+1) logits → distribution (softmax), hard first return (argmax) and its hard render
/// (the core renderer), written into `out`; log-odds cleared.
pub(crate) fn logits_to_estimate(
    logits: &[f32],
    geometry: &PolarGeometry,
    no_hit: NoHit,
    out: &mut Estimate,
) -> Result<()> {
    let (r, a) = geometry.grid_shape();
    let view = ArrayView2::from_shape((a, r + 1), logits)
        .map_err(|_| radar_ogm::Error::shape("first-return logits", format!("({a}, {})", r + 1), logits.len()))?;
    let distribution = FirstReturnDistribution::from_logits(view)?;
    out.prepare(geometry);
    out.first_return = distribution.argmax();
    render_hard_into_with(&out.first_return, no_hit, &mut out.grid)?;
    out.distribution = Some(distribution);
    out.log_odds = None;
    Ok(())
}

/// Check a model path parameter (non-empty).
pub(crate) fn check_model_path(field: &str, path: &std::path::Path) -> Result<()> {
    if path.as_os_str().is_empty() {
        return Err(crate::OnnxError::params(field, "model path is empty"));
    }
    Ok(())
}

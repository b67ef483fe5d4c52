//! Ordered-statistic CFAR (OS-CFAR): a 2-D detector on the range–azimuth plane, a 1-D detector
//! along a Doppler spectrum, the two-stage detector on a cube, and slow sort-per-cell references.
//!
//! # Threshold factor
//!
//! For i.i.d. exponential (square-law) noise, N training cells and rank k, the false-alarm
//! probability of the test CUT > α·X_(k) is (Rohling 1983)
//!
//! P_FA(α) = ∏_{i=0}^{k−1} (N − i) / (N − i + α),
//!
//! strictly decreasing in α from P_FA(0) = 1. [`threshold_factor`] solves it for α by bisection
//! on ln P_FA (to a relative width of 1e-13). For the devkit's stages: N 440, k 300, P_FA 1e-2 →
//! α ≈ 4.0647; N 16, k 12, P_FA 1e-2 → α ≈ 4.4251.
//!
//! # Fast and exact: rank counting instead of an order statistic
//!
//! The detectors never compute X_(k). Let f(x) = fl(α·x) be the f32 product. f is
//! non-decreasing (IEEE rounding is monotone), so for the k-th smallest training value X_(k):
//!
//! f(X_(k)) < CUT  ⇔  #{training x : f(x) < CUT} ≥ k.
//!
//! (⇒: the k smallest all have f(x) ≤ f(X_(k)) < CUT. ⇐: if at least k values have
//! f(x) < CUT, the k-th smallest is one of them or below one, and f is monotone.) So the fast
//! detector counts, per CUT, the training cells with α·x < CUT — a branch-free compare-and-add
//! on a padded copy of the map, run for 8 adjacent CUTs of a row at once so that every window
//! offset is one contiguous 8-wide load (the compiler vectorises it across the CUTs) — and
//! stops after a window row once every CUT's count has reached k or can no longer reach it. There is no sort, no
//! selection and no quantisation, and the decision is **bit-for-bit** that of the
//! sort-per-cell reference ([`detect_2d_reference`], [`detect_1d_reference`]), which sorts the
//! training values, takes X_(k) and tests fl(α·X_(k)) < CUT with the same f32 α. A sliding
//! histogram would make the count O(window side) per cell instead of O(N), but it needs a
//! second exact pass inside the ambiguous bucket; at the devkit's N = 440 the vectorised count
//! with early exit is already far below the frame budget (see `benches/`).
//!
//! # Edges
//!
//! Every cell is a cell under test. Training cells outside the data are taken from a padded
//! copy per [`EdgeMode`]: symmetric (the devkit's 2-D stage) or circular (the default along
//! Doppler, a periodic axis). The padding may not exceed the data size (one reflection or wrap).
#![allow(
    clippy::indexing_slicing,
    reason = "the window arithmetic is checked by `OsCfar2d::new` (checked_add/mul, rank < window size); the padded buffer is allocated for the map plus the window, so every window read is inside it"
)]

use ndarray::{Array2, ArrayView2, ArrayView3, ArrayViewMut2};
use rayon::prelude::*;

use crate::error::CfarIsmError;
use crate::params::{DopplerIntegration, EdgeMode, OsCfar1dParams, OsCfar2dParams};

/// ln P_FA(α) of OS-CFAR for N training cells and rank k (square-law exponential noise).
pub fn log_false_alarm_probability(training_cells: usize, rank: usize, alpha: f64) -> f64 {
    let n = training_cells as f64;
    (0..rank).map(|i| (n - i as f64).ln() - (n - i as f64 + alpha).ln()).sum()
}

/// P_FA(α) = ∏_{i=0}^{k−1} (N − i)/(N − i + α).
pub fn false_alarm_probability(training_cells: usize, rank: usize, alpha: f64) -> f64 {
    log_false_alarm_probability(training_cells, rank, alpha).exp()
}

/// The threshold factor α (dimensionless, on power) giving `pfa` for N training cells and rank
/// k, by bisection on ln P_FA. Errors unless 1 ≤ k ≤ N and 0 < pfa < 1.
pub fn threshold_factor(training_cells: usize, rank: usize, pfa: f64) -> Result<f64, CfarIsmError> {
    if training_cells == 0 || rank == 0 || rank > training_cells {
        return Err(CfarIsmError::params("rank", format!("need 1 ≤ k ≤ N, got k = {rank}, N = {training_cells}")));
    }
    if !(pfa.is_finite() && pfa > 0.0 && pfa < 1.0) {
        return Err(CfarIsmError::params("pfa", format!("must be in (0, 1), got {pfa}")));
    }
    let target = pfa.ln();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while log_false_alarm_probability(training_cells, rank, hi) > target {
        hi *= 2.0;
        if hi > 1e300 {
            return Err(CfarIsmError::params("pfa", format!("no finite threshold factor reaches {pfa}")));
        }
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if log_false_alarm_probability(training_cells, rank, mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Padded index → data index for one axis of length `n` (`p` may be negative).
#[inline]
fn edge_index(p: isize, n: usize, edge: EdgeMode) -> usize {
    let n = n as isize;
    let i = match edge {
        EdgeMode::Symmetric => {
            if p < 0 {
                -p - 1
            } else if p >= n {
                2 * n - p - 1
            } else {
                p
            }
        }
        EdgeMode::Circular => p.rem_euclid(n),
    };
    i as usize
}

fn check_axis(what: &str, axis: &str, n: usize, pad: usize, edge: EdgeMode) -> Result<(), CfarIsmError> {
    let ok = match edge {
        EdgeMode::Symmetric => pad <= n,
        // A wrapped window must not contain the CUT's own cell twice.
        EdgeMode::Circular => 2 * pad < n,
    };
    if n == 0 || !ok {
        return Err(CfarIsmError::InputTooSmall {
            what: what.into(),
            reason: format!("{axis} length {n} is too small for a window half-size of {pad} with {edge:?} edges"),
        });
    }
    Ok(())
}

/// The typed error for a value that is not finite (NaN, ±∞) or negative.
fn bad_value(what: String, location: String, value: f32, requirement: &str) -> CfarIsmError {
    let value = value as f64;
    if value.is_finite() {
        radar_ogm::Error::InvalidValue { what, location, value, requirement: requirement.into() }.into()
    } else {
        radar_ogm::Error::NonFinite { what, location, value }.into()
    }
}

fn check_power(what: &str, values: ArrayView2<'_, f32>) -> Result<(), CfarIsmError> {
    if let Some(((r, a), v)) = values.indexed_iter().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        return Err(bad_value(format!("{what} power"), format!("(row {r}, column {a})"), *v, "power must be ≥ 0"));
    }
    Ok(())
}

/// Every magnitude of an (R, D, A) cube is finite and ≥ 0; the error names the cube index, so a
/// bad cell is reported where it is, not at the Doppler-integrated map's (range, azimuth).
fn check_cube(cube: ArrayView3<'_, f32>) -> Result<(), CfarIsmError> {
    // Fast path without an index: the check costs one pass over the cube.
    if cube.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Ok(());
    }
    match cube.indexed_iter().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        Some(((r, d, a), v)) => Err(bad_value(
            "OS-CFAR input cube magnitude".into(),
            format!("(range {r}, doppler {d}, azimuth {a})"),
            *v,
            "a linear magnitude must be ≥ 0",
        )),
        None => Ok(()),
    }
}

/// CUTs decided together by the blocked 2-D kernel (one 256-bit vector of f32).
const LANES: usize = 8;

/// Number of values with fl(α·x) < cut (the vectorisable kernel).
#[inline]
fn count_below(values: &[f32], alpha: f32, cut: f32) -> usize {
    values.iter().map(|&x| usize::from(alpha * x < cut)).sum()
}

/// 2-D OS-CFAR plan on (rows, columns) power maps (rows = range, columns = azimuth).
///
/// Built once from [`OsCfar2dParams`]; it owns the padded scratch copy of the map and reuses it
/// across frames (reallocated only if the map size changes).
#[derive(Clone, Debug)]
pub struct OsCfar2d {
    params: OsCfar2dParams,
    alpha: f32,
    padded: Vec<f32>,
}

impl OsCfar2d {
    /// Validate the parameters and solve for α.
    pub fn new(params: OsCfar2dParams) -> Result<Self, CfarIsmError> {
        params.validate()?;
        let alpha = threshold_factor(params.training_cells(), params.rank, params.pfa)? as f32;
        Ok(OsCfar2d { params, alpha, padded: Vec::new() })
    }
    /// The parameters.
    pub fn params(&self) -> &OsCfar2dParams {
        &self.params
    }
    /// The threshold factor α (on power), as the f32 the test uses.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Detect on a (rows, columns) power map (finite, ≥ 0) into a caller-owned mask of the same
    /// shape. Returns the number of detections.
    pub fn detect_into(
        &mut self,
        power: ArrayView2<'_, f32>,
        mut out: ArrayViewMut2<'_, bool>,
    ) -> Result<usize, CfarIsmError> {
        if out.dim() != power.dim() {
            return Err(radar_ogm::Error::shape(
                "2-D OS-CFAR output mask",
                format!("{:?}", power.dim()),
                format!("{:?}", out.dim()),
            )
            .into());
        }
        check_power("2-D OS-CFAR input", power)?;
        let (rows, cols) = power.dim();
        let p = self.params;
        let (hr, ha) = (p.half_range(), p.half_azimuth());
        check_axis("2-D OS-CFAR input", "range", rows, hr, p.edge)?;
        check_axis("2-D OS-CFAR input", "azimuth", cols, ha, p.edge)?;
        let (prow, pcol) = (rows + 2 * hr, cols + 2 * ha);
        self.padded.resize(prow * pcol, 0.0);
        for (pr, dst) in self.padded.chunks_mut(pcol).enumerate() {
            let src = power.row(edge_index(pr as isize - hr as isize, rows, p.edge));
            for (pc, d) in dst.iter_mut().enumerate() {
                *d = src[edge_index(pc as isize - ha as isize, cols, p.edge)];
            }
        }
        let padded = &self.padded;
        let (alpha, rank) = (self.alpha, p.rank);
        let (gr, ga) = (p.guard_range, p.guard_azimuth);
        let (tr, ta) = (p.train_range, p.train_azimuth);
        let (wr, wa) = (2 * hr + 1, 2 * ha + 1);
        let total = wr * wa;
        let decide = |row: usize, col: usize| -> bool {
            let cut = padded[(row + hr) * pcol + col + ha];
            // Guard block (contains the CUT): counted in the window, so subtract it.
            let mut guard_count = 0;
            for g in 0..(2 * gr + 1) {
                let start = (row + tr + g) * pcol + col + ta;
                guard_count += count_below(&padded[start..start + 2 * ga + 1], alpha, cut);
            }
            // The training count is the window count minus the guard count; stop as soon as the
            // rows seen so far decide it either way (exact: both bounds are attained bounds).
            let needed = rank + guard_count;
            let mut count = 0usize;
            let mut remaining = total;
            for w in 0..wr {
                let start = (row + w) * pcol + col;
                count += count_below(&padded[start..start + wa], alpha, cut);
                remaining -= wa;
                if count >= needed {
                    return true;
                }
                if count + remaining < needed {
                    return false;
                }
            }
            count >= needed
        };
        // The same test for LANES adjacent CUTs of one row at once: for every window offset the
        // LANES training values are one contiguous load, so the compare-and-add runs across
        // lanes (SIMD) instead of along short window rows. Stops once every lane is decided.
        let decide_block = |row: usize, col: usize, out: &mut [bool]| {
            let centre = (row + hr) * pcol + col + ha;
            let Some(cut) = padded[centre..].first_chunk::<LANES>() else {
                return;
            };
            let mut guard = [0u32; LANES];
            for g in 0..(2 * gr + 1) {
                let base = (row + tr + g) * pcol + col + ta;
                for dc in 0..(2 * ga + 1) {
                    if let Some(x) = padded[base + dc..].first_chunk::<LANES>() {
                        for l in 0..LANES {
                            guard[l] += u32::from(alpha * x[l] < cut[l]);
                        }
                    }
                }
            }
            let mut needed = [0u32; LANES];
            for l in 0..LANES {
                needed[l] = guard[l] + rank as u32;
            }
            let mut count = [0u32; LANES];
            let mut remaining = total as u32;
            for w in 0..wr {
                let base = (row + w) * pcol + col;
                for dc in 0..wa {
                    if let Some(x) = padded[base + dc..].first_chunk::<LANES>() {
                        for l in 0..LANES {
                            count[l] += u32::from(alpha * x[l] < cut[l]);
                        }
                    }
                }
                remaining -= wa as u32;
                let mut undecided = false;
                for l in 0..LANES {
                    undecided |= count[l] < needed[l] && count[l] + remaining >= needed[l];
                }
                if !undecided {
                    break;
                }
            }
            for (o, (c, n)) in out.iter_mut().zip(count.iter().zip(&needed)) {
                *o = c >= n;
            }
        };
        let out = out.as_slice_mut().ok_or_else(|| {
            radar_ogm::Error::shape("2-D OS-CFAR output mask", "a standard-layout array", "a strided view")
        })?;
        let detections = out
            .par_chunks_mut(cols)
            .enumerate()
            .map(|(row, mask_row)| {
                let blocks = cols / LANES;
                for (b, chunk) in mask_row.chunks_exact_mut(LANES).enumerate() {
                    decide_block(row, b * LANES, chunk);
                }
                for (col, m) in mask_row.iter_mut().enumerate().skip(blocks * LANES) {
                    *m = decide(row, col);
                }
                mask_row.iter().filter(|&&m| m).count()
            })
            .sum();
        Ok(detections)
    }

    /// Convenience: detect into a new mask.
    pub fn detect(&mut self, power: ArrayView2<'_, f32>) -> Result<Array2<bool>, CfarIsmError> {
        let mut out = Array2::from_elem(power.dim(), false);
        self.detect_into(power, out.view_mut())?;
        Ok(out)
    }
}

/// Slow reference 2-D OS-CFAR: per cell, collect the N training values through the edge
/// mapping, **sort** them, take X_(k) and test fl(α·X_(k)) < CUT. Same validation as the fast
/// detector. For tests and the reference ladder only (O(N log N) per cell).
pub fn detect_2d_reference(params: &OsCfar2dParams, power: ArrayView2<'_, f32>) -> Result<Array2<bool>, CfarIsmError> {
    params.validate()?;
    check_power("2-D OS-CFAR input", power)?;
    let alpha = threshold_factor(params.training_cells(), params.rank, params.pfa)? as f32;
    let (rows, cols) = power.dim();
    let (hr, ha) = (params.half_range() as isize, params.half_azimuth() as isize);
    check_axis("2-D OS-CFAR input", "range", rows, hr as usize, params.edge)?;
    check_axis("2-D OS-CFAR input", "azimuth", cols, ha as usize, params.edge)?;
    let (gr, ga) = (params.guard_range as isize, params.guard_azimuth as isize);
    let mut out = Array2::from_elem((rows, cols), false);
    let mut training = Vec::with_capacity(params.training_cells());
    for r in 0..rows as isize {
        for c in 0..cols as isize {
            training.clear();
            for dr in -hr..=hr {
                for dc in -ha..=ha {
                    if dr.abs() <= gr && dc.abs() <= ga {
                        continue;
                    }
                    let rr = edge_index(r + dr, rows, params.edge);
                    let cc = edge_index(c + dc, cols, params.edge);
                    training.push(power[[rr, cc]]);
                }
            }
            training.sort_by(f32::total_cmp);
            let xk = training[params.rank - 1];
            out[[r as usize, c as usize]] = alpha * xk < power[[r as usize, c as usize]];
        }
    }
    Ok(out)
}

/// 1-D OS-CFAR plan along a profile (a Doppler power spectrum).
#[derive(Clone, Copy, Debug)]
pub struct OsCfar1d {
    params: OsCfar1dParams,
    alpha: f32,
}

impl OsCfar1d {
    /// Validate the parameters and solve for α.
    pub fn new(params: OsCfar1dParams) -> Result<Self, CfarIsmError> {
        params.validate()?;
        let alpha = threshold_factor(params.training_cells(), params.rank, params.pfa)? as f32;
        Ok(OsCfar1d { params, alpha })
    }
    /// The parameters.
    pub fn params(&self) -> &OsCfar1dParams {
        &self.params
    }
    /// The threshold factor α (on power).
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Check that a profile of length `n` fits the window.
    pub fn check_len(&self, n: usize) -> Result<(), CfarIsmError> {
        check_axis("1-D OS-CFAR profile", "profile", n, self.params.half_window(), self.params.edge)
    }

    /// Whether bin `i` of a profile of length `n` (values by `power(j)`, ≥ 0) is a detection.
    /// The caller has checked the length with [`check_len`](Self::check_len).
    #[inline]
    fn decide_by(&self, n: usize, i: usize, power: &impl Fn(usize) -> f32) -> bool {
        let (t, g) = (self.params.train_each_side as isize, self.params.guard_each_side as isize);
        let cut = power(i);
        let mut count = 0usize;
        for o in (g + 1)..=(g + t) {
            count += usize::from(self.alpha * power(edge_index(i as isize - o, n, self.params.edge)) < cut);
            count += usize::from(self.alpha * power(edge_index(i as isize + o, n, self.params.edge)) < cut);
        }
        count >= self.params.rank
    }

    /// Whether any bin of the profile given by `power(j)`, j < n, is a detection (stops at the
    /// first). Errors if the profile is too short for the window.
    pub fn any_detection_by(&self, n: usize, power: impl Fn(usize) -> f32) -> Result<bool, CfarIsmError> {
        self.check_len(n)?;
        Ok((0..n).any(|i| self.decide_by(n, i, &power)))
    }

    /// Call `hit(j)` for every detected bin of the profile given by `power(j)`, j < n.
    pub fn detect_by(
        &self,
        n: usize,
        power: impl Fn(usize) -> f32,
        mut hit: impl FnMut(usize),
    ) -> Result<usize, CfarIsmError> {
        self.check_len(n)?;
        let mut count = 0;
        for i in 0..n {
            if self.decide_by(n, i, &power) {
                hit(i);
                count += 1;
            }
        }
        Ok(count)
    }

    /// Detect on a power profile (finite, ≥ 0) into a caller-owned mask of the same length.
    /// Returns the number of detections.
    pub fn detect_into(&self, profile: &[f32], out: &mut [bool]) -> Result<usize, CfarIsmError> {
        if out.len() != profile.len() {
            return Err(radar_ogm::Error::shape("1-D OS-CFAR output mask", profile.len(), out.len()).into());
        }
        if let Some(i) = profile.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(bad_value(
                "1-D OS-CFAR profile power".into(),
                format!("bin {i}"),
                profile[i],
                "power must be ≥ 0",
            ));
        }
        out.fill(false);
        self.detect_by(profile.len(), |j| profile[j], |j| out[j] = true)
    }
}

/// Slow reference 1-D OS-CFAR: pad the profile explicitly (as `np.pad` would), then per bin
/// sort the training values and test fl(α·X_(k)) < CUT.
pub fn detect_1d_reference(params: &OsCfar1dParams, profile: &[f32]) -> Result<Vec<bool>, CfarIsmError> {
    let detector = OsCfar1d::new(*params)?;
    detector.check_len(profile.len())?;
    let n = profile.len();
    let h = params.half_window();
    let padded: Vec<f32> =
        (0..n + 2 * h).map(|p| profile[edge_index(p as isize - h as isize, n, params.edge)]).collect();
    let mut out = vec![false; n];
    let mut training = Vec::with_capacity(params.training_cells());
    for (i, o) in out.iter_mut().enumerate() {
        training.clear();
        let centre = i + h;
        for off in (params.guard_each_side + 1)..=h {
            training.push(padded[centre - off]);
            training.push(padded[centre + off]);
        }
        training.sort_by(f32::total_cmp);
        *o = detector.alpha() * training[params.rank - 1] < padded[centre];
    }
    Ok(out)
}

/// Integrate an (R, D, A) magnitude cube over Doppler into a (R, A) power map (caller-owned;
/// reshaped if needed). Errors unless the cube is in standard (row-major) layout.
pub fn doppler_integrate_into(
    cube: ArrayView3<'_, f32>,
    integration: DopplerIntegration,
    out: &mut Array2<f32>,
) -> Result<(), CfarIsmError> {
    let (r, d, a) = cube.dim();
    if r == 0 || d == 0 || a == 0 {
        return Err(CfarIsmError::InputTooSmall {
            what: "(R, D, A) cube".into(),
            reason: format!("every axis must be non-empty, got {:?}", (r, d, a)),
        });
    }
    if out.dim() != (r, a) || !out.is_standard_layout() {
        *out = Array2::zeros((r, a));
    }
    let data = standard_slice(&cube)?;
    let dst = out
        .as_slice_mut()
        .ok_or_else(|| radar_ogm::Error::shape("power map buffer", "a standard-layout array", "a strided view"))?;
    dst.par_chunks_mut(a).enumerate().for_each(|(range_bin, row)| {
        row.fill(0.0);
        let plane = &data[range_bin * d * a..(range_bin + 1) * d * a];
        match integration {
            DopplerIntegration::PowerSum => {
                for spectrum in plane.chunks_exact(a) {
                    row.iter_mut().zip(spectrum).for_each(|(m, &v)| *m += v * v);
                }
            }
            DopplerIntegration::SquaredMagnitudeSum => {
                for spectrum in plane.chunks_exact(a) {
                    row.iter_mut().zip(spectrum).for_each(|(m, &v)| *m += v);
                }
                row.iter_mut().for_each(|m| *m *= *m);
            }
        }
    });
    Ok(())
}

fn standard_slice<'a>(cube: &'a ArrayView3<'_, f32>) -> Result<&'a [f32], CfarIsmError> {
    cube.as_slice().ok_or_else(|| {
        radar_ogm::Error::shape("(R, D, A) cube", "a standard-layout (row-major) array", "a strided view").into()
    })
}

/// The two-stage detector on an (R, D, A) magnitude cube (an [`RdaCube`](radar_ogm::RdaCube)'s
/// `view()`, or any standard-layout array of that axis order): 2-D OS-CFAR on the Doppler-integrated
/// power map gives candidate (range, azimuth) cells; a candidate is confirmed when the 1-D
/// OS-CFAR along its Doppler power spectrum |X(r, ·, a)|² detects at least one bin.
#[derive(Clone, Debug)]
pub struct TwoStageDetector {
    range_azimuth: OsCfar2d,
    doppler: OsCfar1d,
    integration: DopplerIntegration,
    power: Array2<f32>,
    candidates: Array2<bool>,
}

impl TwoStageDetector {
    /// Build both stages.
    pub fn new(
        range_azimuth: OsCfar2dParams,
        doppler: OsCfar1dParams,
        integration: DopplerIntegration,
    ) -> Result<Self, CfarIsmError> {
        Ok(TwoStageDetector {
            range_azimuth: OsCfar2d::new(range_azimuth)?,
            doppler: OsCfar1d::new(doppler)?,
            integration,
            power: Array2::zeros((0, 0)),
            candidates: Array2::from_elem((0, 0), false),
        })
    }
    /// The 2-D stage.
    pub fn range_azimuth(&self) -> &OsCfar2d {
        &self.range_azimuth
    }
    /// The Doppler stage.
    pub fn doppler(&self) -> &OsCfar1d {
        &self.doppler
    }
    /// The candidate mask (R, A) of the last call.
    pub fn candidates(&self) -> ArrayView2<'_, bool> {
        self.candidates.view()
    }
    /// The Doppler-integrated power map (R, A) of the last call.
    pub fn power_map(&self) -> ArrayView2<'_, f32> {
        self.power.view()
    }

    fn first_stage(&mut self, cube: ArrayView3<'_, f32>) -> Result<(), CfarIsmError> {
        let (r, d, a) = cube.dim();
        self.doppler.check_len(d)?;
        check_cube(cube)?;
        doppler_integrate_into(cube, self.integration, &mut self.power)?;
        if self.candidates.dim() != (r, a) {
            self.candidates = Array2::from_elem((r, a), false);
        }
        self.range_azimuth.detect_into(self.power.view(), self.candidates.view_mut())?;
        Ok(())
    }

    /// Per azimuth column, the nearest confirmed detection's range bin, or R if none, into a
    /// caller-owned slice of length A. The Doppler stage runs on candidates in range order and
    /// stops at the first confirmed one per column (cells behind it cannot change the result).
    pub fn first_hits_into(&mut self, cube: ArrayView3<'_, f32>, first_hits: &mut [usize]) -> Result<(), CfarIsmError> {
        let (r, d, a) = cube.dim();
        if first_hits.len() != a {
            return Err(radar_ogm::Error::shape("first-hit buffer", a, first_hits.len()).into());
        }
        self.first_stage(cube)?;
        let data = standard_slice(&cube)?;
        let candidates = &self.candidates;
        let doppler = &self.doppler;
        first_hits.par_iter_mut().enumerate().for_each(|(col, hit)| {
            *hit = (0..r)
                .find(|&row| {
                    candidates[[row, col]]
                        && doppler
                            .any_detection_by(d, |k| {
                                let v = data[(row * d + k) * a + col];
                                v * v
                            })
                            .unwrap_or(false)
                })
                .unwrap_or(r);
        });
        Ok(())
    }

    /// The confirmed detection mask D_t(r, θ) (R, A) into a caller-owned mask.
    pub fn detect_mask_into(
        &mut self,
        cube: ArrayView3<'_, f32>,
        mut out: ArrayViewMut2<'_, bool>,
    ) -> Result<usize, CfarIsmError> {
        let (r, d, a) = cube.dim();
        if out.dim() != (r, a) {
            return Err(
                radar_ogm::Error::shape("detection mask", format!("{:?}", (r, a)), format!("{:?}", out.dim())).into()
            );
        }
        self.first_stage(cube)?;
        let data = standard_slice(&cube)?;
        let mut count = 0;
        for ((row, col), m) in out.indexed_iter_mut() {
            *m = self.candidates[[row, col]]
                && self.doppler.any_detection_by(d, |k| {
                    let v = data[(row * d + k) * a + col];
                    v * v
                })?;
            count += usize::from(*m);
        }
        Ok(count)
    }

    /// Every (range, Doppler, azimuth) detection: one triple per detected Doppler bin of each
    /// candidate cell (so one cell can give several), in (range, azimuth, Doppler) order.
    pub fn detections(&mut self, cube: ArrayView3<'_, f32>) -> Result<Vec<[usize; 3]>, CfarIsmError> {
        let (r, d, a) = cube.dim();
        self.first_stage(cube)?;
        let data = standard_slice(&cube)?;
        let mut found = Vec::new();
        for row in 0..r {
            for col in 0..a {
                if self.candidates[[row, col]] {
                    self.doppler.detect_by(
                        d,
                        |k| {
                            let v = data[(row * d + k) * a + col];
                            v * v
                        },
                        |k| found.push([row, k, col]),
                    )?;
                }
            }
        }
        Ok(found)
    }
}

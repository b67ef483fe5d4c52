//! Cube-level synthesis: each scatterer as the chain's separable point-spread function,
//! summed coherently per range row, plus complex Gaussian noise, then magnitude.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use num_complex::{Complex32, Complex64};
use rand::Rng;
use rayon::prelude::*;
use std::cell::RefCell;
use std::f64::consts::TAU;

use radar_ogm::cube::RdaCube;

use super::kernel::{cyclic_runs, AxisKernel};
use super::model::RadarModel;
use super::noise::Xoshiro256pp;
use super::plan::Prepared;
use super::RadarError;
use crate::scatterer::Scatterer;

/// Per-thread row buffers.
#[derive(Default)]
struct RowScratch {
    re: Vec<f32>,
    im: Vec<f32>,
    /// Array-domain accumulator (D × M) and which Doppler bins it holds signal in.
    z: Vec<Complex32>,
    touched: Vec<bool>,
    /// Chain-filtered noise of the row (D × A) and the azimuth FFT's buffers.
    noise: Vec<Complex32>,
    line: Vec<Complex32>,
    fft_scratch: Vec<Complex32>,
}

thread_local! {
    /// One complex (D × A) row accumulator per worker thread, reused across rows and frames.
    static ROW_SCRATCH: RefCell<RowScratch> = RefCell::new(RowScratch::default());
}

/// Fill `out` with the kernel over `len` lattice positions from `lo` around the tone at `c`.
fn fill_kernel(kernel: &AxisKernel, lo: i64, len: usize, c: f64, out: &mut [Complex32]) {
    kernel.fill(lo, len, c, out);
}

impl RadarModel {
    /// Synthesise the RDA cube of a scatterer list directly at cube level (module docs:
    /// chain PSF with TDM Doppler folding, coherent sum, complex Gaussian noise of the std the
    /// ADC noise has after the chain, then magnitude). `cube` must have the geometry's shape;
    /// it is overwritten. Deterministic for a given `rng` state (one `u64` is drawn).
    pub fn synthesize_cube(
        &mut self,
        scatterers: &[Scatterer],
        rng: &mut impl Rng,
        cube: &mut RdaCube,
    ) -> Result<(), RadarError> {
        cube.check_geometry(&self.geometry)?;
        let seed: u64 = rng.gen();
        let (nr_out, nd_out, na_out) = self.geometry.cube_shape();
        let cutoff = self.params.psf_noise_cutoff * self.cube_noise_std;
        let (rk, dk, ak) = (&self.range_kernel, &self.doppler_kernel, &self.azimuth_kernel);
        let (lr, ld, la) = (rk.win_len(rk.h_cap()), dk.win_len(dk.h_cap()), ak.win_len(ak.h_cap()));

        // 1. Validate and project (sequential: cheap, and the error names the first bad one).
        let mut projections = std::mem::take(&mut self.plan.projections);
        projections.clear();
        for (i, s) in scatterers.iter().enumerate() {
            match self.project(i, s) {
                Ok(Some(p)) => projections.push(p),
                Ok(None) => {}
                Err(e) => {
                    self.plan.projections = projections;
                    return Err(e);
                }
            }
        }
        projections.extend(self.sensor_projections());
        // 1b. Weak scatterers (array mode): coherent sum into their nearest (row, Doppler)
        // accumulator; the strong ones stay in `projections`, in list order.
        let (hr0, hd0, ha0) = (rk.peak(), dk.peak(), ak.peak());
        let scale = 1.0 / (self.sensor.range_fft_size as f64 * self.sensor.doppler_fft_size as f64);
        let d = self.sensor.element_spacing_wavelengths;
        let ula_origin = self.ula_origin;
        let weak_peak = self.params.weak_aggregation_threshold * self.cube_noise_std;
        // (range bin m, crop start, Doppler centre bin, Doppler bin m/s): `RadarModel::lattice`.
        let lattice = (
            self.range_fft_bin_m,
            self.sensor.range_crop.start as f64,
            (self.sensor.doppler_fft_size / 2) as f64,
            self.sensor.doppler_bin_mps(),
        );
        let plan = &mut self.plan;
        plan.agg_cells.clear();
        if plan.array_mode && weak_peak > 0.0 {
            // Linear-phase terms of the kernels per bin of offset: W(k − c) = W(k − c*)·
            // e^{jπ(c − c*)(M − 1)/N} up to the envelope, so the snapped sum keeps each phase.
            let range_phase = std::f64::consts::PI * (rk.window_len() - 1.0) / rk.n_fft() as f64;
            let doppler_phase = std::f64::consts::PI * (dk.window_len() - 1.0) / dk.n_fft() as f64;
            let n_doppler = self.sensor.doppler_fft_size as i64;
            let n_az = self.sensor.azimuth_fft_size as f64;
            let m = plan.ula_len;
            let mut kept = 0;
            for i in 0..projections.len() {
                let pr = projections[i];
                let amp_abs = pr.amplitude * scale;
                let rho = pr.range_m / lattice.0 - lattice.1;
                let beta = lattice.2 + pr.radial_velocity / lattice.3;
                let alpha = self.geometry.fractional_azimuth_bin_of_sin(pr.dir_y);
                let (r_star, d_star) = (rho.round(), beta.round());
                let d_fold = (d_star as i64).rem_euclid(n_doppler);
                let weak = amp_abs * hr0 * hd0 * ha0 < weak_peak
                    && r_star >= 0.0
                    && (r_star as usize) < nr_out
                    && (d_fold as usize) < nd_out;
                if !weak {
                    projections[kept] = pr;
                    kept += 1;
                    continue;
                }
                let cell = r_star as usize * nd_out + d_fold as usize;
                let slot = &mut plan.agg_slot[cell];
                if *slot == u32::MAX {
                    *slot = plan.agg_cells.len() as u32;
                    plan.agg_cells.push(cell as u32);
                }
                let amp = Complex64::from_polar(
                    amp_abs,
                    pr.phase - TAU * (d * ula_origin * pr.dir_y).rem_euclid(1.0)
                        + range_phase * (rho - r_star)
                        + doppler_phase * (beta - d_star),
                );
                // Element phasors w[p]·e^{j2παp/N} by recurrence (exact azimuth).
                let step = Complex64::from_polar(1.0, TAU * (alpha / n_az).rem_euclid(1.0));
                let mut z = amp;
                for (acc, w) in plan.agg_sum[cell * m..(cell + 1) * m].iter_mut().zip(&plan.array_window) {
                    *acc += z * *w;
                    z *= step;
                }
            }
            projections.truncate(kept);
        }
        plan.projections = projections;
        let n_strong = plan.projections.len();
        let count = n_strong + plan.agg_cells.len();
        plan.prepared.resize(count, Prepared::default());
        plan.range_k.resize(count * lr, Complex32::default());
        plan.doppler_k.resize(count * ld, Complex32::default());
        plan.azimuth_k.resize(count * la, Complex32::default());
        plan.azimuth_re.resize(count * la, 0.0);
        plan.azimuth_im.resize(count * la, 0.0);
        let array_mode = plan.array_mode;
        let arr_stride = if array_mode { plan.ula_len } else { 1 };
        plan.array_v.resize(count * arr_stride, Complex32::default());
        let array_window = &plan.array_window;
        let n_az_f = self.sensor.azimuth_fft_size as f64;

        // 2. Per scatterer: fractional bins, window widths and the three kernels (parallel).
        let geometry = &self.geometry;
        let range_fft_bin = self.range_fft_bin_m;
        let crop = self.sensor.range_crop.start as f64;
        let half_doppler = (self.sensor.doppler_fft_size / 2) as f64;
        let doppler_bin = self.sensor.doppler_bin_mps();
        let (projections, agg_cells, agg_sum) = (&plan.projections, &plan.agg_cells, &plan.agg_sum);
        let m_ula = plan.ula_len;
        plan.prepared
            .par_iter_mut()
            .enumerate()
            .zip(plan.range_k.par_chunks_mut(lr))
            .zip(plan.doppler_k.par_chunks_mut(ld))
            .zip(plan.azimuth_k.par_chunks_mut(la))
            .zip(plan.azimuth_re.par_chunks_mut(la).zip(plan.azimuth_im.par_chunks_mut(la)))
            .zip(plan.array_v.par_chunks_mut(arr_stride))
            .for_each(|((((((i, prep), kr), kd), ka), (ka_re, ka_im)), arr)| {
                if i >= n_strong {
                    // An aggregate of weak scatterers: unit amplitude, its element sums as the
                    // array vector, range and Doppler PSFs centred on its cell.
                    let cell = agg_cells[i - n_strong] as usize;
                    let (row, bin) = (cell / nd_out, cell % nd_out);
                    let sums = &agg_sum[cell * m_ula..(cell + 1) * m_ula];
                    // Σ|V_p| bounds the azimuth DFT as Σw = H_a(0) bounds one scatterer's.
                    let amp_abs = sums.iter().map(|z| z.norm()).sum::<f64>() / ha0;
                    for (v, z) in arr.iter_mut().zip(sums) {
                        *v = Complex32::new(z.re as f32, z.im as f32);
                    }
                    let peak = amp_abs * hr0 * hd0 * ha0;
                    let hr = rk.half_width(peak, cutoff);
                    let hd = dk.half_width(peak, cutoff);
                    let r_lo = row as i64 - hr as i64;
                    fill_kernel(rk, r_lo, rk.win_len(hr), row as f64, kr);
                    fill_kernel(dk, bin as i64 - hd as i64, dk.win_len(hd), bin as f64, kd);
                    *prep = Prepared {
                        amp: Complex32::new(1.0, 0.0),
                        peak_rest_rd: (amp_abs * hd0 * ha0) as f32,
                        peak_rest_a: (amp_abs * ha0) as f32,
                        r_lo,
                        r_len: rk.win_len(hr) as u32,
                        d_star: bin as i64,
                        hd: hd as u32,
                        a_star: 0,
                        ha: 0,
                    };
                    return;
                }
                let pr = &projections[i];
                let rho = pr.range_m / range_fft_bin - crop;
                let beta = half_doppler + pr.radial_velocity / doppler_bin;
                let alpha = geometry.fractional_azimuth_bin_of_sin(pr.dir_y);
                let amp = Complex64::from_polar(
                    pr.amplitude * scale,
                    pr.phase - TAU * (d * ula_origin * pr.dir_y).rem_euclid(1.0),
                );
                let amp_abs = amp.norm();
                let peak = amp_abs * hr0 * hd0 * ha0;
                let hr = rk.half_width(peak, cutoff);
                let hd = dk.half_width(peak, cutoff);
                let ha = ak.half_width(peak, cutoff);
                let (r_star, d_star, a_star) = (rho.round() as i64, beta.round() as i64, alpha.round() as i64);
                let r_lo = r_star - hr as i64;
                fill_kernel(rk, r_lo, rk.win_len(hr), rho, kr);
                fill_kernel(dk, d_star - hd as i64, dk.win_len(hd), beta, kd);
                if array_mode {
                    // w[p]·e^{j2παp/N}, the phase reduced to one turn before the trigonometry.
                    for (p, (v, w)) in arr.iter_mut().zip(array_window).enumerate() {
                        let cycles = (alpha * p as f64 / n_az_f).rem_euclid(1.0);
                        let z = *w * Complex64::from_polar(1.0, TAU * cycles);
                        *v = Complex32::new(z.re as f32, z.im as f32);
                    }
                } else {
                    fill_kernel(ak, a_star - ha as i64, ak.win_len(ha), alpha, ka);
                    for ((z, re), im) in ka.iter().zip(ka_re.iter_mut()).zip(ka_im.iter_mut()).take(ak.win_len(ha)) {
                        *re = z.re;
                        *im = z.im;
                    }
                }
                *prep = Prepared {
                    amp: Complex32::new(amp.re as f32, amp.im as f32),
                    peak_rest_rd: (amp_abs * hd0 * ha0) as f32,
                    peak_rest_a: (amp_abs * ha0) as f32,
                    r_lo,
                    r_len: rk.win_len(hr) as u32,
                    d_star,
                    hd: hd as u32,
                    a_star,
                    ha: ha as u32,
                };
            });

        // Empty the accumulators for the next frame (only the occupied cells).
        let m_ula = self.plan.ula_len;
        let plan = &mut self.plan;
        for &cell in &plan.agg_cells {
            let cell = cell as usize;
            plan.agg_slot[cell] = u32::MAX;
            plan.agg_sum[cell * m_ula..(cell + 1) * m_ula].iter_mut().for_each(|z| *z = Complex64::default());
        }

        // 3. Row index (counting sort): which scatterers touch which row, in list order.
        let n_range = self.sensor.range_fft_size;
        plan.row_fill.iter_mut().for_each(|c| *c = 0);
        for p in &plan.prepared {
            cyclic_runs(p.r_lo, p.r_len as usize, n_range, nr_out, |o, _, l| {
                for c in &mut plan.row_fill[o..o + l] {
                    *c += 1;
                }
            });
        }
        plan.row_start[0] = 0;
        for r in 0..nr_out {
            plan.row_start[r + 1] = plan.row_start[r] + plan.row_fill[r];
            plan.row_fill[r] = plan.row_start[r];
        }
        plan.entries.resize(plan.row_start[nr_out] as usize, (0, 0));
        for (s, p) in plan.prepared.iter().enumerate() {
            cyclic_runs(p.r_lo, p.r_len as usize, n_range, nr_out, |o, off, l| {
                for (i, row) in (o..o + l).enumerate() {
                    let slot = &mut plan.row_fill[row];
                    plan.entries[*slot as usize] = (s as u32, (off + i) as u32);
                    *slot += 1;
                }
            });
        }

        // 4. Rows in parallel: coherent sum, noise, magnitude.
        let sigma = self.cube_noise_std as f32;
        let chain = sigma > 0.0 && self.params.noise_model == super::params::NoiseModel::Chain;
        if chain {
            self.chain_noise.prepare(seed, self.params.noise_std_adc as f32, &self.plan.noise);
        }
        let chain_noise = &self.chain_noise;
        let azimuth_error = self.azimuth_error.as_ref();
        let tables = &self.plan.noise;
        let row_len = nd_out * na_out;
        let (n_doppler, n_azimuth) = (self.sensor.doppler_fft_size, self.sensor.azimuth_fft_size);
        let plan = &self.plan;
        let cutoff32 = cutoff;
        cube.as_slice_mut().par_chunks_mut(row_len).enumerate().for_each(|(row, out)| {
            ROW_SCRATCH.with(|cell| {
                let mut guard = cell.borrow_mut();
                let RowScratch { re: acc_re, im: acc_im, z: arr_acc, touched, noise, line, fft_scratch } = &mut *guard;
                acc_re.clear();
                acc_re.resize(row_len, 0.0);
                acc_im.clear();
                acc_im.resize(row_len, 0.0);
                let m = plan.ula_len;
                if array_mode {
                    arr_acc.clear();
                    arr_acc.resize(nd_out * m, Complex32::new(0.0, 0.0));
                    touched.clear();
                    touched.resize(nd_out, false);
                }
                let lo = plan.row_start[row] as usize;
                let hi = plan.row_start[row + 1] as usize;
                for &(s, k_idx) in &plan.entries[lo..hi] {
                    let p = &plan.prepared[s as usize];
                    let s = s as usize;
                    let krv = plan.range_k[s * lr + k_idx as usize];
                    let base = p.amp * krv;
                    let kr_abs = krv.norm() as f64;
                    let hd = dk.half_width(p.peak_rest_rd as f64 * kr_abs, cutoff32).min(p.hd as usize);
                    let kd_row = &plan.doppler_k[s * ld + (p.hd as usize - hd)..];
                    let (kre_all, kim_all) = (&plan.azimuth_re[s * la..], &plan.azimuth_im[s * la..]);
                    if array_mode {
                        let v = &plan.array_v[s * m..(s + 1) * m];
                        cyclic_runs(p.d_star - hd as i64, dk.win_len(hd), n_doppler, nd_out, |b0, off, l| {
                            for i in 0..l {
                                let c2 = base * kd_row[off + i];
                                for (z, vp) in arr_acc[(b0 + i) * m..(b0 + i + 1) * m].iter_mut().zip(v) {
                                    *z += c2 * vp;
                                }
                                touched[b0 + i] = true;
                            }
                        });
                        continue;
                    }
                    cyclic_runs(p.d_star - hd as i64, dk.win_len(hd), n_doppler, nd_out, |b0, off, l| {
                        for i in 0..l {
                            let kdv = kd_row[off + i];
                            let c2 = base * kdv;
                            let local = p.peak_rest_a as f64 * kr_abs * kdv.norm() as f64;
                            let ha = ak.half_width(local, cutoff32).min(p.ha as usize);
                            let shift = p.ha as usize - ha;
                            let (kre_row, kim_row) = (&kre_all[shift..], &kim_all[shift..]);
                            let cells = (b0 + i) * na_out..(b0 + i + 1) * na_out;
                            let (are_row, aim_row) = (&mut acc_re[cells.clone()], &mut acc_im[cells]);
                            let (cr, ci) = (c2.re, c2.im);
                            cyclic_runs(p.a_star - ha as i64, ak.win_len(ha), n_azimuth, na_out, |a0, aoff, al| {
                                let (ar, ai) = (&mut are_row[a0..a0 + al], &mut aim_row[a0..a0 + al]);
                                let (kr, ki) = (&kre_row[aoff..aoff + al], &kim_row[aoff..aoff + al]);
                                for ((a_re, a_im), (&k_re, &k_im)) in
                                    ar.iter_mut().zip(ai.iter_mut()).zip(kr.iter().zip(ki))
                                {
                                    *a_re += cr * k_re - ci * k_im;
                                    *a_im += cr * k_im + ci * k_re;
                                }
                            });
                        }
                    });
                }
                if array_mode {
                    // One M-point DFT per touched Doppler bin gives every column.
                    for b in (0..nd_out).filter(|&b| touched[b]) {
                        let zb = &arr_acc[b * m..(b + 1) * m];
                        for col in 0..na_out {
                            let (tr, ti) =
                                (&plan.twiddle_re[col * m..(col + 1) * m], &plan.twiddle_im[col * m..(col + 1) * m]);
                            let (mut sr, mut si) = (0.0f32, 0.0f32);
                            for ((z, &t_re), &t_im) in zb.iter().zip(tr).zip(ti) {
                                sr += z.re * t_re - z.im * t_im;
                                si += z.re * t_im + z.im * t_re;
                            }
                            acc_re[b * na_out + col] = sr;
                            acc_im[b * na_out + col] = si;
                        }
                    }
                }
                if let Some(err) = azimuth_error {
                    // Channel errors of the closed-form azimuth path, per Doppler bin with
                    // signal strong enough for the error term to clear the PSF cutoff.
                    let n = err.forward.len();
                    let m = err.weight.len().min(n);
                    for b in 0..nd_out {
                        let cells = b * na_out..(b + 1) * na_out;
                        let peak2 = acc_re[cells.clone()]
                            .iter()
                            .zip(&acc_im[cells.clone()])
                            .fold(0f32, |a, (&r, &i)| a.max(r * r + i * i));
                        if (peak2 as f64).sqrt() * err.level <= cutoff32 {
                            continue;
                        }
                        line.clear();
                        line.extend(
                            acc_re[cells.clone()]
                                .iter()
                                .zip(&acc_im[cells.clone()])
                                .map(|(&r, &i)| Complex32::new(r, i)),
                        );
                        line.resize(n, Complex32::default());
                        let need = err.inverse.get_inplace_scratch_len().max(err.forward.get_inplace_scratch_len());
                        if fft_scratch.len() < need {
                            fft_scratch.resize(need, Complex32::default());
                        }
                        err.inverse.process_with_scratch(line, fft_scratch);
                        for (p, z) in line.iter_mut().enumerate() {
                            *z = if p < m { *z * err.weight[p] } else { Complex32::default() };
                        }
                        err.forward.process_with_scratch(line, fft_scratch);
                        for ((r, i), z) in
                            acc_re[cells.clone()].iter_mut().zip(acc_im[cells].iter_mut()).zip(line.iter())
                        {
                            *r += z.re;
                            *i += z.im;
                        }
                    }
                }
                if chain {
                    noise.resize(row_len, Complex32::default());
                    chain_noise.row_into(row, noise, line, fft_scratch);
                    for (((o, &zr), &zi), n) in out.iter_mut().zip(acc_re.iter()).zip(acc_im.iter()).zip(noise.iter()) {
                        *o = (Complex32::new(zr, zi) + n).norm();
                    }
                } else if sigma > 0.0 {
                    // One draw per cell, whether or not the cell holds signal, so the stream
                    // (and the bytes) depend only on (seed, row).
                    let mut r = Xoshiro256pp::new(seed, row as u64);
                    for ((o, &zr), &zi) in out.iter_mut().zip(acc_re.iter()).zip(acc_im.iter()) {
                        let z = Complex32::new(zr, zi);
                        let bits = r.next_u64();
                        let rho = sigma * tables.rayleigh((bits >> 32) as u32);
                        *o = if z.re == 0.0 && z.im == 0.0 {
                            rho
                        } else {
                            let (c, s) = tables.phase(bits as u32);
                            (z + Complex32::new(rho * c, rho * s)).norm()
                        };
                    }
                } else {
                    for ((o, &zr), &zi) in out.iter_mut().zip(acc_re.iter()).zip(acc_im.iter()) {
                        *o = zr.hypot(zi);
                    }
                }
            });
        });
        Ok(())
    }

    /// The complex, noise-free cube (R, D, A), row-major, whose magnitude
    /// [`synthesize_cube`](Self::synthesize_cube) gives without noise — every scatterer with
    /// its full capped PSF window (no noise-relative truncation). For validating phases and
    /// the coherent sum against a reference chain; slow and allocating.
    pub fn synthesize_complex_cube(&self, scatterers: &[Scatterer]) -> Result<Vec<Complex32>, RadarError> {
        self.splat_complex(scatterers)
    }

    fn splat_complex(&self, scatterers: &[Scatterer]) -> Result<Vec<Complex32>, RadarError> {
        let (nr_out, nd_out, na_out) = self.geometry.cube_shape();
        let mut out = vec![Complex32::new(0.0, 0.0); nr_out * nd_out * na_out];
        let scale = 1.0 / (self.sensor.range_fft_size as f64 * self.sensor.doppler_fft_size as f64);
        let d = self.sensor.element_spacing_wavelengths;
        let (rk, dk, ak) = (&self.range_kernel, &self.doppler_kernel, &self.azimuth_kernel);
        for (i, s) in scatterers.iter().enumerate() {
            let Some(pr) = self.project(i, s)? else { continue };
            let (rho, beta, alpha) = self.lattice(&pr);
            let amp = Complex64::from_polar(
                pr.amplitude * scale,
                pr.phase - TAU * (d * self.ula_origin * pr.dir_y).rem_euclid(1.0),
            );
            let (hr, hd, ha) = (rk.h_cap(), dk.h_cap(), ak.h_cap());
            let (r_lo, d_lo, a_lo) =
                (rho.round() as i64 - hr as i64, beta.round() as i64 - hd as i64, alpha.round() as i64 - ha as i64);
            let mut kr = vec![Complex32::default(); rk.win_len(hr)];
            let mut kd = vec![Complex32::default(); dk.win_len(hd)];
            let mut ka = vec![Complex32::default(); ak.win_len(ha)];
            fill_kernel(rk, r_lo, kr.len(), rho, &mut kr);
            fill_kernel(dk, d_lo, kd.len(), beta, &mut kd);
            fill_kernel(ak, a_lo, ka.len(), alpha, &mut ka);
            let amp = Complex32::new(amp.re as f32, amp.im as f32);
            cyclic_runs(r_lo, kr.len(), rk.n_fft(), nr_out, |r0, roff, rl| {
                for ri in 0..rl {
                    let base = amp * kr[roff + ri];
                    cyclic_runs(d_lo, kd.len(), dk.n_fft(), nd_out, |b0, boff, bl| {
                        for bi in 0..bl {
                            let c2 = base * kd[boff + bi];
                            let row = ((r0 + ri) * nd_out + b0 + bi) * na_out;
                            cyclic_runs(a_lo, ka.len(), ak.n_fft(), na_out, |a0, aoff, al| {
                                for ai in 0..al {
                                    out[row + a0 + ai] += c2 * ka[aoff + ai];
                                }
                            });
                        }
                    });
                }
            });
        }
        Ok(out)
    }
}

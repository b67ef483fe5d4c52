//! Cube-level synthesis: each scatterer as the chain's separable point-spread function,
//! summed coherently per range row, plus complex Gaussian noise, then magnitude.

use num_complex::{Complex32, Complex64};
use rand::Rng;
use rayon::prelude::*;
use std::cell::RefCell;
use std::f64::consts::TAU;

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::PolarGeometry;

use super::kernel::{cyclic_runs, AxisKernel};
use super::model::{Projection, RadarModel};
use super::noise::{NoiseTables, Xoshiro256pp};
use super::RadarError;
use crate::scatterer::Scatterer;

/// One scatterer, ready to be splatted.
#[derive(Clone, Copy, Debug, Default)]
struct Prepared {
    /// Complex amplitude in the cube up to the three kernels: A·e^{jφ₀}·e^{−j2πd·p₀·u}/(N_r·N_d).
    amp: Complex32,
    /// |amp|·H_d(0)·H_a(0): the peak an on-grid range kernel value is multiplied by.
    peak_rest_rd: f32,
    /// |amp|·H_a(0).
    peak_rest_a: f32,
    /// Range window: first lattice position and length.
    r_lo: i64,
    r_len: u32,
    /// Doppler: nearest lattice bin and the stored half-width (kernel index 0 ↔ d_star − hd).
    d_star: i64,
    hd: u32,
    /// Azimuth: nearest lattice column and the stored half-width.
    a_star: i64,
    ha: u32,
}

/// Per-frame buffers of the cube synthesis (grown once, reused).
#[derive(Debug)]
pub(crate) struct CubePlan {
    projections: Vec<Projection>,
    prepared: Vec<Prepared>,
    range_k: Vec<Complex32>,
    doppler_k: Vec<Complex32>,
    azimuth_k: Vec<Complex32>,
    row_start: Vec<u32>,
    row_fill: Vec<u32>,
    /// (scatterer, range-kernel index) per touched row, grouped by row.
    entries: Vec<(u32, u32)>,
    noise: NoiseTables,
}

impl CubePlan {
    pub(crate) fn new(geometry: &PolarGeometry) -> Self {
        CubePlan {
            row_start: vec![0; geometry.range_bins() + 1],
            row_fill: vec![0; geometry.range_bins()],
            projections: Vec::new(),
            prepared: Vec::new(),
            range_k: Vec::new(),
            doppler_k: Vec::new(),
            azimuth_k: Vec::new(),
            entries: Vec::new(),
            noise: NoiseTables::new(),
        }
    }
}

thread_local! {
    /// One complex (D × A) row accumulator per worker thread, reused across rows and frames.
    static ROW_SCRATCH: RefCell<Vec<Complex32>> = const { RefCell::new(Vec::new()) };
}

/// Fill `out` with the kernel over `len` lattice positions from `lo` around the tone at `c`.
fn fill_kernel(kernel: &AxisKernel, lo: i64, len: usize, c: f64, out: &mut [Complex32]) {
    for (i, o) in out.iter_mut().take(len).enumerate() {
        let v = kernel.value((lo + i as i64) as f64 - c);
        *o = Complex32::new(v.re as f32, v.im as f32);
    }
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
        let (lr, ld, la) = (2 * rk.h_cap() + 1, 2 * dk.h_cap() + 1, 2 * ak.h_cap() + 1);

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
        let plan = &mut self.plan;
        plan.projections = projections;
        let count = plan.projections.len();
        plan.prepared.resize(count, Prepared::default());
        plan.range_k.resize(count * lr, Complex32::default());
        plan.doppler_k.resize(count * ld, Complex32::default());
        plan.azimuth_k.resize(count * la, Complex32::default());

        // 2. Per scatterer: fractional bins, window widths and the three kernels (parallel).
        let d = self.sensor.element_spacing_wavelengths;
        let scale = 1.0 / (self.sensor.range_fft_size as f64 * self.sensor.doppler_fft_size as f64);
        let (hr0, hd0, ha0) = (rk.peak(), dk.peak(), ak.peak());
        let ula_origin = self.ula_origin;
        let geometry = &self.geometry;
        let range_fft_bin = self.range_fft_bin_m;
        let crop = self.sensor.range_crop.start as f64;
        let half_doppler = (self.sensor.doppler_fft_size / 2) as f64;
        let doppler_bin = self.sensor.doppler_bin_mps();
        plan.prepared
            .par_iter_mut()
            .zip(plan.projections.par_iter())
            .zip(plan.range_k.par_chunks_mut(lr))
            .zip(plan.doppler_k.par_chunks_mut(ld))
            .zip(plan.azimuth_k.par_chunks_mut(la))
            .for_each(|((((prep, pr), kr), kd), ka)| {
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
                fill_kernel(rk, r_lo, 2 * hr + 1, rho, kr);
                fill_kernel(dk, d_star - hd as i64, 2 * hd + 1, beta, kd);
                fill_kernel(ak, a_star - ha as i64, 2 * ha + 1, alpha, ka);
                *prep = Prepared {
                    amp: Complex32::new(amp.re as f32, amp.im as f32),
                    peak_rest_rd: (amp_abs * hd0 * ha0) as f32,
                    peak_rest_a: (amp_abs * ha0) as f32,
                    r_lo,
                    r_len: (2 * hr + 1) as u32,
                    d_star,
                    hd: hd as u32,
                    a_star,
                    ha: ha as u32,
                };
            });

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
        let tables = &self.plan.noise;
        let row_len = nd_out * na_out;
        let (n_doppler, n_azimuth) = (self.sensor.doppler_fft_size, self.sensor.azimuth_fft_size);
        let plan = &self.plan;
        let cutoff32 = cutoff;
        cube.as_slice_mut().par_chunks_mut(row_len).enumerate().for_each(|(row, out)| {
            ROW_SCRATCH.with(|cell| {
                let mut scratch = cell.borrow_mut();
                scratch.clear();
                scratch.resize(row_len, Complex32::new(0.0, 0.0));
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
                    let ka_all = &plan.azimuth_k[s * la..];
                    cyclic_runs(p.d_star - hd as i64, 2 * hd + 1, n_doppler, nd_out, |b0, off, l| {
                        for i in 0..l {
                            let kdv = kd_row[off + i];
                            let c2 = base * kdv;
                            let local = p.peak_rest_a as f64 * kr_abs * kdv.norm() as f64;
                            let ha = ak.half_width(local, cutoff32).min(p.ha as usize);
                            let ka_row = &ka_all[(p.ha as usize - ha)..];
                            let acc_row = &mut scratch[(b0 + i) * na_out..(b0 + i + 1) * na_out];
                            cyclic_runs(p.a_star - ha as i64, 2 * ha + 1, n_azimuth, na_out, |a0, aoff, al| {
                                for (acc, k) in acc_row[a0..a0 + al].iter_mut().zip(&ka_row[aoff..aoff + al]) {
                                    *acc += c2 * k;
                                }
                            });
                        }
                    });
                }
                if sigma > 0.0 {
                    // One draw per cell, whether or not the cell holds signal, so the stream
                    // (and the bytes) depend only on (seed, row).
                    let mut r = Xoshiro256pp::new(seed, row as u64);
                    for (o, z) in out.iter_mut().zip(scratch.iter()) {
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
                    for (o, z) in out.iter_mut().zip(scratch.iter()) {
                        *o = z.norm();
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
            let mut kr = vec![Complex32::default(); 2 * hr + 1];
            let mut kd = vec![Complex32::default(); 2 * hd + 1];
            let mut ka = vec![Complex32::default(); 2 * ha + 1];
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

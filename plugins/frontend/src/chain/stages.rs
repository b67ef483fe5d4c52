//! The two per-frame stages of [`CascadeFrontend`] (data flow and layouts in the parent
//! module's docs): stage 1, the windowed Doppler FFTs per block of samples; stage 2, fused per
//! Doppler bin, the range FFTs, the TDMA vote and correction, the azimuth FFTs and the
//! magnitudes into the caller's cube. Both run in parallel over disjoint output cells.
#![allow(
    clippy::indexing_slicing,
    reason = "the scratch buffers are allocated at construction from the validated sensor (FFT sizes, crops inside the FFT, channels < virtual_channels()); the input frame is shape-checked by `run` before the stages"
)]

use std::sync::Mutex;

use num_complex::Complex32;
use rayon::prelude::*;

use radar_ogm::RdaCube;

use super::{CascadeFrontend, DopplerScratch, RangeScratch, AZ_ROWS, SAMPLE_BLOCK};
#[cfg(target_arch = "x86_64")]
use crate::simd::magnitudes_avx2;
use crate::simd::{has_avx2, magnitudes};

/// A raw pointer shared by the tasks of one stage, each writing its own disjoint cells.
struct SharedMut<T>(*mut T);
// SAFETY: only used for writes to disjoint regions (see the stages' safety comments); the
// pointee types are plain numbers.
unsafe impl<T: Send> Sync for SharedMut<T> {}
impl<T> SharedMut<T> {
    fn get(&self) -> *mut T {
        self.0
    }
}

fn lock<T>(pool: &[Mutex<T>]) -> std::sync::MutexGuard<'_, T> {
    let k = rayon::current_thread_index().unwrap_or(0) % pool.len();
    // A poisoned lock only means another task panicked mid-frame; the scratch content is
    // overwritten before use, so it is safe to keep going.
    pool[k].lock().unwrap_or_else(|e| e.into_inner())
}

impl CascadeFrontend {
    /// Stage 1: windowed, scaled Doppler FFT of every used channel and sample. Returns false if
    /// a sample outside [`radar_ogm::adc::sample_in_range`] (non-finite or beyond
    /// `MAX_ADC_SAMPLE`) was seen.
    pub(super) fn doppler_stage(&mut self, samples: &[Complex32]) -> bool {
        let n_samples = self.sensor.samples_per_chirp;
        debug_assert_eq!(
            self.doppler_spectra.len(),
            self.sensor.doppler_fft_size * n_samples.div_ceil(SAMPLE_BLOCK) * self.used.len() * SAMPLE_BLOCK
        );
        let spectra = SharedMut(self.doppler_spectra.as_mut_ptr());
        let this = &*self;
        let avx2 = has_avx2();
        (0..n_samples.div_ceil(SAMPLE_BLOCK))
            .into_par_iter()
            .map(|block| {
                let mut guard = lock(&this.doppler_pool);
                let sc = &mut *guard;
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU supports AVX2 and FMA (checked above); `spectra` points to
                    // `doppler_spectra`, which outlives the iterator, and each block is handled
                    // by one task only.
                    return unsafe { this.doppler_block_avx2(block, samples, sc, &spectra) };
                }
                let _ = avx2;
                // SAFETY: as above.
                unsafe { this.doppler_block(block, samples, sc, &spectra) }
            })
            .reduce(|| true, |a, b| a & b)
    }

    /// [`doppler_block`](Self::doppler_block) compiled with AVX2 + FMA: the crate is built for
    /// baseline x86-64, and this lets the windowing and the transposes use wider vectors.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `spectra` as in `doppler_block`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn doppler_block_avx2(
        &self,
        block: usize,
        samples: &[Complex32],
        sc: &mut DopplerScratch,
        spectra: &SharedMut<Complex32>,
    ) -> bool {
        self.doppler_block(block, samples, sc, spectra)
    }

    /// Stage 1 for samples `block·8 .. block·8 + 8`: returns false if a non-finite sample was
    /// seen.
    ///
    /// # Safety
    /// `spectra` points to `doppler_spectra` (length D·⌈N/8⌉·C·8), which outlives the call;
    /// only the runs of this block's samples are written, and no other task handles this block.
    #[inline(always)]
    unsafe fn doppler_block(
        &self,
        block: usize,
        samples: &[Complex32],
        sc: &mut DopplerScratch,
        spectra: &SharedMut<Complex32>,
    ) -> bool {
        let (n_samples, n_loops, n_channels) =
            (self.sensor.samples_per_chirp, self.sensor.chirp_loops, self.sensor.virtual_channels());
        let nd = self.sensor.doppler_fft_size;
        let c_used = self.used.len();
        let n0 = block * SAMPLE_BLOCK;
        let n1 = (n0 + SAMPLE_BLOCK).min(n_samples);
        let DopplerScratch { lines, fft, window } = sc;
        let runs = n1 - n0;
        let mut finite = true;
        for n in n0..n1 {
            let k = n - n0;
            let slab = &samples[n * n_loops * n_channels..(n + 1) * n_loops * n_channels];
            let wr = self.range_window[n];
            for (w, &wd) in window.iter_mut().zip(&self.doppler_window) {
                *w = wd * wr;
            }
            // Blocked transpose (L × V slab → C lines): 8 loop rows stay in L1 while each line
            // receives a cache line of consecutive loops.
            const LB: usize = 8;
            for l0 in (0..n_loops).step_by(LB) {
                let l1 = (l0 + LB).min(n_loops);
                for (c, &v) in self.used.iter().enumerate() {
                    let line = (c * SAMPLE_BLOCK + k) * nd;
                    for (j, y) in lines[line + l0..line + l1].iter_mut().enumerate() {
                        let x = slab[(l0 + j) * n_channels + v];
                        finite &= radar_ogm::adc::sample_in_range(x);
                        *y = x * window[l0 + j];
                    }
                }
            }
            if n_loops < nd {
                for c in 0..c_used {
                    let line = (c * SAMPLE_BLOCK + k) * nd;
                    lines[line + n_loops..line + nd].fill(Complex32::new(0.0, 0.0));
                }
            }
        }
        // Lines are [c][k][l]: each channel's `runs` lines are contiguous.
        for c in 0..c_used {
            let first = c * SAMPLE_BLOCK * nd;
            self.doppler_fft.process_with_scratch(&mut lines[first..first + runs * nd], fft);
        }
        // Transpose [c][k][d] → [d][block][c][k]: per Doppler bin one contiguous run of C·8
        // values, a few bins at a time so that the lines' cache lines are reused from L1.
        let n_blocks = n_samples.div_ceil(SAMPLE_BLOCK);
        const DB: usize = 8;
        for d0 in (0..nd).step_by(DB) {
            for d in d0..(d0 + DB).min(nd) {
                let base = (d * n_blocks + block) * c_used * SAMPLE_BLOCK;
                // SAFETY: base + C·8 ≤ D·B·C·8, and the runs of distinct (d, block) are
                // disjoint (caller's contract: one task per block).
                let dst = unsafe { std::slice::from_raw_parts_mut(spectra.get().add(base), c_used * SAMPLE_BLOCK) };
                for (c, run) in dst.chunks_exact_mut(SAMPLE_BLOCK).enumerate() {
                    let first = c * SAMPLE_BLOCK * nd + d;
                    for (k, y) in run[..runs].iter_mut().enumerate() {
                        *y = lines[first + k * nd];
                    }
                }
            }
        }
        finite
    }

    /// Stage 2: range FFT, TDMA correction, azimuth FFT, magnitude, per Doppler bin.
    pub(super) fn range_stage(&self, out: &mut RdaCube, fold: &mut [i16]) {
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        debug_assert_eq!(out.as_slice().len(), r_bins * d_bins * a_bins);
        debug_assert_eq!(fold.len(), r_bins * d_bins);
        let out = SharedMut(out.as_slice_mut().as_mut_ptr());
        let fold = SharedMut(fold.as_mut_ptr());
        let avx2 = has_avx2();
        (0..d_bins).into_par_iter().for_each(|b0| {
            let mut guard = lock(&self.range_pool);
            let sc = &mut *guard;
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU supports AVX2 and FMA (checked above); `out` and `fold` point
                // to buffers of the geometry's shape that outlive the iterator, and each
                // Doppler bin is handled by one task only.
                unsafe { self.range_bin_avx2(b0, sc, &out, &fold) };
                return;
            }
            let _ = avx2;
            // SAFETY: as above.
            unsafe { self.range_bin::<false>(b0, sc, &out, &fold) };
        });
    }

    /// [`range_bin`](Self::range_bin) compiled with AVX2 + FMA, with the intrinsic magnitude
    /// kernel and its non-temporal stores (same arithmetic up to FMA rounding).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `out` and `fold` as in `range_bin`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn range_bin_avx2(&self, b0: usize, sc: &mut RangeScratch, out: &SharedMut<f32>, fold: &SharedMut<i16>) {
        self.range_bin::<true>(b0, sc, out, fold)
    }

    /// Stage 2 for shifted Doppler bin `b0`: range FFT, TDMA, azimuth FFT, magnitude. `AVX2`
    /// selects the intrinsic magnitude kernel (only `range_bin_avx2` sets it).
    ///
    /// # Safety
    /// `out` points to the (R, D, A) cube and `fold` to the (R, D) fold, both outliving the
    /// call; only the cells of Doppler bin `b0` are written, and no other task handles `b0`.
    #[inline(always)]
    unsafe fn range_bin<const AVX2: bool>(
        &self,
        b0: usize,
        sc: &mut RangeScratch,
        out: &SharedMut<f32>,
        fold: &SharedMut<i16>,
    ) {
        let s = &self.sensor;
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        let (n_samples, nr, na) = (s.samples_per_chirp, s.range_fft_size, s.azimuth_fft_size);
        let (r_start, a_start) = (s.range_crop.start, s.azimuth_crop.start);
        let t_slots = s.tx_slots();
        let c_used = self.used.len();
        let tdma_on = self.params.tdma_correction;
        let RangeScratch { lines, fft, overlap_sum, arg, votes, table, correction, azimuth, azimuth_fft } = sc;

        // Range FFTs of the bin's C lines, zero padded to N_r.
        let n_blocks = n_samples.div_ceil(SAMPLE_BLOCK);
        let run = c_used * SAMPLE_BLOCK;
        let block = &self.doppler_spectra[b0 * n_blocks * run..(b0 + 1) * n_blocks * run];
        let lines = &mut lines[..c_used * nr];
        for (c, line) in lines.chunks_exact_mut(nr).enumerate() {
            for (nb, dst) in line[..n_samples].chunks_mut(SAMPLE_BLOCK).enumerate() {
                let src = &block[nb * run + c * SAMPLE_BLOCK..nb * run + c * SAMPLE_BLOCK + dst.len()];
                dst.copy_from_slice(src);
            }
            line[n_samples..].fill(Complex32::new(0.0, 0.0));
        }
        self.range_fft.process_with_scratch(lines, fft);
        let row = |c: usize| c * nr + r_start..c * nr + r_start + r_bins;

        // TDMA: majority vote per range row, then the chosen correction per (slot, row).
        let fold_at = |r: usize| {
            // SAFETY: r < R, so r·D + b0 is inside the (R, D) fold; cell (r, b0) belongs to
            // this task (caller's contract).
            unsafe { &mut *fold.get().add(r * d_bins + b0) }
        };
        if tdma_on {
            let (overlap_sum, arg, votes) =
                (&mut overlap_sum[..r_bins], &mut arg[..r_bins], &mut votes[..r_bins * t_slots]);
            overlap_sum.fill(Complex32::new(0.0, 0.0));
            votes.fill(0);
            for &(a, b) in &self.pairs {
                for ((acc, x), y) in overlap_sum.iter_mut().zip(&lines[row(a)]).zip(&lines[row(b)]) {
                    *acc += x * y.conj();
                }
                self.tdma.vote(b0, overlap_sum, votes, arg);
            }
            self.tdma.correction_table(b0, table);
            for r in 0..r_bins {
                let best = self.tdma.majority(&votes[r * t_slots..(r + 1) * t_slots]);
                *fold_at(r) = self.tdma.unfolded_index(b0, best) as i16;
                for slot in 0..t_slots {
                    correction[slot * r_bins + r] = table[best * t_slots + slot];
                }
            }
        } else {
            for r in 0..r_bins {
                *fold_at(r) = (b0 + 1) as i16;
            }
        }

        // Correct and window the ULA lines in place, along range (contiguous, so it
        // vectorises; the overlap-pair test above has already read the raw data).
        for (e, (&c, &slot)) in self.ula.iter().zip(&self.ula_slot).enumerate() {
            let w = self.azimuth_window[e];
            let line = &mut lines[row(c)];
            if tdma_on {
                for (x, &k) in line.iter_mut().zip(&correction[slot * r_bins..(slot + 1) * r_bins]) {
                    *x = *x * k * w;
                }
            } else {
                for x in line.iter_mut() {
                    *x *= w;
                }
            }
        }

        // Azimuth FFTs, a batch of range rows at a time: transpose into [row][element] (each
        // element's read is one cache line), zero pad, FFT, |·| of the crop into the cube.
        let e_count = self.ula.len();
        for r0 in (0..r_bins).step_by(AZ_ROWS) {
            let rows = (r_bins - r0).min(AZ_ROWS);
            let az = &mut azimuth[..rows * na];
            for (e, &c) in self.ula.iter().enumerate() {
                let start = c * nr + r_start + r0;
                for (k, &x) in lines[start..start + rows].iter().enumerate() {
                    az[k * na + e] = x;
                }
            }
            if e_count < na {
                for line in az.chunks_exact_mut(na) {
                    line[e_count..].fill(Complex32::new(0.0, 0.0));
                }
            }
            self.azimuth_fft.process_with_scratch(az, azimuth_fft);
            for (k, spectrum) in az.chunks_exact(na).enumerate() {
                let src = &spectrum[a_start..a_start + a_bins];
                // SAFETY: ((r0 + k)·D + b0)·A + A ≤ R·D·A, and the cells of (r, b0) belong to
                // this task (caller's contract).
                let dst =
                    unsafe { std::slice::from_raw_parts_mut(out.get().add(((r0 + k) * d_bins + b0) * a_bins), a_bins) };
                #[cfg(target_arch = "x86_64")]
                if AVX2 {
                    // SAFETY: AVX2 is only set by `range_bin_avx2`, which requires the feature.
                    unsafe { magnitudes_avx2(dst, src) };
                    continue;
                }
                magnitudes(dst, src);
            }
        }
        // Order the non-temporal stores of `magnitudes_avx2` before the task ends.
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: SSE is part of x86-64.
            unsafe { std::arch::x86_64::_mm_sfence() };
        }
    }
}

//! Fast circular complex Gaussian noise for the cube (15 M cells per RaDelft frame).
//!
//! A circular complex Gaussian of per-quadrature std σ is exactly σ·ρ·e^{jψ} with ρ Rayleigh(1)
//! and ψ uniform, independent. One 64-bit draw per cell gives both: the high 32 bits drive ρ
//! through the inverse CDF ρ = √(−2 ln(1 − u)), tabulated at 4 096 points and linearly
//! interpolated with the remaining bits (the last two table cells, where the curve steepens,
//! are evaluated exactly); the top 12 low bits pick ψ from a 4 096-entry cos/sin table. Cells
//! without signal need only ρ (|n| = σρ). The generator is xoshiro256++ seeded by SplitMix64
//! from (frame seed, row), written out here so that the byte stream never changes with a
//! dependency update.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

const TABLE_BITS: u32 = 12;
const TABLE: usize = 1 << TABLE_BITS;

/// Tables for the Rayleigh inverse CDF and the phase.
#[derive(Debug, Clone)]
pub(crate) struct NoiseTables {
    /// ρ(k/TABLE) for k = 0..=TABLE − 2 (the last cells are exact).
    rayleigh: Vec<f32>,
    cos_sin: Vec<(f32, f32)>,
}

#[inline]
fn rayleigh_exact(u: f64) -> f64 {
    (-2.0 * (1.0 - u).ln()).sqrt()
}

impl NoiseTables {
    pub(crate) fn new() -> Self {
        let rayleigh = (0..TABLE - 1).map(|k| rayleigh_exact(k as f64 / TABLE as f64) as f32).collect();
        let cos_sin = (0..TABLE)
            .map(|k| {
                let (s, c) = (std::f64::consts::TAU * (k as f64 + 0.5) / TABLE as f64).sin_cos();
                (c as f32, s as f32)
            })
            .collect();
        NoiseTables { rayleigh, cos_sin }
    }

    /// Rayleigh(1) sample from 32 uniform bits.
    #[inline]
    pub(crate) fn rayleigh(&self, bits: u32) -> f32 {
        let idx = (bits >> (32 - TABLE_BITS)) as usize;
        if idx >= TABLE - 2 {
            // (bits + ½)/2³² never reaches 1.
            return rayleigh_exact((bits as f64 + 0.5) / 4_294_967_296.0) as f32;
        }
        let frac = (bits & ((1 << (32 - TABLE_BITS)) - 1)) as f32 * (1.0 / (1u32 << (32 - TABLE_BITS)) as f32);
        let a = self.rayleigh[idx];
        a + (self.rayleigh[idx + 1] - a) * frac
    }

    /// (cos ψ, sin ψ) of a uniform phase from 32 bits.
    #[inline]
    pub(crate) fn phase(&self, bits: u32) -> (f32, f32) {
        self.cos_sin[(bits >> (32 - TABLE_BITS)) as usize]
    }
}

/// xoshiro256++ (Blackman & Vigna), seeded by SplitMix64.
#[derive(Debug, Clone)]
pub(crate) struct Xoshiro256pp {
    s: [u64; 4],
}

#[inline]
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Xoshiro256pp {
    /// A stream for (frame seed, stream index).
    pub(crate) fn new(seed: u64, stream: u64) -> Self {
        let mut stream_state = stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut st = seed ^ splitmix(&mut stream_state);
        let s = [splitmix(&mut st), splitmix(&mut st), splitmix(&mut st), splitmix(&mut st)];
        Xoshiro256pp { s }
    }

    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_moments_and_circularity() {
        let t = NoiseTables::new();
        let mut rng = Xoshiro256pp::new(7, 3);
        let n = 2_000_000;
        let (mut m1, mut m2, mut re2, mut im2, mut reim, mut re1) = (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
        for _ in 0..n {
            let x = rng.next_u64();
            let r = t.rayleigh((x >> 32) as u32) as f64;
            let (c, s) = t.phase(x as u32);
            m1 += r;
            m2 += r * r;
            re1 += r * c as f64;
            re2 += (r * c as f64).powi(2);
            im2 += (r * s as f64).powi(2);
            reim += r * r * (c * s) as f64;
        }
        let nf = n as f64;
        // Rayleigh(1): mean √(π/2), E ρ² = 2; each quadrature N(0, 1), uncorrelated.
        assert!((m1 / nf - (std::f64::consts::PI / 2.0).sqrt()).abs() < 2e-3, "{}", m1 / nf);
        assert!((m2 / nf - 2.0).abs() < 6e-3, "{}", m2 / nf);
        assert!((re2 / nf - 1.0).abs() < 5e-3 && (im2 / nf - 1.0).abs() < 5e-3);
        assert!((reim / nf).abs() < 3e-3 && (re1 / nf).abs() < 3e-3);
        // Tail: P(ρ > 3) = e^{−4.5}.
        let mut rng = Xoshiro256pp::new(8, 0);
        let tail = (0..n).filter(|_| t.rayleigh((rng.next_u64() >> 32) as u32) > 3.0).count() as f64 / nf;
        assert!((tail / (-4.5f64).exp() - 1.0).abs() < 0.05, "{tail}");
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<u64> = (0..4)
            .map({
                let mut r = Xoshiro256pp::new(1, 0);
                move |_| r.next_u64()
            })
            .collect();
        let b: Vec<u64> = (0..4)
            .map({
                let mut r = Xoshiro256pp::new(1, 1);
                move |_| r.next_u64()
            })
            .collect();
        let c: Vec<u64> = (0..4)
            .map({
                let mut r = Xoshiro256pp::new(1, 0);
                move |_| r.next_u64()
            })
            .collect();
        assert_ne!(a, b);
        assert_eq!(a, c);
    }
}

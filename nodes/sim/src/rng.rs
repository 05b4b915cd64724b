//! A small deterministic random generator (SplitMix64): the same seed gives the same scene on every
//! machine and every version of this crate, which an external RNG crate would not promise.

/// SplitMix64 with helpers for the distributions the scene needs.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// An independent stream for a named part of the scene (so adding a leaf does not shift the soil).
    pub fn fork(&self, stream: u64) -> Self {
        Rng(hash64(self.0 ^ hash64(stream)))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        hash64(self.0)
    }

    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    /// Approximately standard normal, cheaply: the sum of four 16-bit uniforms (Irwin–Hall), rescaled to
    /// unit variance; bounded at ±3.46 σ. Used for per-pixel sensor noise, millions per frame.
    pub fn fast_gaussian(&mut self) -> f64 {
        let r = self.next_u64();
        let sum: u64 = (0..4).map(|k| (r >> (16 * k)) & 0xFFFF).sum();
        (sum as f64 / 65536.0 - 2.0) * 3f64.sqrt()
    }

    /// Standard normal (Box–Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.f64().max(1e-300);
        let u2 = self.f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The SplitMix64 finaliser: a good 64-bit mix, also used as a hash for lattice noise.
pub fn hash64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_well_spread() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        assert_eq!(a.next_u64(), b.next_u64());
        let mut r = Rng::new(1);
        let xs: Vec<f64> = (0..20_000).map(|_| r.f64()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        let g: Vec<f64> = (0..20_000).map(|_| r.gaussian()).collect();
        let var = g.iter().map(|v| v * v).sum::<f64>() / g.len() as f64;
        assert!((var - 1.0).abs() < 0.05, "{var}");
        assert_ne!(Rng::new(1).fork(1).next_u64(), Rng::new(1).fork(2).next_u64());
        let f: Vec<f64> = (0..20_000).map(|_| r.fast_gaussian()).collect();
        let (m, v) = (
            f.iter().sum::<f64>() / 2e4,
            f.iter().map(|x| x * x).sum::<f64>() / 2e4,
        );
        assert!(m.abs() < 0.03 && (v - 1.0).abs() < 0.05, "{m} {v}");
    }
}

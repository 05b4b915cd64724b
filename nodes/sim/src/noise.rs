//! Procedural texture: lattice value noise, fractal sums of it, and cells for pebbles — evaluated once
//! into texture maps at scene build time so rendering only does lookups.

use crate::rng::hash64;

/// Smooth value noise in [0, 1) on the integer lattice of `seed`.
pub fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (x - xi, y - yi);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let corner = |dx: i64, dy: i64| {
        let h = hash64(
            seed ^ ((xi as i64 + dx) as u64).wrapping_mul(0x9E37_79B9)
                ^ ((yi as i64 + dy) as u64).wrapping_mul(0x85EB_CA6B) << 1,
        );
        (h >> 11) as f64 / (1u64 << 53) as f64
    };
    let top = corner(0, 0) + (corner(1, 0) - corner(0, 0)) * sx;
    let bottom = corner(0, 1) + (corner(1, 1) - corner(0, 1)) * sx;
    top + (bottom - top) * sy
}

/// Fractal sum of `octaves` value-noise layers, each twice the frequency and half the weight; in [0, 1).
pub fn fbm(seed: u64, x: f64, y: f64, octaves: u32) -> f64 {
    let (mut sum, mut weight, mut total, mut freq) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        sum += weight * value_noise(seed.wrapping_add(o as u64 * 7919), x * freq, y * freq);
        total += weight;
        weight *= 0.5;
        freq *= 2.0;
    }
    sum / total
}

/// A square RGB texture with bilinear, wrapping lookups.
#[derive(Debug, Clone)]
pub struct Texture {
    pub size: usize,
    pub texels: Vec<[f32; 3]>,
}

impl Texture {
    pub fn from_fn(size: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Self {
        let mut texels = Vec::with_capacity(size * size);
        for y in 0..size {
            for x in 0..size {
                texels.push(f(x, y));
            }
        }
        Texture { size, texels }
    }

    /// Bilinear sample at texel coordinates (wrapping).
    pub fn sample(&self, u: f64, v: f64) -> [f32; 3] {
        let n = self.size as i64;
        let (x0, y0) = (u.floor(), v.floor());
        let (fx, fy) = ((u - x0) as f32, (v - y0) as f32);
        let idx = |x: i64, y: i64| (y.rem_euclid(n) * n + x.rem_euclid(n)) as usize;
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (a, b, c, d) = (
            self.texels[idx(x0, y0)],
            self.texels[idx(x0 + 1, y0)],
            self.texels[idx(x0, y0 + 1)],
            self.texels[idx(x0 + 1, y0 + 1)],
        );
        let mut out = [0.0; 3];
        for k in 0..3 {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            out[k] = top + (bottom - top) * fy;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_continuous_and_bounded() {
        for i in 0..1000 {
            let x = i as f64 * 0.173;
            let v = fbm(3, x, -x * 0.5, 4);
            assert!((0.0..1.0).contains(&v));
            let near = fbm(3, x + 1e-6, -x * 0.5, 4);
            assert!((v - near).abs() < 1e-4);
        }
        assert_eq!(value_noise(1, 2.0, 3.0), value_noise(1, 2.0, 3.0));
        assert_ne!(value_noise(1, 2.5, 3.5), value_noise(2, 2.5, 3.5));
    }

    #[test]
    fn texture_lookup_interpolates_and_wraps() {
        let t = Texture::from_fn(2, |x, _| [x as f32, 0.0, 0.0]);
        assert_eq!(t.sample(0.5, 0.0)[0], 0.5);
        assert_eq!(t.sample(2.0, 0.0)[0], 0.0);
        assert_eq!(t.sample(-1.0, 0.0)[0], 1.0);
    }
}

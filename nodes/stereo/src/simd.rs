//! Lane helpers for the hot loops: `multiversion!` (from the runtime) compiles a function for AVX2
//! (optionally AVX-512) and the portable baseline (the widest the CPU has runs), `U16s` are portable 16-bit
//! lanes, and `pick` is the winner-take-all shared by SGM and BM (AVX2 intrinsics or portable lanes).

// `multiversion!` lives in the runtime (the register node's kernels use it too, without the stereo crate).
pub use plantstereo_runtime::multiversion;

/// Proof that the running CPU has AVX2. Only [`Avx2::detect`] makes one, so a kernel handed
/// `Some(Avx2)` may run AVX2 instructions: safe code cannot reach them on a CPU without AVX2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Avx2 {
    _detected: (),
}

impl Avx2 {
    /// `Some` when the running CPU supports AVX2.
    pub fn detect() -> Option<Avx2> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Some(Avx2 { _detected: () });
        }
        None
    }
}

/// Lanes of one 256-bit vector of u16.
pub const LANES: usize = 16;

/// Sixteen u16 lanes. Plain arrays with element-wise operations: the compiler turns each into one
/// vector instruction, with no aliasing questions (loads and stores copy).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct U16s(pub [u16; LANES]);

impl U16s {
    #[inline(always)]
    pub fn splat(v: u16) -> Self {
        U16s([v; LANES])
    }

    /// The first `LANES` values of `s`.
    #[inline(always)]
    pub fn load(s: &[u16]) -> Self {
        U16s(s[..LANES].try_into().expect("a slice of LANES values"))
    }

    #[inline(always)]
    pub fn store(self, s: &mut [u16]) {
        s[..LANES].copy_from_slice(&self.0);
    }

    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        U16s(std::array::from_fn(|i| self.0[i].min(o.0[i])))
    }

    #[inline(always)]
    pub fn saturating_add(self, o: Self) -> Self {
        U16s(std::array::from_fn(|i| self.0[i].saturating_add(o.0[i])))
    }

    #[inline(always)]
    pub fn wrapping_add(self, o: Self) -> Self {
        U16s(std::array::from_fn(|i| self.0[i].wrapping_add(o.0[i])))
    }

    /// Lane-wise difference; the caller guarantees no lane underflows.
    #[inline(always)]
    pub fn wrapping_sub(self, o: Self) -> Self {
        U16s(std::array::from_fn(|i| self.0[i].wrapping_sub(o.0[i])))
    }

    /// Lane-wise `if self < o { a } else { b }`.
    #[inline(always)]
    pub fn where_less(self, o: Self, a: Self, b: Self) -> Self {
        U16s(std::array::from_fn(|i| {
            if self.0[i] < o.0[i] {
                a.0[i]
            } else {
                b.0[i]
            }
        }))
    }

    /// The smallest lane, by halving the vector four times.
    #[inline(always)]
    pub fn reduce_min(self) -> u16 {
        let mut v = self.0;
        for width in [8, 4, 2, 1] {
            for i in 0..width {
                v[i] = v[i].min(v[i + width]);
            }
        }
        v[0]
    }
}

/// The smallest value of `values` (`u16::MAX` when empty), a vector at a time; the last vector may
/// overlap the one before it (a minimum does not mind), so only slices shorter than a vector go one
/// value at a time.
#[inline(always)]
pub fn min_of(values: &[u16]) -> u16 {
    if values.len() < LANES {
        return values.iter().copied().fold(u16::MAX, u16::min);
    }
    let chunks = values.chunks_exact(LANES);
    let last = U16s::load(&values[values.len() - LANES..]);
    chunks.fold(last, |m, c| m.min(U16s::load(c))).reduce_min()
}

/// A pixel's winner-take-all: the least cost, its first index, and the least cost away from that
/// index and its two neighbours (what a uniqueness ratio compares with; `u16::MAX` if none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pick {
    pub best: u16,
    pub index: usize,
    pub rival: u16,
}

/// The pick of `s` (not empty), with the AVX2 kernel when `avx2` (the CPU has it) and `s` holds a
/// vector to 32767 values, else in portable lanes.
#[inline(always)]
pub fn pick(s: &[u16], avx2: Option<Avx2>) -> Pick {
    #[cfg(target_arch = "x86_64")]
    if avx2.is_some() && (LANES..=i16::MAX as usize).contains(&s.len()) {
        // SAFETY: an `Avx2` exists only where the CPU supports AVX2; the length is checked.
        return unsafe { avx2::pick(s) };
    }
    let _ = avx2;
    portable_pick(s)
}

/// `pick` in portable lanes: each lane keeps the first index of its minimum.
#[inline(always)]
fn portable_pick(s: &[u16]) -> Pick {
    let nd = s.len();
    let vectors = nd / LANES * LANES;
    let (mut least, mut at) = (U16s::splat(u16::MAX), U16s::splat(0));
    let mut lane = U16s::splat(0);
    for (i, l) in lane.0.iter_mut().enumerate() {
        *l = i as u16;
    }
    for k in (0..vectors).step_by(LANES) {
        let v = U16s::load(&s[k..]);
        at = v.where_less(least, lane.wrapping_add(U16s::splat(k as u16)), at);
        least = least.min(v);
    }
    // The least lane, and the first index among the lanes that hold it.
    let (mut best, mut k) = (u16::MAX, 0usize);
    if vectors > 0 {
        best = least.reduce_min();
        k = usize::MAX;
        for (&l, &i) in least.0.iter().zip(&at.0) {
            if l == best {
                k = k.min(i as usize);
            }
        }
    }
    for (i, &v) in s.iter().enumerate().skip(vectors) {
        if v < best || (vectors == 0 && i == 0) {
            (best, k) = (v, i);
        }
    }
    let rival = min_of(&s[..k.saturating_sub(1)]).min(min_of(s.get(k + 2..).unwrap_or(&[])));
    Pick {
        best,
        index: k,
        rival,
    }
}

#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    //! AVX2 forms of the lane helpers; every function needs a CPU with AVX2.

    use std::arch::x86_64::*;

    use super::{Pick, LANES};

    /// The least of the 16 lanes.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub fn lane_min(v: __m256i) -> u16 {
        let half = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
        _mm_extract_epi16::<0>(_mm_minpos_epu16(half)) as u16
    }

    /// `pick` with AVX2. The vector that ends at the last value may overlap the one before.
    ///
    /// # Safety
    /// The CPU must support AVX2; `LANES ≤ s.len() ≤ i16::MAX`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn pick(s: &[u16]) -> Pick {
        let nd = s.len();
        assert!((LANES..=i16::MAX as usize).contains(&nd));
        // Vector starts: every whole vector, then the one ending at the last value.
        let starts = (0..nd - LANES).step_by(LANES).chain(std::iter::once(nd - LANES));
        // SAFETY: every start is ≤ nd − LANES.
        let load = |at: usize| unsafe { _mm256_loadu_si256(s.as_ptr().add(at).cast()) };
        // Each lane's least value and the first index holding it (a lower value replaces it: min
        // differs from the lane's least), in one pass without branches.
        let lanes = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let (mut least, mut first) = (_mm256_set1_epi16(-1), _mm256_setzero_si256());
        for at in starts.clone() {
            let lower = _mm256_min_epu16(least, load(at));
            let same = _mm256_cmpeq_epi16(lower, least);
            let index = _mm256_add_epi16(lanes, _mm256_set1_epi16(at as i16));
            first = _mm256_blendv_epi8(index, first, same);
            least = lower;
        }
        let best = lane_min(least);
        // The first index overall: the least index among the lanes that hold the best value.
        let holds = _mm256_cmpeq_epi16(least, _mm256_set1_epi16(best as i16));
        let k = lane_min(_mm256_or_si256(
            first,
            _mm256_andnot_si256(holds, _mm256_set1_epi16(-1)),
        )) as usize;
        // Every cost with the winner and its neighbours set to the maximum.
        let (near_low, near_high) = (_mm256_set1_epi16(k as i16 - 1), _mm256_set1_epi16(k as i16 + 1));
        let mut others = _mm256_set1_epi16(-1);
        for at in starts {
            let index = _mm256_add_epi16(lanes, _mm256_set1_epi16(at as i16));
            let far = _mm256_or_si256(
                _mm256_cmpgt_epi16(near_low, index),
                _mm256_cmpgt_epi16(index, near_high),
            );
            let masked = _mm256_or_si256(load(at), _mm256_andnot_si256(far, _mm256_set1_epi16(-1)));
            others = _mm256_min_epu16(others, masked);
        }
        Pick {
            best,
            index: k,
            rival: lane_min(others),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pick_kernel_agrees_with_the_portable_one() {
        let mut rng = crate::TestRng(7);
        let mut next = |range: u64| (rng.next() >> 33) % range;
        let avx2 = Avx2::detect();
        let mut checked = 0;
        for len in [1usize, 2, 15, 16, 17, 31, 45, 96, 256] {
            for _ in 0..300 {
                // Few distinct values, so ties (first index wins) are common.
                let s: Vec<u16> = (0..len).map(|_| 100 + next(6) as u16 * 7).collect();
                let portable = portable_pick(&s);
                let expected_best = *s.iter().min().unwrap();
                let expected_index = s.iter().position(|&v| v == expected_best).unwrap();
                let expected_rival = s
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i.abs_diff(expected_index) > 1)
                    .map(|(_, &v)| v)
                    .min()
                    .unwrap_or(u16::MAX);
                let expected = Pick {
                    best: expected_best,
                    index: expected_index,
                    rival: expected_rival,
                };
                assert_eq!(portable, expected, "{s:?}");
                assert_eq!(pick(&s, avx2), expected, "{s:?}");
                checked += 1;
            }
        }
        assert_eq!(checked, 9 * 300);
        // Saturated costs everywhere (a path that never found a match): the first index, no rival.
        for len in [16usize, 45] {
            let s = vec![u16::MAX; len];
            let expected = Pick {
                best: u16::MAX,
                index: 0,
                rival: u16::MAX,
            };
            assert_eq!((portable_pick(&s), pick(&s, avx2)), (expected, expected));
        }
    }
}

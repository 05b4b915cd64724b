//! Runtime CPU dispatch for the hot loops: a function is compiled twice, once for AVX2 and once for the
//! portable baseline, and the AVX2 build runs when the CPU has it. The bodies are plain iterator code
//! that the compiler vectorises on 16-bit lanes.

/// Defines `fn name(args) -> ret { body }` that runs an AVX2 build of `body` when the CPU supports it.
/// Everything the body calls must be `#[inline(always)]` to be compiled for AVX2 too.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn portable($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    portable($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the running CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            portable($($arg),*)
        }
    };
}
pub(crate) use multiversion;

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

/// The smallest value of `values` (`u16::MAX` when empty), a vector at a time.
#[inline(always)]
pub fn min_of(values: &[u16]) -> u16 {
    let chunks = values.chunks_exact(LANES);
    let tail = chunks.remainder().iter().copied().fold(u16::MAX, u16::min);
    chunks
        .fold(U16s::splat(u16::MAX), |m, c| m.min(U16s::load(c)))
        .reduce_min()
        .min(tail)
}

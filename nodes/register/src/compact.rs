//! A row's quads that write something, compacted with AVX-512's compress where the CPU has it: the mesh
//! rasteriser then writes a quarter of the quads instead of all (the others go to spare slots otherwise).

/// Compacted entries of a row, in order: quad index, pixel, value (`compact`'s output; kept between rows).
#[derive(Debug, Default)]
pub(crate) struct Compacted {
    pub quad: Vec<u32>,
    pub pixel: Vec<i32>,
    pub value: Vec<f32>,
}

/// Lanes of a 512-bit vector of i32 / f32.
const LANES: usize = 16;

/// The entries whose pixel is below `below` or at least `from`, compacted into `out` (its first
/// `kept` entries, `kept` returned); `None` where the CPU has no AVX-512F (a scalar compaction costs
/// more than writing every entry).
pub(crate) fn compact(
    pixel: &[i32],
    value: &[f32],
    below: i32,
    from: i32,
    out: &mut Compacted,
) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the running CPU supports AVX-512F, checked just above.
        return Some(unsafe { compact_avx512(pixel, value, below, from, out) });
    }
    let _ = (pixel, value, below, from, out);
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn compact_avx512(pixel: &[i32], value: &[f32], below: i32, from: i32, out: &mut Compacted) -> usize {
    use std::arch::x86_64::*;
    let n = pixel.len();
    assert!(value.len() == n && n < i32::MAX as usize - LANES);
    // Every chunk stores a whole vector at the kept count (≤ the chunk's start): room for one past n.
    out.quad.resize(n + LANES, 0);
    out.pixel.resize(n + LANES, 0);
    out.value.resize(n + LANES, 0.0);
    let whole = n / LANES * LANES;
    let (low, high, step) = (
        _mm512_set1_epi32(below),
        _mm512_set1_epi32(from),
        _mm512_set1_epi32(LANES as i32),
    );
    let mut quads = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let mut kept = 0;
    for i in (0..whole).step_by(LANES) {
        // SAFETY: i + LANES ≤ whole ≤ n, inside `pixel` and `value`; kept ≤ i, so kept + LANES ≤ n +
        // LANES, inside the outputs (resized above). Unaligned loads and stores.
        let mask = unsafe {
            let k = _mm512_loadu_si512(pixel.as_ptr().add(i).cast());
            let z = _mm512_loadu_ps(value.as_ptr().add(i));
            let mask = _mm512_cmplt_epi32_mask(k, low) | _mm512_cmpge_epi32_mask(k, high);
            _mm512_storeu_si512(
                out.pixel.as_mut_ptr().add(kept).cast(),
                _mm512_maskz_compress_epi32(mask, k),
            );
            _mm512_storeu_ps(
                out.value.as_mut_ptr().add(kept),
                _mm512_maskz_compress_ps(mask, z),
            );
            _mm512_storeu_si512(
                out.quad.as_mut_ptr().add(kept).cast(),
                _mm512_maskz_compress_epi32(mask, quads),
            );
            mask
        };
        quads = _mm512_add_epi32(quads, step);
        kept += mask.count_ones() as usize;
    }
    for i in whole..n {
        let k = pixel[i];
        if k < below || k >= from {
            (out.quad[kept], out.pixel[kept], out.value[kept]) = (i as u32, k, value[i]);
            kept += 1;
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_entries_below_and_from_the_bounds_in_order() {
        // 16 lanes × 62 and a tail of 7; pixels 0..200 in no order, kept below 100 or from 180.
        let n = 999;
        let pixel: Vec<i32> = (0..n).map(|i| ((i * 7919 + 13) % 200) as i32).collect();
        let value: Vec<f32> = (0..n).map(|i| i as f32 * 0.5).collect();
        let expected: Vec<(u32, i32, f32)> = (0..n)
            .filter(|&i| pixel[i] < 100 || pixel[i] >= 180)
            .map(|i| (i as u32, pixel[i], value[i]))
            .collect();
        let mut out = Compacted::default();
        let result = compact(&pixel, &value, 100, 180, &mut out);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(result.is_some(), std::arch::is_x86_feature_detected!("avx512f"));
        match result {
            Some(kept) => {
                let got: Vec<(u32, i32, f32)> = (0..kept)
                    .map(|j| (out.quad[j], out.pixel[j], out.value[j]))
                    .collect();
                assert_eq!(got, expected);
                // Reused for a shorter row: only its own entries count.
                let kept = compact(&pixel[..20], &value[..20], 100, 180, &mut out).unwrap();
                assert_eq!(kept, expected.iter().filter(|e| e.0 < 20).count());
            }
            None => eprintln!("no AVX-512F on this CPU: the mesh rasteriser writes every quad instead"),
        }
    }
}

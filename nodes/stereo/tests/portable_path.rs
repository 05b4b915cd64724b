//! The public cost API on the portable path: code outside the crate can only ask for the AVX2 kernels
//! with an `Avx2` from `Avx2::detect()` (its field is private), and `None` gives the same costs.

use image::RgbImage;
use plantstereo_stereo::cost::{prefilter, raw, CostImages, CostInputs, CostStream};
use plantstereo_stereo::{Avx2, Borders, Window};

fn costs(
    left: &RgbImage,
    right: &RgbImage,
    window: Window,
    avx2: Option<Avx2>,
    borders: Borders,
) -> Vec<u16> {
    let (w, h) = (left.width() as usize, left.height() as usize);
    let (pl, pr) = (prefilter(left, 15).unwrap(), prefilter(right, 15).unwrap());
    let (rl, rr) = (raw(left), raw(right));
    let inputs = CostInputs {
        images: CostImages::BirchfieldTomasi {
            left: &pl,
            right: &pr,
            left_raw: rl,
            right_raw: rr,
            cap: 15,
        },
        w,
        h,
        window,
        block: 3,
        avx2,
        borders,
        guide: None,
    };
    let mut stream = CostStream::new(&inputs);
    let stride = w * window.num_disparities;
    let mut out = vec![0u16; h * stride];
    for (y, row) in out.chunks_exact_mut(stride).enumerate() {
        stream.row(y, row);
    }
    out
}

#[test]
fn portable_costs_equal_the_detected_kernels() {
    let (w, h) = (120u32, 12u32);
    let texture = |x: u32, y: u32, shift: u32| {
        let v = ((x + shift) * 37 + y * 11) % 251;
        image::Rgb([v as u8, (v * 3 % 256) as u8, (255 - v) as u8])
    };
    let left = RgbImage::from_fn(w, h, |x, y| texture(x, y, 0));
    let right = RgbImage::from_fn(w, h, |x, y| texture(x, y, 7));
    let window = Window {
        min_disparity: 0,
        num_disparities: 45,
    };
    for borders in [Borders::OpenCv, Borders::Full] {
        let portable = costs(&left, &right, window, None, borders);
        assert!(portable.iter().any(|&c| c > 0), "costs are computed");
        // Where the CPU has AVX2 the detected kernels run and agree; elsewhere detection gives None.
        assert_eq!(
            costs(&left, &right, window, Avx2::detect(), borders),
            portable,
            "{borders:?}"
        );
    }
    // Full borders: the left border columns are matched over their feasible disparities (x − 0 + 1 of
    // them at column x); the rest carry the largest cost; OpenCV's leave those columns out.
    let (full, opencv) = (
        costs(&left, &right, window, None, Borders::Full),
        costs(&left, &right, window, None, Borders::OpenCv),
    );
    let nd = window.num_disparities;
    let cell = |c: &[u16], y: usize, x: usize| c[(y * w as usize + x) * nd..][..nd].to_vec();
    // Block sums of 3×3 pixels; a disparity infeasible at every pixel of the block costs 9 × the
    // largest pixel cost (3 · 2 · cap + 3 · 255/4).
    let infeasible = 9 * (3 * 2 * 15 + 3 * (255 >> 2)) as u16;
    let at_10 = cell(&full, 5, 10);
    assert!(
        // k ≤ 9: every pixel of the block sees a right pixel; k ≥ 12: none does.
        at_10[..10].iter().all(|&c| c < infeasible) && at_10[12..].iter().all(|&c| c == infeasible),
        "{at_10:?}"
    );
    // The texture repeats with right = left shifted by 7: disparity 7 costs (near) nothing at x = 10.
    assert_eq!(
        at_10.iter().enumerate().min_by_key(|(_, c)| **c).map(|(k, _)| k),
        Some(7),
        "{at_10:?}"
    );
    assert!(
        cell(&opencv, 5, 10).iter().all(|&c| c == 0),
        "not computed with OpenCV's borders"
    );
    assert_eq!(
        cell(&full, 5, 60),
        cell(&opencv, 5, 60),
        "inside, both are the same"
    );
}

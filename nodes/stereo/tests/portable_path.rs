//! The public cost API on the portable path: code outside the crate can only ask for the AVX2 kernels
//! with an `Avx2` from `Avx2::detect()` (its field is private), and `None` gives the same costs.

use image::RgbImage;
use plantstereo_stereo::cost::{prefilter, raw, CostImages, CostInputs, CostStream};
use plantstereo_stereo::{Avx2, Window};

fn costs(left: &RgbImage, right: &RgbImage, window: Window, avx2: Option<Avx2>) -> Vec<u16> {
    let (w, h) = (left.width() as usize, left.height() as usize);
    let (pl, pr, rl, rr) = (prefilter(left, 15), prefilter(right, 15), raw(left), raw(right));
    let inputs = CostInputs {
        images: CostImages::BirchfieldTomasi {
            left: &pl,
            right: &pr,
            left_raw: &rl,
            right_raw: &rr,
            cap: 15,
        },
        w,
        h,
        window,
        block: 3,
        avx2,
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
    let portable = costs(&left, &right, window, None);
    assert!(portable.iter().any(|&c| c > 0), "costs are computed");
    // Where the CPU has AVX2 the detected kernels run and agree; elsewhere detection gives None.
    assert_eq!(costs(&left, &right, window, Avx2::detect()), portable);
}

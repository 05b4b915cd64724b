//! The disparity search window: fixed, or `auto` — from the registered disparity when there is one, else
//! from the previous frame's result, with a margin. Close-range plants span ~60 px, not 256.

use crate::Window;

/// Robust range (0.1th–99.9th percentile) of the finite positive values: a plant's top is the
/// nearest thing in view and covers well under 1 % of a frame (the spinach preset's highest 3 mm of
/// leaf: 0.06 %), so the 99th percentile would cut it off the search window; 0.1 % of a frame
/// (~600 pixels) still outnumbers the stray values of a registered depth image.
pub fn value_range(values: &[f32]) -> Option<(f32, f32)> {
    let mut v: Vec<f32> = values
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if v.len() < 100 {
        return None;
    }
    v.sort_by(f32::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q) as usize];
    Some((at(0.001), at(0.999)))
}

/// The window covering `range` widened by `margin` px on both sides, at least `min_count` wide.
pub fn window_for(range: (f32, f32), margin: f32, min_count: usize) -> Window {
    let lo = (range.0 - margin).floor().max(0.0) as i32;
    let hi = (range.1 + margin).ceil() as i32;
    Window {
        min_disparity: lo,
        num_disparities: ((hi - lo + 1).max(0) as usize).max(min_count),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_window_covers_the_plants_with_a_margin() {
        let mut values: Vec<f32> = (0..1000).map(|i| 200.0 + i as f32 * 0.06).collect(); // 200–260
        values.extend([f32::NAN, 0.0, -1.0]);
        values.push(400.0); // one outlier is ignored
        let range = value_range(&values).unwrap();
        assert!(
            (range.0 - 200.06).abs() < 0.01 && (range.1 - 259.94).abs() < 0.01,
            "{range:?}"
        );
        let w = window_for(range, 8.0, 16);
        assert_eq!(
            w,
            Window {
                min_disparity: 192,
                num_disparities: 77
            },
            "192 ..= 268"
        );
        assert!(value_range(&[1.0; 10]).is_none(), "too few values to trust");
        assert_eq!(
            window_for((3.0, 4.0), 8.0, 16),
            Window {
                min_disparity: 0,
                num_disparities: 16
            }
        );
    }
}

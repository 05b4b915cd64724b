//! Optional clean-ups between the points and the segmentation: statistical outlier removal over each
//! point's image neighbourhood (the cloud is organised by pixel, so neighbours need no search tree),
//! and voxel down-sampling (one averaged point per occupied voxel).

use std::collections::HashMap;

use crate::Cloud;

/// Keeps the points whose mean distance to the points of their (2·radius + 1)² pixel window is at most
/// the cloud-wide mean of that distance plus `std_ratio` standard deviations. Points with no neighbour
/// in the window are dropped.
pub fn remove_outliers(cloud: &Cloud, radius: usize, std_ratio: f64) -> Cloud {
    let (w, h) = (cloud.width, cloud.height);
    let mut at = vec![u32::MAX; w * h];
    for (i, &p) in cloud.pixel.iter().enumerate() {
        at[p as usize] = i as u32;
    }
    let r = radius as i64;
    let mean_distance: Vec<Option<f64>> = (0..cloud.len())
        .map(|i| {
            let (u, v) = (
                (cloud.pixel[i] as usize % w) as i64,
                (cloud.pixel[i] as usize / w) as i64,
            );
            let p = cloud.xyz[i];
            let (mut sum, mut n) = (0.0f64, 0usize);
            for y in (v - r).max(0)..=(v + r).min(h as i64 - 1) {
                for x in (u - r).max(0)..=(u + r).min(w as i64 - 1) {
                    let j = at[y as usize * w + x as usize];
                    if j == u32::MAX || j as usize == i {
                        continue;
                    }
                    let q = cloud.xyz[j as usize];
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                    sum += d as f64;
                    n += 1;
                }
            }
            (n > 0).then(|| sum / n as f64)
        })
        .collect();
    let known: Vec<f64> = mean_distance.iter().flatten().copied().collect();
    if known.is_empty() {
        return Cloud {
            width: w,
            height: h,
            ..Default::default()
        };
    }
    let mean = known.iter().sum::<f64>() / known.len() as f64;
    let std = (known.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / known.len() as f64).sqrt();
    let limit = mean + std_ratio * std;
    select(cloud, |i| mean_distance[i].is_some_and(|d| d <= limit))
}

/// The points `keep` selects, in order.
fn select(cloud: &Cloud, keep: impl Fn(usize) -> bool) -> Cloud {
    let mut out = Cloud {
        width: cloud.width,
        height: cloud.height,
        ..Default::default()
    };
    for i in (0..cloud.len()).filter(|&i| keep(i)) {
        out.xyz.push(cloud.xyz[i]);
        out.rgb.push(cloud.rgb[i]);
        out.pixel.push(cloud.pixel[i]);
    }
    out
}

/// One point per occupied cube of side `size` (m): the mean position and colour of its points, at the
/// pixel of the first of them. Output order follows the first point of each voxel.
pub fn voxel_downsample(cloud: &Cloud, size: f64) -> Cloud {
    let mut voxels: HashMap<(i64, i64, i64), usize> = HashMap::new();
    let mut sums: Vec<([f64; 3], [u32; 3], u32, u32)> = Vec::new();
    for i in 0..cloud.len() {
        let p = cloud.xyz[i];
        let key = (
            (p[0] as f64 / size).floor() as i64,
            (p[1] as f64 / size).floor() as i64,
            (p[2] as f64 / size).floor() as i64,
        );
        let slot = *voxels.entry(key).or_insert_with(|| {
            sums.push(([0.0; 3], [0; 3], 0, cloud.pixel[i]));
            sums.len() - 1
        });
        let s = &mut sums[slot];
        for ((sum, v), (colour, c)) in s.0.iter_mut().zip(p).zip(s.1.iter_mut().zip(cloud.rgb[i])) {
            *sum += v as f64;
            *colour += c as u32;
        }
        s.2 += 1;
    }
    let mut out = Cloud {
        width: cloud.width,
        height: cloud.height,
        ..Default::default()
    };
    for (xyz, rgb, n, pixel) in sums {
        out.xyz.push(xyz.map(|v| (v / n as f64) as f32));
        out.rgb.push(rgb.map(|v| ((v + n / 2) / n) as u8));
        out.pixel.push(pixel);
    }
    out
}

/// At most `max` of `n` points spread evenly over them, in order (`max` 0: all): point ⌊k·n/max⌋ for
/// k < max.
pub fn thin_evenly(n: usize, max: usize) -> Vec<usize> {
    if max == 0 || n <= max {
        return (0..n).collect();
    }
    (0..max)
        .map(|k| (k as u128 * n as u128 / max as u128) as usize)
        .collect()
}

/// An organised cloud's grid thinned to at most `max` pixels (`max` 0: as it is): every s-th column and
/// row from the first, s the smallest stride that fits; the points on it, on the thinned grid, and the
/// indices they had.
pub fn thin_grid(cloud: &Cloud, max: usize) -> (Cloud, Vec<usize>) {
    let (w, h) = (cloud.width, cloud.height);
    if max == 0 || w * h <= max {
        return (cloud.clone(), (0..cloud.len()).collect());
    }
    let cells = |s: usize| w.div_ceil(s) * h.div_ceil(s);
    let s = (1..)
        .find(|&s| cells(s) <= max)
        .expect("a stride of w·h fits one cell");
    let (gw, gh) = (w.div_ceil(s), h.div_ceil(s));
    let on_grid = |i: &usize| {
        let p = cloud.pixel[*i] as usize;
        (p % w).is_multiple_of(s) && (p / w).is_multiple_of(s)
    };
    let kept: Vec<usize> = (0..cloud.len()).filter(on_grid).collect();
    let mut out = cloud.select(&kept);
    (out.width, out.height) = (gw, gh);
    for p in &mut out.pixel {
        let (x, y) = (*p as usize % w, *p as usize / w);
        *p = ((y / s) * gw + x / s) as u32;
    }
    (out, kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_at_most_max_spread_evenly() {
        assert_eq!(thin_evenly(5, 0), vec![0, 1, 2, 3, 4]);
        assert_eq!(thin_evenly(5, 9), vec![0, 1, 2, 3, 4]);
        assert_eq!(thin_evenly(10, 4), vec![0, 2, 5, 7]);
        let kept = thin_evenly(1_000_003, 300_000);
        assert_eq!(kept.len(), 300_000);
        assert!(kept.windows(2).all(|p| p[1] - p[0] == 3 || p[1] - p[0] == 4));
        // A 10×6 grid with a point on every pixel but the last column.
        let mut c = Cloud {
            width: 10,
            height: 6,
            ..Default::default()
        };
        for y in 0..6u32 {
            for x in 0..9u32 {
                c.xyz.push([x as f32, y as f32, 1.0]);
                c.rgb.push([x as u8, y as u8, 0]);
                c.pixel.push(y * 10 + x);
            }
        }
        assert_eq!(thin_grid(&c, 0).0, c);
        assert_eq!(thin_grid(&c, 60), (c.clone(), (0..54).collect()));
        // Stride 2: a 5×3 grid, every other column and row.
        let (t, kept) = thin_grid(&c, 20);
        assert_eq!((t.width, t.height, t.len()), (5, 3, 15));
        assert_eq!(t.xyz[6], [2.0, 2.0, 1.0]);
        assert_eq!((t.pixel[6], kept[6]), (6, 2 * 9 + 2));
        // Stride 4: 3×2 cells; column 8's points stay, the empty column 9 gives none.
        let (t, _) = thin_grid(&c, 6);
        assert_eq!((t.width, t.height), (3, 2));
        assert_eq!(
            t.xyz
                .iter()
                .map(|p| (p[0] as u32, p[1] as u32))
                .collect::<Vec<_>>(),
            vec![(0, 0), (4, 0), (8, 0), (0, 4), (4, 4), (8, 4)]
        );
    }

    /// A flat 20×20 organised patch at z = 0.5 (1 mm apart) with one point pulled 10 cm towards the camera.
    fn patch() -> Cloud {
        let mut c = Cloud {
            width: 20,
            height: 20,
            ..Default::default()
        };
        for v in 0..20 {
            for u in 0..20 {
                let z = if (u, v) == (7, 9) { 0.4 } else { 0.5 };
                c.xyz.push([u as f32 * 0.001, v as f32 * 0.001, z]);
                c.rgb.push([u as u8, v as u8, 100]);
                c.pixel.push(v * 20 + u);
            }
        }
        c
    }

    #[test]
    fn the_stray_point_is_removed_and_nothing_else() {
        let c = patch();
        let kept = remove_outliers(&c, 2, 2.0);
        assert_eq!(kept.len(), 399);
        assert!(!kept.pixel.contains(&(9 * 20 + 7)));
        // A lone point has no neighbours: dropped.
        let lone = Cloud {
            width: 3,
            height: 3,
            xyz: vec![[0.0, 0.0, 0.5]],
            rgb: vec![[0; 3]],
            pixel: vec![4],
        };
        assert!(remove_outliers(&lone, 1, 2.0).is_empty());
    }

    #[test]
    fn voxels_average_their_points() {
        let mut c = patch();
        c.xyz[9 * 20 + 7][2] = 0.5;
        // 4 mm voxels over a 20 mm × 20 mm patch: 5 × 5 voxels of 16 points each.
        let v = voxel_downsample(&c, 0.004);
        assert_eq!(v.len(), 25);
        assert_eq!(v.pixel[0], 0);
        let first = v.xyz[0];
        assert!(
            (first[0] - 0.0015).abs() < 1e-6 && (first[1] - 0.0015).abs() < 1e-6,
            "{first:?}"
        );
        assert_eq!(v.rgb[0], [2, 2, 100]);
    }
}

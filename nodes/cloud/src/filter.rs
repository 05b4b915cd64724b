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

#[cfg(test)]
mod tests {
    use super::*;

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

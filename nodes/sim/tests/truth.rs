//! The simulator's ground truth is exact: warping the right image by it reproduces the left, the
//! Mech-Mind depth agrees with ZED-left depth through the true transform, and seeds are deterministic.

use nalgebra::Point3;
use plantstereo_sim::{render, FrameSet, Scene, SceneConfig};

fn bilinear(img: &image::RgbImage, x: f64, y: usize, channel: usize) -> Option<f64> {
    if x < 0.0 || x >= (img.width() - 1) as f64 {
        return None;
    }
    let x0 = x.floor();
    let f = x - x0;
    let a = img.get_pixel(x0 as u32, y as u32).0[channel] as f64;
    let b = img.get_pixel(x0 as u32 + 1, y as u32).0[channel] as f64;
    Some(a + (b - a) * f)
}

/// Mean |left − right warped by (GT + shift)| over non-occluded pixels away from depth edges.
fn warp_error(frames: &FrameSet, shift: f32) -> f64 {
    let t = &frames.truth;
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 0..t.height {
        for x in 2..t.width - 2 {
            let k = y * t.width + x;
            if !t.visible_right[k] || t.disparity[k] <= 0.0 {
                continue;
            }
            // Skip depth discontinuities, where a pixel mixes two surfaces.
            let edge =
                (-2i64..=2).any(|dx| (t.disparity[(k as i64 + dx) as usize] - t.disparity[k]).abs() > 0.5);
            if edge {
                continue;
            }
            let xr = x as f64 - (t.disparity[k] + shift) as f64;
            for c in 0..3 {
                if let Some(r) = bilinear(&frames.right, xr, y, c) {
                    sum += (frames.left.get_pixel(x as u32, y as u32).0[c] as f64 - r).abs();
                    n += 1;
                }
            }
        }
    }
    assert!(n > 500_000, "only {n} samples compared");
    sum / n as f64
}

#[test]
fn warping_the_right_image_by_the_truth_reproduces_the_left() {
    let scene = Scene::build(&SceneConfig::default());
    let frames = render(&scene, 0);
    let exact = warp_error(&frames, 0.0);
    let off = warp_error(&frames, 0.5);
    eprintln!("mean |L − warp(R)|: {exact:.2} grey levels at the truth, {off:.2} with +0.5 px");
    // Noise (σ 1.5 per image: E|n₁ − n₂| ≈ 1.7) and the 1.5 % gain difference give ≈ 2; half a pixel off is worse.
    let threshold = 2.5;
    assert!(exact < threshold, "{exact}");
    assert!(off > threshold, "{off}: a 0.5 px error must fail the test");
}

#[test]
fn mech_depth_agrees_with_zed_depth_through_the_true_transform() {
    let scene = Scene::build(&SceneConfig::default());
    let frames = render(&scene, 0);
    let (mech, left) = (&scene.rig.mech.intrinsics, &scene.rig.left.intrinsics);
    let iso = scene.rig.mech_to_zed;
    let t = &frames.truth;
    let mut errors: Vec<f64> = Vec::new();
    let mut occluded = 0usize;
    for v in (0..mech.height).step_by(3) {
        for u in (0..mech.width).step_by(3) {
            let z_mm = frames.mech_depth_mm[v * mech.width + u] as f64;
            if z_mm.is_nan() || z_mm <= 0.0 {
                continue;
            }
            let z = z_mm * 1e-3;
            let p_mech = Point3::new(
                (u as f64 - mech.cx) / mech.fx * z,
                (v as f64 - mech.cy) / mech.fy * z,
                z,
            );
            let p = iso * p_mech;
            let (x, y) = (left.fx * p.x / p.z + left.cx, left.fy * p.y / p.z + left.cy);
            let (xi, yi) = (x.round(), y.round());
            if xi < 1.0 || yi < 1.0 || xi >= (t.width - 1) as f64 || yi >= (t.height - 1) as f64 {
                continue;
            }
            let k = yi as usize * t.width + xi as usize;
            // Compare on smooth surfaces only (pixel rounding across an edge hits another surface).
            let zs: Vec<f32> = [k - 1, k + 1, k - t.width, k + t.width]
                .iter()
                .map(|&j| t.depth[j])
                .collect();
            if zs.iter().any(|&zn| (zn - t.depth[k]).abs() > 0.002) || t.depth[k] == 0.0 {
                continue;
            }
            // Interpolate ZED depth at the exact sub-pixel position along the local gradient.
            let gx = (t.depth[k + 1] - t.depth[k - 1]) as f64 / 2.0;
            let gy = (t.depth[k + t.width] - t.depth[k - t.width]) as f64 / 2.0;
            let z_zed = t.depth[k] as f64 + gx * (x - xi) + gy * (y - yi);
            if z_zed < p.z - 0.003 {
                occluded += 1; // ZED-left sees a nearer surface in front of this point
                continue;
            }
            errors.push((p.z - z_zed).abs());
        }
    }
    errors.sort_by(f64::total_cmp);
    let at = |q: f64| errors[((errors.len() - 1) as f64 * q) as usize] * 1e3;
    eprintln!(
        "{} Mech-Mind points ({occluded} occluded from ZED-left): |Z_mech→ZED − Z_ZED| median {:.3} mm, p99 {:.3} mm, p99.9 {:.3} mm",
        errors.len(),
        at(0.5),
        at(0.99),
        at(0.999)
    );
    assert!(errors.len() > 50_000, "{}", errors.len());
    assert!(at(0.5) < 0.15, "median {} mm", at(0.5));
    assert!(at(0.99) < 1.0, "p99 {} mm", at(0.99));
}

#[test]
fn same_seed_gives_identical_outputs() {
    let config = SceneConfig {
        seed: 42,
        ..Default::default()
    };
    let a = render(&Scene::build(&config), 1);
    let b = render(&Scene::build(&config), 1);
    assert!(a.left == b.left && a.right == b.right, "images differ");
    assert_eq!(a.truth.disparity, b.truth.disparity);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.mech_depth_mm), bits(&b.mech_depth_mm));
    let other = render(
        &Scene::build(&SceneConfig {
            seed: 43,
            ..Default::default()
        }),
        1,
    );
    assert!(other.left != a.left, "another seed gives another scene");
}

//! Shared by the accuracy test and the benchmark: a registration and a depth image for a simulated scene.

use plantstereo_register::{DepthMetres, Registration};
use plantstereo_sim::{FrameSet, Scene};

/// The registration of the scene's rig (its true transform) and the frame's Mech-Mind depth in metres.
pub fn registration_and_depth(scene: &Scene, frames: &FrameSet) -> (Registration, DepthMetres) {
    let rig = &scene.rig;
    let reg = Registration::new(
        rig.mech.intrinsics,
        rig.left.intrinsics,
        rig.mech_to_zed,
        rig.focal,
        rig.baseline,
        0.03,
    );
    let depth = DepthMetres {
        width: rig.mech.intrinsics.width,
        height: rig.mech.intrinsics.height,
        data: frames
            .mech_depth_mm
            .iter()
            .map(|mm| if *mm > 0.0 { mm * 1e-3 } else { f32::NAN })
            .collect(),
    };
    (reg, depth)
}

/// The straightforward registration, to measure ours against: every depth pixel through the isometry in
/// f64 (`map_point`), then in `mesh` mode both triangles of every quad rasterised over their bounding
/// boxes with barycentric 1/Z (a triangle across a depth jump of more than `max_jump` skipped, a quad
/// with one invalid corner drawn as its one valid triangle), in `nearest` mode each point into its
/// rounded pixel; the nearest surface wins. Returns the disparity (NaN where empty).
pub fn straightforward(
    reg: &Registration,
    depth: &DepthMetres,
    mode: plantstereo_register::Mode,
) -> Vec<f32> {
    use plantstereo_register::register::map_point;
    use plantstereo_register::Mode;
    let (w, h) = (reg.zed.width, reg.zed.height);
    let cw = reg.depth_camera.width;
    let mapped: Vec<Option<(f64, f64, f64)>> = depth
        .data
        .iter()
        .enumerate()
        .map(|(i, &z)| {
            let (u, v) = ((i % cw) as f64, (i / cw) as f64);
            let (x, y, zz) = map_point(reg, u, v, z as f64);
            (z.is_finite() && z > 0.0 && zz > 0.0).then_some((x, y, 1.0 / zz))
        })
        .collect();
    let mut zbuf = vec![0.0f64; w * h];
    let mut keep = |x: i64, y: i64, inv_z: f64| {
        if (0..w as i64).contains(&x) && (0..h as i64).contains(&y) {
            let k = y as usize * w + x as usize;
            zbuf[k] = zbuf[k].max(inv_z);
        }
    };
    match mode {
        Mode::Nearest => {
            for &(x, y, inv_z) in mapped.iter().flatten() {
                keep((x + 0.5).floor() as i64, (y + 0.5).floor() as i64, inv_z);
            }
        }
        Mode::Mesh => {
            let rows = depth.height;
            for v in 0..rows.saturating_sub(1) {
                for u in 0..cw - 1 {
                    let at = |du: usize, dv: usize| mapped[(v + dv) * cw + u + du];
                    let (a, b, c, d) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
                    let triangles = match (a, b, c, d) {
                        (Some(a), Some(b), Some(c), Some(d)) => vec![[a, b, d], [a, d, c]],
                        (None, Some(b), Some(c), Some(d)) => vec![[b, d, c]],
                        (Some(a), None, Some(c), Some(d)) => vec![[a, d, c]],
                        (Some(a), Some(b), None, Some(d)) => vec![[a, b, d]],
                        (Some(a), Some(b), Some(c), None) => vec![[a, b, c]],
                        _ => vec![],
                    };
                    for [p, q, r] in triangles {
                        let near = p.2.max(q.2).max(r.2);
                        let far = p.2.min(q.2).min(r.2);
                        if near > far * (1.0 + reg.max_jump) {
                            continue;
                        }
                        let area = (q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0);
                        if area.abs() < 1e-12 {
                            continue;
                        }
                        let (x0, x1) = (p.0.min(q.0).min(r.0).ceil(), p.0.max(q.0).max(r.0).floor());
                        let (y0, y1) = (p.1.min(q.1).min(r.1).ceil(), p.1.max(q.1).max(r.1).floor());
                        for y in (y0.max(0.0) as i64)..=(y1.min(h as f64 - 1.0) as i64) {
                            for x in (x0.max(0.0) as i64)..=(x1.min(w as f64 - 1.0) as i64) {
                                let (px, py) = (x as f64, y as f64);
                                let la = ((r.0 - q.0) * (py - q.1) - (r.1 - q.1) * (px - q.0)) / area;
                                let lb = ((p.0 - r.0) * (py - r.1) - (p.1 - r.1) * (px - r.0)) / area;
                                let lc = 1.0 - la - lb;
                                if la >= -1e-5 && lb >= -1e-5 && lc >= -1e-5 {
                                    keep(x, y, la * p.2 + lb * q.2 + lc * r.2);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    let fb = reg.focal * reg.baseline;
    zbuf.iter()
        .map(|&iz| if iz > 0.0 { (fb * iz) as f32 } else { f32::NAN })
        .collect()
}

/// Mean |Δ(x, y)| (px) between the depth points mapped by `a` and by `b` (every 7th depth pixel): the
/// registration error of `b` when `a` is the truth.
pub fn true_error(a: &Registration, b: &Registration, depth: &DepthMetres) -> f64 {
    use plantstereo_register::register::map_point;
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, z) in depth.data.iter().enumerate().step_by(7) {
        if !z.is_finite() {
            continue;
        }
        let (u, v) = ((k % depth.width) as f64, (k / depth.width) as f64);
        let (pa, pb) = (map_point(a, u, v, *z as f64), map_point(b, u, v, *z as f64));
        sum += (pa.0 - pb.0).hypot(pa.1 - pb.1);
        n += 1;
    }
    sum / n as f64
}

/// The stereo reference the registration is checked against: SGM (node defaults) as the stereo node
/// runs it with `roi: auto` (over where the depth camera looks, its true disparity range there), only
/// its matches that pass the photometric check (what dense mode marks matched; raw SGM's edges stand
/// out 1–2 px, foreground fattening). NaN elsewhere, on the whole frame.
pub fn checked_stereo(frames: &FrameSet) -> plantstereo_stereo::DisparityMap {
    use plantstereo_msgs::camera_model::PinholeCamera;
    use plantstereo_msgs::std_msgs::Header;
    use plantstereo_stereo::matcher::Matcher;
    use plantstereo_stereo::window::{value_range, window_for};
    let sgm = plantstereo_stereo::matcher::MatcherConfig::default_sgm();
    let t = &frames.truth;
    let (w, h) = (frames.left.width(), frames.left.height());
    // Where the depth camera looks (roi auto: the register node's window), as the stereo node matches it.
    let registered = t.registered_disparity();
    let region = plantstereo_runtime::roi::footprint_window(&registered, w, h).unwrap();
    let window = window_for(
        value_range(&region.crop(&t.disparity, w as usize, 1)).unwrap(),
        8.0,
        16,
    );
    let info = |tx: f64| {
        PinholeCamera::rectified("zed", w, h, 1.0, 1.0, 0.0, 0.0, tx).to_camera_info(Header::default())
    };
    let found = plantstereo_stereo::region::match_region(
        &Matcher::Sgm(sgm),
        (&frames.left, &frames.right),
        (&info(0.0), &info(-0.1)),
        region,
        window,
        false,
    )
    .unwrap();
    // On the whole frame, NaN around the window.
    let data = region
        .place(&found.map.data, w as usize, h as usize, f32::NAN)
        .unwrap();
    let mut stereo = plantstereo_stereo::DisparityMap {
        width: w as usize,
        height: h as usize,
        data,
    };
    plantstereo_stereo::dense::photometric_check(
        &mut stereo,
        &frames.left,
        &frames.right,
        &Default::default(),
    );
    stereo
}

/// Spearman's rank correlation.
pub fn rank_correlation(pairs: &[(f64, f64)]) -> f64 {
    let ranks = |pick: fn(&(f64, f64)) -> f64| {
        let mut order: Vec<usize> = (0..pairs.len()).collect();
        order.sort_by(|&i, &j| pick(&pairs[i]).total_cmp(&pick(&pairs[j])));
        let mut r = vec![0.0; pairs.len()];
        for (rank, i) in order.into_iter().enumerate() {
            r[i] = rank as f64;
        }
        r
    };
    let (a, b) = (ranks(|p| p.0), ranks(|p| p.1));
    let n = pairs.len() as f64;
    let d2: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum();
    1.0 - 6.0 * d2 / (n * (n * n - 1.0))
}

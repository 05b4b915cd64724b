//! SGM accuracy: sub-pixel on a slanted textured plane, occlusions invalidated by the left-right check,
//! and on simulated plant scenes.

use image::RgbImage;
use plantstereo_sim::noise::fbm;
use plantstereo_stereo::sgm::{compute, Paths, SgmParams};
use plantstereo_stereo::Window;

/// A rectified pair of a textured plane with disparity d(x, y) = a + b·x + c·y, 3×3 supersampled.
fn slanted_pair(w: u32, h: u32, a: f64, b: f64, c: f64) -> (RgbImage, RgbImage, Vec<f32>) {
    let texture = |u: f64, v: f64| {
        let n = fbm(7, u / 2.5, v / 2.5, 4);
        (40.0 + 180.0 * n).clamp(0.0, 255.0)
    };
    let render = |f: &dyn Fn(f64, f64) -> f64| {
        RgbImage::from_fn(w, h, |x, y| {
            let mut sum = 0.0;
            for sy in 0..3 {
                for sx in 0..3 {
                    sum += f(
                        x as f64 + (sx as f64 - 1.0) / 3.0,
                        y as f64 + (sy as f64 - 1.0) / 3.0,
                    );
                }
            }
            let v = (sum / 9.0).round() as u8;
            image::Rgb([v, v, v])
        })
    };
    let left = render(&|x, y| texture(x, y));
    // A right pixel xr shows the left point x with x − d(x) = xr.
    let right = render(&|xr, y| texture((xr + a + c * y) / (1.0 - b), y));
    let truth = (0..h)
        .flat_map(|y| (0..w).map(move |x| (a + b * x as f64 + c * y as f64) as f32))
        .collect();
    (left, right, truth)
}

/// The paper's crop of HD2K (disparities of 176..272), which these tests' windows and bounds are for.
fn paper_crop() -> plantstereo_sim::SceneConfig {
    plantstereo_sim::SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap()
}

#[test]
fn slanted_plane_is_matched_to_a_fifth_of_a_pixel_in_every_path_mode() {
    let (w, h) = (420u32, 240u32);
    let (left, right, truth) = slanted_pair(w, h, 215.0, 0.02, 0.005);
    let window = Window {
        min_disparity: 192,
        num_disparities: 64,
    };
    // Columns left of min + num − 1 are not searched (OpenCV's convention); of the rest most must be found.
    let first = (window.min_disparity + window.num_disparities as i32 - 1) as usize;
    let matchable = truth
        .iter()
        .enumerate()
        .filter(|(k, _)| k % w as usize >= first)
        .count();
    for paths in [Paths::Three, Paths::Four, Paths::Five, Paths::Eight] {
        let params = SgmParams {
            paths,
            ..Default::default()
        };
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| compute(&left, &right, window, &params)).unwrap()
        };
        let map = on(1);
        // The pipeline over two threads computes exactly what one thread does.
        assert_eq!(
            map.data.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            on(2).data.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            "{paths:?}: 1 and 2 threads differ"
        );
        let (mut err, mut n) = (0.0f64, 0usize);
        for (d, t) in map.data.iter().zip(&truth) {
            if d.is_finite() {
                err += (d - t).abs() as f64;
                n += 1;
            }
        }
        let epe = err / n as f64;
        eprintln!(
            "slanted plane, {paths:?} paths: EPE {epe:.3} px over {n} pixels ({:.1} % of the matchable)",
            100.0 * n as f64 / matchable as f64
        );
        assert!(epe <= 0.2, "{paths:?}: EPE {epe}");
        assert!(n as f64 > 0.9 * matchable as f64, "{paths:?}: {n} of {matchable}");
    }
}

#[test]
fn a_window_of_the_pair_matches_as_the_whole_frame_does() {
    use plantstereo_msgs::camera_model::PinholeCamera;
    use plantstereo_msgs::roi::Window as Region;
    use plantstereo_msgs::std_msgs::Header;
    use plantstereo_stereo::matcher::{Matcher, MatcherConfig};
    use plantstereo_stereo::region::{match_region, widened};
    let (w, h) = (640u32, 200u32);
    let (left, right, _) = slanted_pair(w, h, 100.0, 0.01, 0.01);
    let window = Window {
        min_disparity: 96,
        num_disparities: 48,
    };
    let info = |tx: f64| {
        PinholeCamera::rectified("zed", w, h, 700.0, 700.0, 320.0, 100.0, tx)
            .to_camera_info(Header::default())
    };
    let (li, ri) = (info(0.0), info(-700.0 * 0.12));
    // The node's SGM (full borders); the frame matched whole, and windows of it.
    let params = MatcherConfig::default_sgm();
    let matcher = Matcher::Sgm(params);
    let full = compute(&left, &right, window, &params).unwrap();
    let compare = |region: Region, columns: std::ops::Range<u32>| {
        let found = match_region(&matcher, (&left, &right), (&li, &ri), region, window, false).unwrap();
        assert_eq!(
            (found.map.width as u32, found.map.height as u32),
            (region.width, region.height)
        );
        assert_eq!(
            (
                found.info.roi.x_offset,
                found.info.roi.y_offset,
                found.info.roi.width
            ),
            (region.x, region.y, region.width)
        );
        assert_eq!(
            (found.rig.left.cx(), found.rig.left.cy()),
            (320.0 - region.x as f64, 100.0 - region.y as f64)
        );
        // Away from the window's top and bottom (where SGM's vertical paths start afresh), the same
        // disparities at the same frame pixels from the window's padding (roi::PAD, 8 px) on.
        let (mut diffs, mut compared, mut disagree) = (Vec::new(), 0, 0);
        for y in 8..region.height as usize - 8 {
            for x in columns.clone() {
                let a = found.map.data[y * region.width as usize + (x - region.x) as usize];
                let b = full.data[(y + region.y as usize) * w as usize + x as usize];
                disagree += usize::from(a.is_finite() != b.is_finite());
                if a.is_finite() && b.is_finite() {
                    diffs.push((a - b).abs());
                }
                compared += 1;
            }
        }
        assert!(diffs.len() > compared * 9 / 10, "{} of {compared}", diffs.len());
        assert!(
            disagree * 100 < compared,
            "{region}: matched in one, not the other: {disagree} of {compared}"
        );
        diffs.sort_by(f32::total_cmp);
        let (median, p95) = (diffs[diffs.len() / 2], diffs[diffs.len() * 95 / 100]);
        eprintln!("{region} vs frame: median {median} px, 95th percentile {p95} px");
        assert!(
            median < 0.01 && p95 < 0.05,
            "{region}: median {median}, p95 {p95}"
        );
    };
    // A window with the search's reach (min + D = 144 px) to its left: cut 144 px wider, matched from
    // the window's first column on.
    let region = Region {
        x: 300,
        y: 40,
        width: 176,
        height: 128,
    };
    assert_eq!(
        widened(region, window),
        (
            Region {
                x: 156,
                width: 320,
                ..region
            },
            144
        )
    );
    compare(region, 308..476);
    // Near the frame's left edge the reach is clipped: the node's borders there, as on the frame.
    let edge = Region { x: 112, ..region };
    assert_eq!(
        widened(edge, window),
        (
            Region {
                x: 0,
                width: 288,
                ..edge
            },
            112
        )
    );
    compare(edge, 120..288);
    let outside = Region { x: 500, ..region };
    assert!(
        match_region(&matcher, (&left, &right), (&li, &ri), outside, window, false)
            .unwrap_err()
            .to_string()
            .starts_with("parameter roi: window [500, 40, 176, 128]")
    );
}

#[test]
fn simulated_plants_are_matched_and_occlusions_rejected() {
    use plantstereo_sim::{render, PlantKind, Scene};
    // The paper's crop of HD2K: disparities of 200–260 px.
    let mut config = paper_crop();
    config.scene.plant = PlantKind::Spinach;
    let frames = render(&Scene::build(&config), 0);
    let t = &frames.truth;
    let window = Window {
        min_disparity: 176,
        num_disparities: 96,
    };
    let map = compute(&frames.left, &frames.right, window, &SgmParams::default()).unwrap();
    let (mut err, mut bad3, mut n, mut occluded, mut occluded_invalid) =
        (0.0f64, 0usize, 0usize, 0usize, 0usize);
    for k in 0..t.disparity.len() {
        let (d, g) = (map.data[k], t.disparity[k]);
        if !t.visible_right[k] && (k % t.width) as i32 >= window.min_disparity + window.num_disparities as i32
        {
            occluded += 1;
            occluded_invalid += d.is_nan() as usize;
        }
        if d.is_finite() && g > 0.0 {
            err += (d - g).abs() as f64;
            bad3 += ((d - g).abs() > 3.0) as usize;
            n += 1;
        }
    }
    let (epe, bad3, density) = (err / n as f64, 100.0 * bad3 as f64 / n as f64, map.density());
    let rejected = occluded_invalid as f64 / occluded as f64;
    eprintln!(
        "spinach: EPE {epe:.2} px, bad-3 {bad3:.2} %, density {:.1} %, occluded pixels rejected {:.1} %",
        density * 100.0,
        rejected * 100.0
    );
    assert!(epe < 1.0 && bad3 < 3.0, "EPE {epe}, bad-3 {bad3}");
    assert!(density > 0.6, "density {density}");
    assert!(
        rejected > 0.6,
        "the left-right check must reject occluded pixels: {rejected}"
    );
}

#[test]
fn block_matching_on_the_slanted_plane() {
    let (w, h) = (420u32, 240u32);
    let (left, right, truth) = slanted_pair(w, h, 215.0, 0.02, 0.005);
    let window = Window {
        min_disparity: 192,
        num_disparities: 64,
    };
    let params = plantstereo_stereo::bm::BmParams::default();
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| plantstereo_stereo::bm::compute(&left, &right, window, &params))
            .unwrap()
    };
    let map = on(1);
    // Strips of rows on three threads give exactly the one-thread result.
    assert_eq!(
        map.data.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
        on(3).data.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
    );
    let too_large = plantstereo_stereo::bm::BmParams {
        block_size: 41,
        pre_filter_cap: 63,
        ..params
    };
    let err = plantstereo_stereo::bm::compute(&left, &right, window, &too_large).unwrap_err();
    assert!(err.to_string().contains("overflow 16 bits"), "{err}");
    let errors: Vec<f64> = map
        .data
        .iter()
        .zip(&truth)
        .filter(|(d, _)| d.is_finite())
        .map(|(d, t)| (d - t).abs() as f64)
        .collect();
    let epe = errors.iter().sum::<f64>() / errors.len() as f64;
    // The block must fit and every disparity be searchable: columns from min + num − 1 + 7, rows 7..h − 7.
    let searchable = (w as usize - (192 + 63 + 7) - 7) * (h as usize - 14);
    eprintln!(
        "BM slanted plane: EPE {epe:.3} px over {} of {searchable} searchable pixels",
        errors.len()
    );
    assert!(epe <= 0.1, "EPE {epe}");
    assert!(errors.len() as f64 > 0.95 * searchable as f64);
}

/// bad-3 (%) and density (share) of `map` against the truth, valid estimates only.
fn bad3_and_density(map: &plantstereo_stereo::DisparityMap, truth: &[f32]) -> (f64, f64) {
    let (mut bad, mut n) = (0usize, 0usize);
    for (d, g) in map.data.iter().zip(truth) {
        if d.is_finite() && *g > 0.0 {
            bad += ((d - g).abs() > 3.0) as usize;
            n += 1;
        }
    }
    (100.0 * bad as f64 / n as f64, map.density())
}

#[test]
fn census_cost_matches_plants_through_a_gain_and_offset_change() {
    use plantstereo_sim::{render, Scene};
    use plantstereo_stereo::sgm::MatchingCost;
    let frames = render(&Scene::build(&paper_crop()), 0);
    let truth = &frames.truth.disparity;
    // The right camera 30 % brighter with an offset of 25 levels: exposure differences between the
    // ZED's two sensors, which census descriptors ignore.
    let mut brighter = frames.right.clone();
    for p in brighter.pixels_mut() {
        for c in p.0.iter_mut() {
            *c = (*c as f32 * 1.3 + 25.0).min(255.0) as u8;
        }
    }
    let window = Window {
        min_disparity: 176,
        num_disparities: 96,
    };
    let (p1, p2) = MatchingCost::Census.penalties();
    assert_eq!((p1, p2), (72, 288));
    assert_eq!(MatchingCost::BirchfieldTomasi.penalties(), (216, 864));
    let census = SgmParams {
        cost: MatchingCost::Census,
        p1,
        p2,
        ..Default::default()
    };
    let run = |right: &RgbImage, params: &SgmParams| {
        bad3_and_density(&compute(&frames.left, right, window, params).unwrap(), truth)
    };
    let (census_bad3, census_density) = run(&frames.right, &census);
    let (census_bright_bad3, census_bright_density) = run(&brighter, &census);
    let (bt_bad3, bt_density) = run(&frames.right, &SgmParams::default());
    let (bt_bright_bad3, bt_bright_density) = run(&brighter, &SgmParams::default());
    eprintln!(
        "census: bad-3 {census_bad3:.2} % density {:.1} %, brighter right {census_bright_bad3:.2} % / {:.1} %; \
         bt: {bt_bad3:.2} % / {:.1} %, brighter right {bt_bright_bad3:.2} % / {:.1} %",
        100.0 * census_density,
        100.0 * census_bright_density,
        100.0 * bt_density,
        100.0 * bt_bright_density
    );
    assert!(census_bad3 < 2.0 && census_density > 0.65, "census on the pair");
    // Census sees the same descriptors after the change; Birchfield–Tomasi's raw term does not.
    assert!(
        (census_bright_bad3 - census_bad3).abs() < 0.2,
        "census bad-3 moved"
    );
    assert!(
        (census_bright_density - census_density).abs() < 0.01,
        "census density moved"
    );
    assert!(
        bt_bright_density < bt_density - 0.02,
        "BT keeps its density: the test pair is too easy"
    );
    assert!(census_bright_density > bt_bright_density + 0.02);
    let err = "sobel".parse::<MatchingCost>().unwrap_err();
    assert!(
        err.to_string().contains("'sobel' is not a matching cost"),
        "{err}"
    );
}

#[test]
fn colour_adaptive_p2_keeps_leaf_edges_where_constant_p2_bridges_them() {
    use plantstereo_sim::{render, PlantKind, Scene};
    // Over the pixels both cameras see: counted bad-3 on plant pixels (an invalid one counts), and
    // ground pixels matched more than 3 px nearer than they are (a leaf's disparity carried onto the
    // ground between its leaflets).
    let score = |frames: &plantstereo_sim::FrameSet, map: &plantstereo_stereo::DisparityMap| {
        let t = &frames.truth;
        let (mut plant, mut plant_bad, mut ground_near) = (0usize, 0usize, 0usize);
        for k in 0..t.disparity.len() {
            if !t.visible_right[k] || (k % t.width) < 176 {
                continue;
            }
            let (d, g) = (map.data[k], t.disparity[k]);
            if t.labels[k] == 2 {
                plant += 1;
                // An invalid estimate (NaN) counts as bad.
                plant_bad += if (d - g).abs() <= 3.0 { 0 } else { 1 };
            }
            ground_near += (t.labels[k] == 1 && d - g > 3.0) as usize;
        }
        (100.0 * plant_bad as f64 / plant as f64, ground_near)
    };
    let window = Window {
        min_disparity: 176,
        num_disparities: 96,
    };
    for kind in [PlantKind::Tomato, PlantKind::Pepper] {
        let mut config = paper_crop();
        config.scene.plant = kind;
        let frames = render(&Scene::build(&config), 0);
        let constant = SgmParams {
            borders: plantstereo_stereo::Borders::Full,
            ..SgmParams::default()
        };
        let adaptive = SgmParams {
            p2_colour_scale: 10,
            ..constant
        };
        let (c_bad, c_near) = score(
            &frames,
            &compute(&frames.left, &frames.right, window, &constant).unwrap(),
        );
        let (a_bad, a_near) = score(
            &frames,
            &compute(&frames.left, &frames.right, window, &adaptive).unwrap(),
        );
        eprintln!(
            "{kind:?}: plant counted bad-3 {c_bad:.2} % → {a_bad:.2} %, ground matched nearer {c_near} → {a_near}"
        );
        assert!(a_bad <= 3.0 && a_bad < 0.8 * c_bad, "{kind:?}: {c_bad} → {a_bad}");
        assert!(
            (a_near as f64) < 0.8 * c_near as f64,
            "{kind:?}: {c_near} → {a_near}"
        );
    }
}

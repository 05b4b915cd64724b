//! What the compact recording costs against `--exact`, on a rendered frame set of the simulator (the
//! ZED-left image, the true disparity as the stereo and the registered one, and the whole cloud of the
//! true depth): each logged through the scene into an .rrd, read back from the file and decoded as a
//! viewer decodes it. The image keeps ≥ 35 dB PSNR, depth is within 1 mm, disparity within 1/32 px, and
//! the file is a fraction of the exact one's.

use std::path::{Path, PathBuf};

use plantstereo_msgs::std_msgs::Header;
use plantstereo_rerun::compact::{psnr, Precision};
use plantstereo_rerun::inspect::{blobs, summarize};
use plantstereo_rerun::scene::{CloudKind, DisparitySource, LEFT_IMAGE};
use plantstereo_rerun::{Scene, SceneOptions};
use plantstereo_sim::output::FrameMessages;
use plantstereo_sim::{render, FrameSet, SceneConfig};

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("plantstereo-{name}-{}.rrd", std::process::id()))
}

/// The cloud node's cloud of the true depth: every pixel with a depth, back-projected through ZED-left.
fn true_cloud(
    scene: &plantstereo_sim::Scene,
    frames: &FrameSet,
) -> plantstereo_msgs::sensor_msgs::PointCloud2 {
    let k = &scene.rig.left.intrinsics;
    let t = &frames.truth;
    let (mut xyz, mut rgb, mut pixel) = (Vec::new(), Vec::new(), Vec::new());
    for (i, &z) in t.depth.iter().enumerate() {
        if z > 0.0 {
            let (u, v) = ((i % t.width) as f64, (i / t.width) as f64);
            let z = z as f64;
            xyz.push([
                ((u - k.cx) * z / k.fx) as f32,
                ((v - k.cy) * z / k.fy) as f32,
                z as f32,
            ]);
            rgb.push(frames.left.get_pixel(u as u32, v as u32).0);
            pixel.push(i as u32);
        }
    }
    let cloud = plantstereo_cloud::Cloud {
        width: xyz.len(),
        height: 1,
        xyz,
        rgb,
        pixel,
    };
    plantstereo_cloud::encode::point_cloud2(&cloud, |_| true, false, Header::default())
}

/// Logs `frames` frame sets (the same rendered one) at `options` into `path`; returns its size.
fn record(
    path: &Path,
    options: SceneOptions,
    msgs: &FrameMessages,
    cloud: &plantstereo_msgs::sensor_msgs::PointCloud2,
    frames: usize,
) -> u64 {
    let rec = rerun::RecordingStreamBuilder::new("plantstereo-test")
        .save(path)
        .unwrap();
    let mut scene = Scene::new(rec.clone(), options).unwrap();
    let registered = msgs.gt_disparity.clone();
    for _ in 0..frames {
        scene.left_image(&msgs.left).unwrap();
        scene
            .disparity(DisparitySource::Stereo, &msgs.gt_disparity, None)
            .unwrap();
        scene
            .disparity(DisparitySource::Registered, &registered, None)
            .unwrap();
        scene.cloud(CloudKind::All, cloud).unwrap();
    }
    rec.flush_blocking().unwrap();
    drop((scene, rec));
    std::fs::metadata(path).unwrap().len()
}

#[test]
fn the_compact_recording_keeps_what_a_viewer_needs_at_a_fraction_of_the_bytes() {
    let scene = plantstereo_sim::Scene::build(
        &SceneConfig::from_yaml("seed: 7\nscene: {plant: tomato}\n", "t.yaml").unwrap(),
    );
    let frames = render(&scene, 0);
    let msgs = FrameMessages::new(&scene, &frames, Default::default());
    let cloud = true_cloud(&scene, &frames);
    let (w, h) = (frames.left.width(), frames.left.height());
    let n = 3;
    let (compact_path, exact_path) = (scratch("compact"), scratch("exact"));
    let compact = record(&compact_path, SceneOptions::default(), &msgs, &cloud, n);
    let exact_options = SceneOptions {
        precision: Precision::Exact,
        view_points: usize::MAX,
        ..Default::default()
    };
    let exact = record(&exact_path, exact_options, &msgs, &cloud, n);
    eprintln!(
        "{w}×{h}, {} cloud points: compact {:.0} kB, exact {:.0} kB per frame set ({:.1}×)",
        cloud.width,
        compact as f64 / n as f64 / 1e3,
        exact as f64 / n as f64 / 1e3,
        exact as f64 / compact as f64
    );
    assert!(compact * 5 < exact, "compact {compact} B, exact {exact} B");

    // The colour image, decoded from the file's JPEG.
    let jpegs = blobs(&compact_path, &format!("/{LEFT_IMAGE}")).unwrap();
    assert_eq!(jpegs.len(), n);
    let shown = image::load_from_memory(&jpegs[0]).unwrap().into_rgb8();
    let db = psnr(frames.left.as_raw(), shown.as_raw());
    eprintln!("ZED-left JPEG: {} kB, PSNR {db:.1} dB", jpegs[0].len() / 1000);
    assert!(db >= 35.0, "PSNR {db:.1} dB");

    // Depth (mm) and disparity (1/16 px), decoded from the file's PNGs, against the truth.
    let decode = |entity: &str| -> Vec<u16> {
        let pngs = blobs(&compact_path, entity).unwrap();
        assert_eq!(pngs.len(), n, "{entity}");
        let img = image::load_from_memory(&pngs[0]).unwrap().into_luma16();
        assert_eq!(img.dimensions(), (w, h), "{entity}");
        img.into_raw()
    };
    let depth = decode("/world/zed_left/stereo_depth");
    let disparity = decode("/disparity/stereo");
    let (mut worst_depth, mut worst_disparity, mut valid) = (0.0f64, 0.0f64, 0usize);
    for (i, (&z, &d)) in frames.truth.depth.iter().zip(&frames.truth.disparity).enumerate() {
        if d > 0.0 {
            valid += 1;
            worst_depth = worst_depth.max((depth[i] as f64 / 1000.0 - z as f64).abs());
            worst_disparity = worst_disparity.max((disparity[i] as f64 / 16.0 - d as f64).abs());
        } else {
            assert_eq!((depth[i], disparity[i]), (0, 0), "pixel {i} has no value");
        }
    }
    eprintln!(
        "{valid} pixels: depth within {:.2} mm, disparity within {worst_disparity:.4} px",
        worst_depth * 1e3
    );
    assert!(valid > (w * h / 4) as usize);
    assert!(worst_depth <= 0.001, "{worst_depth} m");
    assert!(worst_disparity <= 1.0 / 32.0 + 1e-4, "{worst_disparity} px");

    // The file says what it holds: sizes of the encoded images, the cloud thinned for viewing.
    let summary = summarize(&compact_path).unwrap();
    for entity in [
        "/world/zed_left/image",
        "/disparity/registered",
        "/world/zed_left/registered_depth",
    ] {
        assert_eq!(summary[entity].image_sizes, vec![[w, h]; n], "{entity}");
    }
    let points = &summary["/world/cloud/rgb"].points;
    assert!(points.iter().all(|p| *p <= 12_000 && *p > 9_000), "{points:?}");
    let exact_summary = summarize(&exact_path).unwrap();
    assert_eq!(
        exact_summary["/world/cloud/rgb"].points,
        vec![cloud.width as usize; n]
    );
    for p in [compact_path, exact_path] {
        std::fs::remove_file(p).unwrap();
    }
}

#[test]
fn image_every_and_cloud_every_log_every_nth_message() {
    let scene = plantstereo_sim::Scene::build(
        &SceneConfig::from_yaml("seed: 3\nzed: {publish: paper_crop}\n", "t.yaml").unwrap(),
    );
    let frames = render(&scene, 0);
    let msgs = FrameMessages::new(&scene, &frames, Default::default());
    let cloud = true_cloud(&scene, &frames);
    let path = scratch("every");
    let options = SceneOptions {
        image_every: 2,
        cloud_every: 3,
        ..Default::default()
    };
    record(&path, options, &msgs, &cloud, 7);
    let summary = summarize(&path).unwrap();
    // Of 7: the 1st, 3rd, 5th and 7th images; the 1st, 4th and 7th clouds.
    for entity in [
        "/world/zed_left/image",
        "/disparity/stereo",
        "/world/zed_left/stereo_depth",
    ] {
        assert_eq!(summary[entity].rows, 4, "{entity}");
    }
    assert_eq!(summary["/world/cloud/rgb"].rows, 3);
    std::fs::remove_file(path).unwrap();
}

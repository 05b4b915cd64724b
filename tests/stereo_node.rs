//! The stereo node over DDS: a simulator bag is played, the node matches ZED pairs (the newest when it
//! falls behind), and each published disparity equals the library's on the same pair; mismatched input
//! is rejected with a logged reason while the node keeps running. GwcNet (the tiny fixture) runs the same
//! way with the disparity offset.

use std::process::Stdio;
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, loopback, play_bag, scratch_with_bag, stop_node, stop_recorder, Guard,
};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_stereo::matcher::MatcherConfig;
use plantstereo_stereo::messages::{pair_from_messages, to_message};
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::{Borders, Window};

/// The node's SGM: its parameters' defaults (the paper's over the full width, P2 adapted to colour).
fn node_sgm() -> SgmParams {
    let params = MatcherConfig::default_sgm();
    assert_eq!(params.borders, Borders::Full);
    params
}

/// Starts the stereo node with `-p` `params` and a `bag record` of its disparity, sources and
/// camera_info (into `dir`/stereo), then plays `bag` into it, all on domain 83.
fn stereo_over_bag(
    dir: &std::path::Path,
    bag: &std::path::Path,
    params: &[&str],
) -> (Guard, std::process::Child, std::path::PathBuf) {
    let mut command = loopback(bin("stereo"), 83);
    command.arg("--ros-args");
    for p in params {
        command.args(["-p", p]);
    }
    let node = Guard(command.stderr(Stdio::piped()).spawn().unwrap());
    let recorded = dir.join("stereo");
    let recorder = loopback(bin("bag"), 83)
        .args(["record", "-o"])
        .arg(&recorded)
        .args([
            "/plantstereo/stereo/disparity",
            "/plantstereo/stereo/confidence",
            "/plantstereo/stereo/camera_info",
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(play_bag(83, bag, &["--delay", "1.5"]).wait().unwrap().success());
    (node, recorder, recorded)
}

fn recorded_disparities(recorded: &std::path::Path) -> Vec<(u64, DisparityImage)> {
    BagReader::open(recorded)
        .and_then(|b| b.decoded("/plantstereo/stereo/disparity"))
        .unwrap_or_default()
}

/// The ZED pairs and camera_infos a simulator bag holds.
struct Played {
    lefts: Vec<(u64, Image)>,
    rights: Vec<(u64, Image)>,
    infos: (CameraInfo, CameraInfo),
}

impl Played {
    fn read(bag: &std::path::Path) -> Played {
        let input = BagReader::open(bag).unwrap();
        let info = |topic| input.decoded::<CameraInfo>(topic).unwrap().remove(0).1;
        Played {
            lefts: input.decoded("/zed/zed_node/left/color/rect/image").unwrap(),
            rights: input.decoded("/zed/zed_node/right/color/rect/image").unwrap(),
            infos: (
                info("/zed/zed_node/left/color/rect/camera_info"),
                info("/zed/zed_node/right/color/rect/camera_info"),
            ),
        }
    }

    /// The pair a published disparity was computed from (same stamp), as the node decodes it.
    fn pair_of(
        &self,
        msg: &DisparityImage,
    ) -> (
        image::RgbImage,
        image::RgbImage,
        plantstereo_msgs::camera_model::StereoCamera,
        usize,
    ) {
        let k = self
            .lefts
            .iter()
            .position(|(_, l)| l.header.stamp == msg.header.stamp)
            .expect("stamp of a played frame");
        let (l, r, rig) =
            pair_from_messages(&self.lefts[k].1, &self.rights[k].1, &self.infos.0, &self.infos.1).unwrap();
        (l, r, rig, k)
    }
}

#[test]
fn stereo_disparity_over_dds_matches_the_library() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("stereo-node", "frames: {count: 4, rate_hz: 2}\n");

    let (mut node, recorder, recorded) =
        stereo_over_bag(&dir, &sim_bag, &["min_disparity:=72", "num_disparities:=64"]);
    std::thread::sleep(Duration::from_millis(2500));
    // Mismatched pair: same stamp, different sizes; stamped after the bag's frames, so that the pair
    // sync never takes it for an out-of-order message (message_filters drops those, and so does ours).
    let bad = |topic: &str, size: u32| {
        loopback(bin("topic"), 83)
            .args(["pub", topic, "sensor_msgs/msg/Image"])
            .arg(format!("{{header: {{stamp: {{sec: 2100000000, nanosec: 0}}}}, encoding: mono8, width: {size}, height: {size}, step: {size}, data: [{}]}}", vec!["7"; (size * size) as usize].join(",")))
            .args(["--times", "3", "--rate", "5"])
            .spawn()
            .unwrap()
    };
    let (mut a, mut b) = (
        bad("/zed/zed_node/left/color/rect/image", 2),
        bad("/zed/zed_node/right/color/rect/image", 4),
    );
    a.wait().unwrap();
    b.wait().unwrap();
    std::thread::sleep(Duration::from_millis(800));
    stop_recorder(recorder);
    let log = stop_node(&mut node);
    assert!(
        log.contains("rejected: left image is 2×2 but right is 4×4"),
        "{log}"
    );

    let played = Played::read(&sim_bag);
    let got = recorded_disparities(&recorded);
    assert!(got.len() >= 2, "{} disparities", got.len());
    let window = Window {
        min_disparity: 72,
        num_disparities: 64,
    };
    for (_, msg) in &got {
        let (l, r, rig, k) = played.pair_of(msg);
        let map = compute(&l, &r, window, &node_sgm()).unwrap();
        let expected = to_message(&map, played.lefts[k].1.header.clone(), &rig, window, -1.0);
        assert!(
            msg.image.data == expected.image.data,
            "disparity bytes differ from the library's"
        );
        assert_eq!(
            (msg.f, msg.t, msg.min_disparity, msg.max_disparity),
            (expected.f, expected.t, 72.0, 135.0)
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_window_is_matched_and_published_as_image_proc_publishes_a_crop() {
    let _serial = heavy_dds_test();
    // Whole half-HD2K frames, as the ZED wrapper publishes them by default.
    let (dir, sim_bag) = scratch_with_bag("stereo-roi", "frames: {count: 3, rate_hz: 2}\n");
    let (mut node, recorder, recorded) = stereo_over_bag(
        &dir,
        &sim_bag,
        &[
            "min_disparity:=80",
            "num_disparities:=64",
            "roi:=[304, 160, 480, 304]",
        ],
    );
    std::thread::sleep(Duration::from_millis(2500));
    stop_recorder(recorder);
    stop_node(&mut node);

    let played = Played::read(&sim_bag);
    assert_eq!((played.infos.0.width, played.infos.0.height), (1104, 621));
    let got = recorded_disparities(&recorded);
    let infos: Vec<(u64, CameraInfo)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/stereo/camera_info")
        .unwrap();
    assert!(
        got.len() >= 2 && infos.len() == got.len(),
        "{} disparities, {} camera_infos",
        got.len(),
        infos.len()
    );
    let region = plantstereo_msgs::roi::Window {
        x: 304,
        y: 160,
        width: 480,
        height: 304,
    };
    let window = Window {
        min_disparity: 80,
        num_disparities: 64,
    };
    for ((_, msg), (_, info)) in got.iter().zip(&infos) {
        // The crop's camera_info: the frame's size, K and P; the window in roi; stamped as the disparity.
        assert_eq!(info.header, msg.header);
        assert_eq!(
            (info.width, info.height, info.k, info.p),
            (1104, 621, played.infos.0.k, played.infos.0.p)
        );
        let roi = info.roi;
        assert_eq!(
            (roi.x_offset, roi.y_offset, roi.width, roi.height, roi.do_rectify),
            (304, 160, 480, 304, true)
        );
        assert_eq!((msg.image.width, msg.image.height), (480, 304));
        // What the library matches on the window's pixels of the same pair.
        let (l, r, _, k) = played.pair_of(msg);
        // The node matches the window with the search's reach to its left in view.
        let found = plantstereo_stereo::region::match_region(
            &plantstereo_stereo::matcher::Matcher::Sgm(node_sgm()),
            (&l, &r),
            (&played.infos.0, &played.infos.1),
            region,
            window,
            false,
        )
        .unwrap();
        let (map, rig) = (found.map, found.rig);
        let expected = to_message(&map, played.lefts[k].1.header.clone(), &rig, window, -1.0);
        assert!(
            msg.image.data == expected.image.data,
            "disparity bytes differ from the library's on the window"
        );
    }
    // A ROS 2 user's reading (image_geometry's PinholeCameraModel, restated in Python): the same points
    // as the full frame's model at the frame's pixels, where the simulator's truth says.
    let out = plantstereo_e2e::json_output(
        std::process::Command::new(plantstereo_e2e::python())
            .arg(plantstereo_e2e::workspace().join("tests/python/image_geometry_check.py"))
            .arg(&recorded)
            .arg(&sim_bag),
    );
    assert_eq!(out["frames"].as_u64(), Some(got.len() as u64), "{out}");
    assert!(out["points"].as_u64().unwrap() > 50_000, "{out}");
    assert!(out["max_error_m"].as_f64().unwrap() < 1e-6, "{out}");
    assert!(out["median_truth_error_px"].as_f64().unwrap() < 0.5, "{out}");
    assert_eq!(out["rois"], serde_json::json!([[304, 160, 480, 304]]), "{out}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn dense_mode_publishes_the_fill_and_each_pixels_source() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("stereo-dense", "frames: {count: 3, rate_hz: 1}\n");
    let (mut node, recorder, recorded) = stereo_over_bag(
        &dir,
        &sim_bag,
        &["min_disparity:=72", "num_disparities:=64", "dense:=true"],
    );
    std::thread::sleep(Duration::from_millis(3000));
    stop_recorder(recorder);
    stop_node(&mut node);
    let played = Played::read(&sim_bag);
    let bag = BagReader::open(&recorded).unwrap();
    let disparities: Vec<(u64, DisparityImage)> = bag.decoded("/plantstereo/stereo/disparity").unwrap();
    let sources: Vec<(u64, Image)> = bag.decoded("/plantstereo/stereo/confidence").unwrap();
    assert!(
        !disparities.is_empty() && disparities.len() == sources.len(),
        "{} vs {}",
        disparities.len(),
        sources.len()
    );
    let window = Window {
        min_disparity: 72,
        num_disparities: 64,
    };
    for ((_, msg), (_, source)) in disparities.iter().zip(&sources) {
        assert_eq!(
            source.header, msg.header,
            "the source image is stamped as the disparity"
        );
        assert_eq!(
            (source.encoding.as_str(), source.width, source.height),
            ("mono8", msg.image.width, msg.image.height)
        );
        let (l, r, rig, k) = played.pair_of(msg);
        let raw = compute(&l, &r, window, &node_sgm()).unwrap();
        let dense = plantstereo_stereo::dense::densify_for(&raw, &l, &r, &Default::default(), window);
        let expected = to_message(&dense.map, played.lefts[k].1.header.clone(), &rig, window, -1.0);
        assert!(
            msg.image.data == expected.image.data,
            "dense disparity bytes differ from the library's"
        );
        assert_eq!(source.data, dense.source, "sources differ from the library's");
        // Dense: nearly every pixel has a disparity, and the matched ones are marked 1.
        let filled = source.data.iter().filter(|&&s| s >= 2).count();
        let matched = source.data.iter().filter(|&&s| s == 1).count();
        assert!(
            filled > 0 && matched > filled,
            "{matched} matched, {filled} filled"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn gwcnet_disparity_over_dds_matches_the_library_with_the_offset() {
    use plantstereo_stereo::gwcnet::{GwcNet, Runtime};
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag(
        "stereo-node-gwcnet",
        // The paper's crop: plants at 192..255 px, the tiny network's offset window.
        "zed: {publish: paper_crop}\nframes: {count: 2, rate_hz: 1}\n",
    );
    let model = plantstereo_e2e::workspace().join("nodes/stereo/tests/fixtures/gwcnet/tiny-gwcnet-gc.onnx");
    let model_param = format!("model:={}", model.display());
    let (mut node, recorder, recorded) = stereo_over_bag(
        &dir,
        &sim_bag,
        &["method:=gwcnet", &model_param, "min_disparity:=192", "threads:=2"],
    );
    // Wait for the matcher to finish the pair it has (CPU inference takes seconds).
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while std::time::Instant::now() < deadline && recorded_disparities(&recorded).is_empty() {
        std::thread::sleep(Duration::from_millis(500));
    }
    std::thread::sleep(Duration::from_millis(500));
    stop_recorder(recorder);
    let log = stop_node(&mut node);
    assert!(log.contains("GwcNet loaded"), "{log}");
    let played = Played::read(&sim_bag);
    let got = recorded_disparities(&recorded);
    assert!(!got.is_empty(), "no disparity published: {log}");
    let mut net = GwcNet::load(&model, Runtime::Tract, 2).unwrap();
    for (_, msg) in &got {
        let (l, r, _, _) = played.pair_of(msg);
        let map = net.compute(&l, &r, 192).unwrap();
        let published = msg.values().unwrap();
        let (mut max_diff, mut valid) = (0.0f32, 0usize);
        for (x, (a, b)) in published
            .as_raw()
            .iter()
            .zip(&map.data)
            .enumerate()
            .map(|(k, v)| (k % 1046, v))
        {
            assert_eq!(a.is_finite(), b.is_finite(), "validity at x = {x}");
            if x < 192 {
                assert!(a.is_nan(), "the left border x < offset is invalid");
            }
            if a.is_finite() {
                max_diff = max_diff.max((a - b).abs());
                valid += 1;
            }
        }
        assert!(
            max_diff < 1e-3 && valid > 400_000,
            "max |Δ| {max_diff}, {valid} valid"
        );
        assert_eq!(
            (msg.min_disparity, msg.max_disparity, msg.image.width),
            (192.0, 255.0, 1046)
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

//! What the simulator writes: PlantStereo-layout datasets, rosbag2 bags and their messages, checked
//! against the frames rendered in memory.

use std::path::{Path, PathBuf};

use plantstereo_bag::{BagReader, Compression};
use plantstereo_msgs::camera_model::StereoCamera;
use plantstereo_msgs::image_view::ImageView;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_msgs::tf2_msgs::TFMessage;
use plantstereo_sim::output::topics;
use plantstereo_sim::{produce, render, PlantKind, Scene, SceneConfig};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plantstereo-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn read_tiff(path: &Path) -> Vec<f32> {
    let mut decoder = tiff::decoder::Decoder::new(std::fs::File::open(path).unwrap()).unwrap();
    match decoder.read_image().unwrap() {
        tiff::decoder::DecodingResult::F32(v) => v,
        other => panic!(
            "{} is not float32: {:?}",
            path.display(),
            std::mem::discriminant(&other)
        ),
    }
}

#[test]
fn dataset_has_the_plantstereo_layout_and_exact_values() {
    let root = scratch("dataset");
    // The PlantStereo dataset's own images: the paper's crop of HD2K.
    let mut config = SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap();
    config.frames.count = 5;
    let n = produce::write_dataset(
        &config,
        &root,
        &[PlantKind::Spinach, PlantKind::Pepper],
        [0.6, 0.2, 0.2],
    )
    .unwrap();
    assert_eq!(n, 10);
    for plant in ["spinach", "pepper"] {
        for (split, count) in [("training", 3), ("validation", 1), ("testing", 1)] {
            for (folder, ext) in [
                ("left_view", "png"),
                ("right_view", "png"),
                ("disp", "png"),
                ("disp_high_acc", "tiff"),
            ] {
                let files = std::fs::read_dir(root.join(plant).join(split).join(folder))
                    .unwrap()
                    .count();
                assert_eq!(files, count, "{plant}/{split}/{folder}");
                assert!(root
                    .join(plant)
                    .join(split)
                    .join(folder)
                    .join(format!("000000.{ext}"))
                    .exists());
            }
        }
    }
    // The first pepper validation entry is frame 3 of the pepper scene (seed offset 1000).
    let mut pepper = config.clone();
    pepper.scene.plant = PlantKind::Pepper;
    pepper.seed = config.seed + 1000;
    let frames = render(&Scene::build(&pepper), 3);
    let dir = root.join("pepper/validation");
    assert_eq!(
        read_tiff(&dir.join("disp_high_acc/000000.tiff")),
        frames.truth.disparity
    );
    assert_eq!(
        image::open(dir.join("left_view/000000.png")).unwrap().to_rgb8(),
        frames.left
    );
    let disp = image::open(dir.join("disp/000000.png")).unwrap().into_luma16();
    let max = frames.truth.disparity.iter().copied().fold(0.0, f32::max);
    let k = frames.truth.disparity.iter().position(|d| *d == max).unwrap();
    assert_eq!(
        disp.as_raw()[k],
        max.round() as u16,
        "integer disparity of the nearest point ({max})"
    );
    let bits16 = image::open(dir.join("disp/000000.png"))
        .unwrap()
        .as_luma16()
        .is_some();
    assert_eq!(
        bits16,
        max.round() > 255.0,
        "8-bit unless a disparity exceeds 255"
    );
    let truth = std::fs::read_to_string(dir.join("truth.csv")).unwrap();
    assert!(
        truth.starts_with("entry,frame,plant_height_m\n000000,3,0.170000"),
        "{truth}"
    );
    assert!(std::fs::read_to_string(root.join("pepper/scene.yaml"))
        .unwrap()
        .contains("plant: pepper"));
    std::fs::remove_dir_all(root).unwrap();
}

#[test]
fn bag_carries_driver_topics_and_truth() {
    let dir = scratch("bag");
    let mut config = SceneConfig::default();
    config.frames.count = 3;
    config.frames.mech_every = 1;
    produce::write_bag(&config, &dir, Compression::Zstd).unwrap();
    let bag = BagReader::open(&dir).unwrap();
    let info = bag.info.clone().unwrap();
    // Two /tf_static messages (the ZED's tree, the calibration), then 9 messages per frame.
    assert_eq!(info.message_count, 2 + 3 * 9);
    let (zed, mech) = (config.drivers.zed.topics(), config.drivers.depth.topics());
    assert_eq!(zed.left_image, "/zed/zed_node/left/color/rect/image");
    let scene = Scene::build(&config);
    let frame1 = render(&scene, 1);

    let left: Vec<(u64, Image)> = bag.decoded(zed.left_image).unwrap();
    assert_eq!(left.len(), 3);
    assert_eq!(left[0].1.encoding, "bgra8", "as the ZED wrapper publishes");
    assert_eq!(left[0].1.header.frame_id, "zed_left_camera_frame_optical");
    assert_eq!(left[1].0 - left[0].0, 66_666_666, "15 Hz stamps");
    assert_eq!(
        ImageView::new(&left[1].1).unwrap().to_rgb8().unwrap(),
        frame1.left
    );
    let disparity: Vec<(u64, DisparityImage)> = bag.decoded(topics::GT_DISPARITY).unwrap();
    let d = ImageView::new(&disparity[1].1.image).unwrap().to_f32().unwrap();
    assert_eq!(d.as_raw(), &frame1.truth.disparity);
    // The whole half-HD2K frame: f = 1384.4 / 2, disparities of 80–133 px.
    assert!((disparity[1].1.f - 692.2).abs() < 1e-3 && (disparity[1].1.t - 0.1216).abs() < 1e-6);
    assert!(disparity[1].1.min_disparity > 75.0 && disparity[1].1.max_disparity < 140.0);
    assert_eq!((left[1].1.width, left[1].1.height), (1104, 621));

    let infos = |topic| bag.decoded::<CameraInfo>(topic).unwrap();
    let rig =
        StereoCamera::from_camera_infos(&infos(zed.left_info)[0].1, &infos(zed.right_info)[0].1).unwrap();
    assert!((rig.baseline() - 0.1216).abs() < 1e-9 && (rig.focal() - 692.2).abs() < 1e-9);
    let depth: Vec<(u64, Image)> = bag.decoded(mech.depth).unwrap();
    assert_eq!(depth[0].1.encoding, "32FC1");
    assert_eq!((depth[0].1.width, depth[0].1.height), (1920, 1200));
    assert_eq!(
        depth[0].0 - left[0].0,
        4_000_000,
        "Mech-Mind stamps lag by mech_delay_ms"
    );
    let mm = ImageView::new(&depth[1].1).unwrap().to_f32().unwrap();
    assert_eq!(mm.as_raw(), &frame1.mech_depth_mm);
    let valid: Vec<f32> = mm.as_raw().iter().copied().filter(|v| *v > 0.0).collect();
    assert!(
        valid.len() > 1_000_000,
        "most of the Mech-Mind image has depth: {}",
        valid.len()
    );
    assert!(
        valid.iter().all(|v| (500.0..=1000.0).contains(v)),
        "millimetres within the working range"
    );
    assert_eq!(depth[0].1.header.frame_id, "mechmind_camera/depth_map");
    let tf: Vec<(u64, TFMessage)> = bag.decoded(topics::TF_STATIC).unwrap();
    assert_eq!(tf.len(), 2, "the ZED's tree and the calibration");
    let mut buffer = plantstereo_runtime::TfBuffer::new();
    for (_, m) in &tf {
        buffer.insert_static(m);
    }
    // Through the chain depth camera → zed_camera_link → zed_left_camera_frame → optical.
    let iso = buffer
        .lookup(
            "zed_left_camera_frame_optical",
            "mechmind_camera/depth_map",
            Default::default(),
        )
        .unwrap();
    assert!(
        (iso.to_homogeneous() - scene.rig.mech_to_zed.to_homogeneous())
            .abs()
            .max()
            < 1e-9
    );
    let offered = &info
        .topics_with_message_count
        .iter()
        .find(|t| t.topic_metadata.name == topics::TF_STATIC)
        .unwrap();
    assert!(
        offered
            .topic_metadata
            .offered_qos_profiles
            .contains("durability: 1"),
        "/tf_static is latched"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn projector_shadows_and_occlusions_are_marked() {
    // The paper's crop, which the depth camera covers (a whole frame it covers a fifth of).
    let scene = Scene::build(&SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap());
    let frames = render(&scene, 0);
    let t = &frames.truth;
    let count = |v: &[bool]| v.iter().filter(|b| **b).count() as f64 / v.len() as f64;
    let (right, mech) = (count(&t.visible_right), count(&t.visible_mech));
    // Most of ZED-left is seen by the right camera and lit by the projector; leaves hide some soil.
    assert!((0.75..0.995).contains(&right), "visible in right: {right}");
    assert!((0.6..0.995).contains(&mech), "visible in Mech-Mind: {mech}");
    let invalid_mm = frames.mech_depth_mm.iter().filter(|v| **v == 0.0).count();
    assert!(invalid_mm > 10_000, "projector shadows leave holes: {invalid_mm}");
    let plant = t.labels.iter().filter(|l| **l == 2).count() as f64 / t.labels.len() as f64;
    assert!((0.12..0.9).contains(&plant), "plant share of the image: {plant}");
}

#[test]
fn bags_are_byte_identical_for_the_same_seed() {
    let mut config = SceneConfig::default();
    config.frames.count = 2;
    // The bag's own name is inside it (metadata), so both are called `bag`, in different folders.
    let (a, b) = (scratch("same-a"), scratch("same-b"));
    produce::write_bag(&config, &a.join("bag"), Compression::None).unwrap();
    produce::write_bag(&config, &b.join("bag"), Compression::None).unwrap();
    let read = |dir: &Path| std::fs::read(dir.join("bag/bag_0.mcap")).unwrap();
    assert!(read(&a) == read(&b), "same seed, different bag bytes");
    assert_eq!(
        std::fs::read(a.join("bag/metadata.yaml")).unwrap(),
        std::fs::read(b.join("bag/metadata.yaml")).unwrap()
    );
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn pot_and_nan_invalid_depth_options() {
    let mut config = SceneConfig::default();
    config.scene.pot = true;
    config.scene.plant = PlantKind::Tomato;
    config.mech.invalid = plantstereo_sim::config::InvalidDepth::Nan;
    let frames = render(&Scene::build(&config), 0);
    assert!(frames.truth.labels.contains(&3), "the pot is visible");
    assert!(
        frames.mech_depth_mm.iter().any(|v| v.is_nan()),
        "invalid depth is NaN"
    );
    assert!(!frames.mech_depth_mm.contains(&0.0), "and never 0");
    assert!((frames.truth.plant_height - 0.17).abs() < 1e-9);
}

#[test]
fn the_documented_scene_file_is_the_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper_rig.yaml");
    let config = SceneConfig::from_yaml(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    assert_eq!(config, SceneConfig::default());
}

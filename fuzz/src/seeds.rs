//! The seeds of the CDR targets: small messages of each type as the drivers and our nodes send them,
//! encoded by the message crate (fuzz/seeds/<target>/, checked against the encoder by the tests; write
//! them anew with `PLANTSTEREO_WRITE_SEEDS=1 cargo test -p plantstereo_fuzz`). The other targets start
//! from the repository's own files: the rosbag2 fixtures, launch_configs/ and the launch corpus
//! ([`extra_dirs`]).

use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::cdr;
use plantstereo_msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use plantstereo_msgs::image_view::{mono8, FloatImage};
use plantstereo_msgs::plantstereo::RegistrationCheck;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::{DisparityImage, DisparityMeta};
use plantstereo_msgs::tf2_msgs::TFMessage;

fn header(frame: &str) -> Header {
    Header::new(
        Time {
            sec: 1_700_000_000,
            nanosec: 5,
        },
        frame,
    )
}

fn image(encoding: &str, width: u32, height: u32, bpp: u32, pad: u32) -> Image {
    let step = width * bpp + pad;
    Image {
        header: header("zed_left_camera_optical_frame"),
        height,
        width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step,
        data: (0..step * height).map(|i| (i * 37 % 251) as u8).collect(),
    }
}

fn camera_info(width: u32, height: u32, f: f64, tx: f64) -> CameraInfo {
    let (cx, cy) = (f64::from(width) / 2.0 - 0.5, f64::from(height) / 2.0 + 0.25);
    CameraInfo {
        header: header("zed_left_camera_optical_frame"),
        width,
        height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [f, 0.0, cx, tx, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..Default::default()
    }
}

fn transform(parent: &str, child: &str, z: f64, q: Quaternion) -> TransformStamped {
    TransformStamped {
        header: header(parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x: 0.06, y: -0.01, z },
            rotation: q,
        },
    }
}

/// `(target, file name, bytes)` of every CDR seed.
pub fn cdr_seeds() -> Vec<(&'static str, &'static str, Vec<u8>)> {
    let e = |m: &dyn Fn() -> Result<Vec<u8>, cdr::CdrError>| m().expect("a seed encodes");
    let map: Vec<f32> = vec![
        f32::NAN,
        12.5,
        13.0,
        40.25,
        8.0,
        f32::NAN,
        9.5,
        10.0,
        11.0,
        12.0,
        0.5,
        63.0,
    ];
    let meta = DisparityMeta {
        f: 530.0,
        t: 0.12,
        min_disparity: 0.0,
        max_disparity: 64.0,
        delta_d: 1.0 / 16.0,
    };
    let disparity = DisparityImage::from_map(header("zed_left"), 4, 3, &map, -1.0, meta);
    let cloud = plantstereo_cloud::Cloud {
        width: 3,
        height: 1,
        xyz: vec![[0.1, -0.2, 1.5], [f32::NAN, 0.0, 0.0], [0.0, 0.0, 0.7]],
        rgb: vec![[10, 200, 30], [0, 0, 0], [255, 255, 255]],
        pixel: vec![0, 1, 2],
    };
    let cloud = plantstereo_cloud::encode::point_cloud2(&cloud, |_| true, true, header("zed_left"));
    let depth = FloatImage::from_raw(2, 2, vec![0.0, 812.5, f32::NAN, 1204.0]).expect("2×2");
    let turned = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.382_683_432_365_09,
        w: 0.923_879_532_511_287,
    };
    let tf = TFMessage {
        transforms: vec![
            transform("base_link", "zed_camera_link", 0.4, Quaternion::default()),
            transform("zed_camera_link", "mechmind_camera", 0.1, turned),
        ],
    };
    let check = RegistrationCheck {
        header: header("zed_left"),
        measured: true,
        error_px: 0.82,
        points: 4000,
        inliers: 3120,
        median_residual: 0.04,
        refining: true,
        status: "moved 0.82 px".into(),
        transform: tf.transforms[1].transform,
        seconds: 0.031,
    };
    vec![
        (
            "cdr_image",
            "mono8_4x3.cdr",
            e(&|| cdr::encode(&image("mono8", 4, 3, 1, 0))),
        ),
        (
            "cdr_image",
            "bgra8_zed_3x2_padded.cdr",
            e(&|| cdr::encode(&image("bgra8", 3, 2, 4, 4))),
        ),
        (
            "cdr_image",
            "rgb8_2x2.cdr",
            e(&|| cdr::encode(&image("rgb8", 2, 2, 3, 0))),
        ),
        (
            "cdr_image",
            "mono16_2x2.cdr",
            e(&|| cdr::encode(&image("16UC1", 2, 2, 2, 0))),
        ),
        (
            "cdr_image",
            "32fc1_depth_2x2.cdr",
            e(&|| {
                cdr::encode(&plantstereo_msgs::image_view::from_f32(
                    header("mechmind_camera"),
                    &depth,
                ))
            }),
        ),
        (
            "cdr_image",
            "mono8_1x1.cdr",
            e(&|| cdr::encode(&mono8(header("x"), 1, 1, vec![7]))),
        ),
        (
            "cdr_camera_info",
            "zed_960x540.cdr",
            e(&|| cdr::encode(&camera_info(960, 540, 530.0, -63.6))),
        ),
        (
            "cdr_camera_info",
            "mech_eye_1920x1200.cdr",
            e(&|| cdr::encode(&camera_info(1920, 1200, 2400.0, 0.0))),
        ),
        (
            "cdr_disparity_image",
            "disparity_4x3.cdr",
            e(&|| cdr::encode(&disparity)),
        ),
        (
            "cdr_point_cloud2",
            "cloud_3_points.cdr",
            e(&|| cdr::encode(&cloud)),
        ),
        ("cdr_tf_message", "tf_static_chain.cdr", e(&|| cdr::encode(&tf))),
        (
            "cdr_registration_check",
            "check_moved.cdr",
            e(&|| cdr::encode(&check)),
        ),
    ]
}

/// Folders of the repository (relative to its root) whose files also seed `target`.
pub fn extra_dirs(target: &str) -> &'static [&'static str] {
    match target {
        "mcap" | "metadata_yaml" => &["tests/fixtures/rosbag2"],
        "params_file" => &["launch_configs/config"],
        "launch_yaml" => &["launch_configs", "tests/launch_corpus"],
        _ => &[],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .expect("the repository")
            .to_owned()
    }

    fn files(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                files(&path, out);
            } else {
                out.push(path);
            }
        }
    }

    #[test]
    fn the_cdr_seeds_on_disk_are_what_the_encoder_writes() {
        let write = std::env::var_os("PLANTSTEREO_WRITE_SEEDS").is_some();
        for (target, name, bytes) in cdr_seeds() {
            let path = root().join("fuzz/seeds").join(target).join(name);
            if write {
                std::fs::create_dir_all(path.parent().expect("a folder")).expect("seed folder");
                std::fs::write(&path, &bytes).expect("seed written");
            }
            let on_disk = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                on_disk,
                bytes,
                "{} is stale: PLANTSTEREO_WRITE_SEEDS=1 writes it",
                path.display()
            );
        }
    }

    /// Every seed and every file found by fuzzing (fuzz/seeds/<target>/) runs through its target
    /// without a panic, in the normal build: the regression test of what fuzzing found.
    #[test]
    fn every_seed_runs_through_its_target() {
        for (target, run) in crate::TARGETS {
            let mut inputs = Vec::new();
            let seeds = root().join("fuzz/seeds").join(target);
            if seeds.is_dir() {
                files(&seeds, &mut inputs);
            }
            for dir in extra_dirs(target) {
                files(&root().join(dir), &mut inputs);
            }
            assert!(!inputs.is_empty(), "{target} has no seeds");
            for path in inputs {
                let bytes = std::fs::read(&path).expect("a seed");
                run(&bytes);
            }
        }
    }

    #[test]
    fn the_seeds_are_accepted_by_their_readers() {
        // A seed the reader rejects would start the fuzzer outside the code it is meant to reach.
        for (target, name, bytes) in cdr_seeds() {
            let ok = match target {
                "cdr_image" => {
                    let img = crate::decoded::<Image>(&bytes).expect("decodes");
                    plantstereo_msgs::image_view::ImageView::new(&img).is_ok()
                }
                "cdr_camera_info" => {
                    let info = crate::decoded::<CameraInfo>(&bytes).expect("decodes");
                    plantstereo_msgs::camera_model::PinholeCamera::from_camera_info(&info).is_ok()
                }
                "cdr_disparity_image" => crate::decoded::<DisparityImage>(&bytes)
                    .expect("decodes")
                    .values()
                    .is_ok(),
                "cdr_point_cloud2" => {
                    let cloud = crate::decoded::<plantstereo_msgs::sensor_msgs::PointCloud2>(&bytes)
                        .expect("decodes");
                    plantstereo_msgs::cloud_view::CloudView::new(&cloud).map(|v| v.len()) == Ok(3)
                }
                "cdr_tf_message" => {
                    let msg = crate::decoded::<TFMessage>(&bytes).expect("decodes");
                    let mut buffer = plantstereo_runtime::TfBuffer::new();
                    buffer.insert_static(&msg).is_empty()
                        && buffer
                            .lookup("base_link", "mechmind_camera", Time::default())
                            .is_ok()
                }
                _ => crate::decoded::<RegistrationCheck>(&bytes).is_some(),
            };
            assert!(ok, "{target}/{name} is rejected by its reader");
        }
    }
}

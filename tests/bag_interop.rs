//! Bags we write are read by independent readers: rosbags (Humble and Jazzy typestores, byte-identical
//! re-serialisation) and mcap-ros2-support (decoding through the schema texts we embed).

use plantstereo_bag::{BagWriter, Compression, WriterOptions};
use plantstereo_e2e::{python, workspace};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::geometry_msgs::TransformStamped;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2, PointField};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_msgs::tf2_msgs::TFMessage;

#[test]
fn rosbags_and_mcap_ros2_read_our_bags() {
    for compression in [Compression::None, Compression::Zstd] {
        let dir = std::env::temp_dir().join(format!(
            "plantstereo-interop-{}-{compression:?}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let mut bag = BagWriter::create(
            &dir,
            &WriterOptions {
                compression,
                chunk_size: 16 * 1024,
                ..Default::default()
            },
        )
        .unwrap();
        for seq in 0..12u32 {
            let t = 1_700_000_000_000_000_000u64 + seq as u64 * 66_666_667;
            let header = Header::new(Time::from_nanos(t as i64), "zed_left_camera_frame_optical");
            let image = Image {
                header: header.clone(),
                height: 3,
                width: 7,
                encoding: "bgr8".into(),
                is_bigendian: 0,
                step: 21,
                data: (0..63).map(|i| (i + seq) as u8).collect(),
            };
            bag.write("/zed/zed_node/left/color/rect/image", t, &image)
                .unwrap();
            let disparity = DisparityImage {
                header: header.clone(),
                image: Image {
                    encoding: "32FC1".into(),
                    step: 28,
                    data: vec![0x40; 84],
                    ..image.clone()
                },
                f: 1384.4,
                t: 0.1216,
                min_disparity: 192.0,
                max_disparity: 256.0,
                delta_d: 0.0625,
                ..Default::default()
            };
            bag.write("/plantstereo/registered/disparity", t, &disparity)
                .unwrap();
            let cloud = PointCloud2 {
                header: header.clone(),
                height: 1,
                width: 2,
                fields: ["x", "y", "z", "rgb"]
                    .iter()
                    .enumerate()
                    .map(|(i, n)| PointField::new(n, 4 * i as u32, PointField::FLOAT32, 1))
                    .collect(),
                point_step: 16,
                row_step: 32,
                data: vec![1; 32],
                is_dense: true,
                ..Default::default()
            };
            bag.write("/plantstereo/cloud", t, &cloud).unwrap();
            if seq == 0 {
                bag.write(
                    "/zed/zed_node/left/color/rect/camera_info",
                    t,
                    &CameraInfo {
                        header: header.clone(),
                        width: 7,
                        ..Default::default()
                    },
                )
                .unwrap();
                let tf = TFMessage {
                    transforms: vec![TransformStamped {
                        header,
                        child_frame_id: "mechmind".into(),
                        ..Default::default()
                    }],
                };
                bag.write("/tf_static", t, &tf).unwrap();
            }
        }
        bag.finish().unwrap();
        let out = std::process::Command::new(python())
            .arg(workspace().join("tests/python/check_bag.py"))
            .arg(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for reader in ["rosbags", "mcap_ros2"] {
            let counts = &summary[reader];
            assert_eq!(
                counts["/zed/zed_node/left/color/rect/image"], 12,
                "{reader}: {summary}"
            );
            assert_eq!(counts["/plantstereo/registered/disparity"], 12, "{reader}");
            assert_eq!(counts["/plantstereo/cloud"], 12, "{reader}");
            assert_eq!(counts["/zed/zed_node/left/color/rect/camera_info"], 1, "{reader}");
            assert_eq!(counts["/tf_static"], 1, "{reader}");
        }
        assert_eq!(
            summary["types"]["/plantstereo/registered/disparity"],
            "stereo_msgs/msg/DisparityImage"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}

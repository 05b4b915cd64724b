//! CDR golden tests: our encoding of each message is byte-identical to rosbags' (see golden/make_golden.py),
//! and decoding those bytes gives the same values back. Plus property-based round trips.

use std::path::Path;

use plantstereo_msgs::{
    builtin_interfaces::{Duration, Time},
    decode, encode,
    geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3},
    sensor_msgs::{CameraInfo, Image, PointCloud2, PointField, RegionOfInterest},
    std_msgs::Header,
    stereo_msgs::DisparityImage,
    tf2_msgs::TFMessage,
    RosMessage,
};
use proptest::prelude::*;

fn check_golden<M: RosMessage + PartialEq + std::fmt::Debug>() {
    let stem = M::DEF.type_name.replace("/msg/", "__");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{stem}.json"))).unwrap()).unwrap();
    assert_eq!(json["type"], M::DEF.type_name);
    let value: M = serde_json::from_value(json["value"].clone()).unwrap();
    let golden = std::fs::read(dir.join(format!("{stem}.cdr"))).unwrap();
    let ours = encode(&value).unwrap();
    assert_eq!(
        ours,
        golden,
        "{} encodes differently from rosbags",
        M::DEF.type_name
    );
    assert_eq!(
        decode::<M>(&golden).unwrap(),
        value,
        "{} decodes differently",
        M::DEF.type_name
    );
}

macro_rules! golden_tests {
    ($($name:ident: $ty:ty),* $(,)?) => {
        $(#[test] fn $name() { check_golden::<$ty>(); })*
    };
}

golden_tests! {
    golden_time: Time,
    golden_duration: Duration,
    golden_header: Header,
    golden_region_of_interest: RegionOfInterest,
    golden_image: Image,
    golden_camera_info: CameraInfo,
    golden_point_field: PointField,
    golden_point_cloud2: PointCloud2,
    golden_disparity_image: DisparityImage,
    golden_vector3: Vector3,
    golden_quaternion: Quaternion,
    golden_transform: Transform,
    golden_transform_stamped: TransformStamped,
    golden_tf_message: TFMessage,
    golden_clock: plantstereo_msgs::rosgraph_msgs::Clock,
    golden_plant_traits: plantstereo_msgs::plantstereo::PlantTraits,
    golden_eval_metrics: plantstereo_msgs::plantstereo::EvalMetrics,
    golden_registration_check: plantstereo_msgs::plantstereo::RegistrationCheck,
}

#[test]
fn every_definition_has_a_golden_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    for def in plantstereo_msgs::all_definitions() {
        let stem = def.type_name.replace("/msg/", "__");
        assert!(
            dir.join(format!("{stem}.cdr")).exists(),
            "no golden file for {}",
            def.type_name
        );
    }
}

fn header() -> impl Strategy<Value = Header> {
    (any::<i32>(), 0u32..1_000_000_000, "[a-z_/]{0,13}").prop_map(|(sec, nanosec, frame_id)| Header {
        stamp: Time { sec, nanosec },
        frame_id,
    })
}

fn image() -> impl Strategy<Value = Image> {
    (header(), 0u32..5, 0u32..7, "[a-z0-9]{0,6}", any::<u8>(), 0u32..30).prop_flat_map(
        |(header, height, width, encoding, is_bigendian, step)| {
            proptest::collection::vec(any::<u8>(), (height * step) as usize).prop_map(move |data| Image {
                header: header.clone(),
                height,
                width,
                encoding: encoding.clone(),
                is_bigendian,
                step,
                data,
            })
        },
    )
}

fn roi() -> impl Strategy<Value = RegionOfInterest> {
    (
        any::<u32>(),
        any::<u32>(),
        any::<u32>(),
        any::<u32>(),
        any::<bool>(),
    )
        .prop_map(|(x, y, h, w, r)| RegionOfInterest {
            x_offset: x,
            y_offset: y,
            height: h,
            width: w,
            do_rectify: r,
        })
}

fn finite() -> impl Strategy<Value = f64> {
    -1e6f64..1e6
}

proptest! {
    #[test]
    fn image_round_trips(img in image()) {
        prop_assert_eq!(decode::<Image>(&encode(&img).unwrap()).unwrap(), img);
    }

    #[test]
    fn disparity_round_trips(img in image(), f in -1e4f32..1e4, t in -1f32..1., roi in roi(), lo in 0f32..300., hi in 0f32..300.) {
        let msg = DisparityImage { header: img.header.clone(), image: img, f, t, valid_window: roi,
            min_disparity: lo, max_disparity: hi, delta_d: 1.0 / 16.0 };
        prop_assert_eq!(decode::<DisparityImage>(&encode(&msg).unwrap()).unwrap(), msg);
    }

    #[test]
    fn camera_info_round_trips(h in header(), d in proptest::collection::vec(finite(), 0..9),
                               k in proptest::array::uniform9(finite()), p0 in finite(), roi in roi()) {
        let mut p = [0.0; 12];
        p[0] = p0;
        p[3] = -p0 * 0.12;
        let info = CameraInfo { header: h, height: 606, width: 1046, distortion_model: "plumb_bob".into(), d, k,
            r: k, p, binning_x: 0, binning_y: 1, roi };
        prop_assert_eq!(decode::<CameraInfo>(&encode(&info).unwrap()).unwrap(), info);
    }

    #[test]
    fn point_cloud_round_trips(h in header(), names in proptest::collection::vec("[a-z]{1,5}", 0..5),
                               data in proptest::collection::vec(any::<u8>(), 0..64), dense in any::<bool>()) {
        let fields = names.iter().enumerate().map(|(i, n)| PointField::new(n, 4 * i as u32, PointField::FLOAT32, 1)).collect();
        let cloud = PointCloud2 { header: h, height: 1, width: data.len() as u32, fields, is_bigendian: false,
            point_step: 1, row_step: data.len() as u32, data, is_dense: dense };
        prop_assert_eq!(decode::<PointCloud2>(&encode(&cloud).unwrap()).unwrap(), cloud);
    }

    #[test]
    fn tf_message_round_trips(h in header(), children in proptest::collection::vec("[a-z_]{0,9}", 0..4),
                              x in finite(), w in finite()) {
        let transforms = children.into_iter().map(|child_frame_id| TransformStamped {
            header: h.clone(), child_frame_id,
            transform: Transform { translation: Vector3 { x, y: -x, z: w }, rotation: Quaternion { x: 0.0, y: 0.0, z: x, w } },
        }).collect();
        let msg = TFMessage { transforms };
        prop_assert_eq!(decode::<TFMessage>(&encode(&msg).unwrap()).unwrap(), msg);
    }
}

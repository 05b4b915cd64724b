//! What each fuzz target does with its bytes: the reader a node runs on untrusted input, then the
//! checks that follow in the node, and the properties that must hold when the reader accepts them.
//! A target fails on a panic (overflow checks and debug assertions are on), an allocation above
//! libFuzzer's limit or a broken property; every failure found became a unit test in its crate.

use std::path::Path;

use plantstereo_msgs::camera_model::{focal_in_range, PinholeCamera, StereoCamera};
use plantstereo_msgs::cloud_view::CloudView;
use plantstereo_msgs::image_view::ImageView;
use plantstereo_msgs::plantstereo::RegistrationCheck;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_msgs::tf2_msgs::TFMessage;
use plantstereo_msgs::{cdr, RosMessage};

/// `data` as M's CDR (encapsulation header first, as DDS delivers it). What decodes must encode, and
/// decode again to the same bytes.
pub fn decoded<M: RosMessage>(data: &[u8]) -> Option<M> {
    let msg: M = cdr::decode(data).ok()?;
    let once = cdr::encode(&msg).expect("a decoded message encodes");
    let back: M = cdr::decode(&once).expect("an encoded message decodes");
    assert_eq!(
        cdr::encode(&back).expect("encodes"),
        once,
        "the CDR round trip changed a {}",
        M::DEF.type_name
    );
    Some(msg)
}

/// An image topic: the validated view and every conversion a node asks of it.
pub fn image(data: &[u8]) {
    let Some(img) = decoded::<Image>(data) else { return };
    let Ok(view) = ImageView::new(&img) else { return };
    for y in 0..view.height {
        assert_eq!(view.row(y).len(), view.width * view.encoding.bytes_per_pixel());
    }
    let _ = view.to_rgb8();
    let _ = view.to_luma8();
    let _ = view.to_f32();
    let _ = view.to_u16();
}

/// A camera_info: the camera model's validation, alone and as a stereo pair with itself.
pub fn camera_info(data: &[u8]) {
    let Some(info) = decoded::<CameraInfo>(data) else {
        return;
    };
    if let Ok(camera) = PinholeCamera::from_camera_info(&info) {
        assert!(
            focal_in_range(camera.fx()) && focal_in_range(camera.fy()),
            "validated: {camera:?}"
        );
        if let Some(px) = camera.project(&nalgebra::Point3::new(0.1, -0.2, 1.5)) {
            let back = camera.back_project(px.x, px.y, 1.5);
            assert!(
                back.iter().all(|c| c.is_finite()),
                "{camera:?} projects {px} back to {back}"
            );
        }
        let _ = camera.to_camera_info(info.header.clone());
    }
    let _ = StereoCamera::from_camera_infos(&info, &info);
}

/// A disparity image: its values, then the cloud node's whole frame (with a grey left image of its
/// size and a camera_info that fits it), as the cloud node runs it.
pub fn disparity_image(data: &[u8]) {
    let Some(disparity) = decoded::<DisparityImage>(data) else {
        return;
    };
    let Ok(values) = disparity.values() else { return };
    let (w, h) = values.dimensions();
    if u64::from(w) * u64::from(h) > 1 << 16 {
        return;
    }
    let header = disparity.header.clone();
    let image = plantstereo_msgs::image_view::mono8(header.clone(), w, h, vec![128; (w * h) as usize]);
    let (f, cx, cy) = (0.8 * f64::from(w.max(1)), f64::from(w) / 2.0, f64::from(h) / 2.0);
    let info = CameraInfo {
        header,
        width: w,
        height: h,
        k: [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
        p: [f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..Default::default()
    };
    let _ = plantstereo_cloud::frame::process(&disparity, &image, &info, &Default::default());
}

/// A cloud: the checked view, and every point it admits read.
pub fn point_cloud2(data: &[u8]) {
    let Some(cloud) = decoded::<PointCloud2>(data) else {
        return;
    };
    let Ok(view) = CloudView::new(&cloud) else { return };
    for p in 0..view.len().min(1 << 14) {
        let _ = (view.xyz(p), view.rgb(p));
    }
}

/// /tf and /tf_static: the buffer takes what tf2 takes, and every lookup between its frames answers
/// with a rotation.
pub fn tf_message(data: &[u8]) {
    let Some(msg) = decoded::<TFMessage>(data) else {
        return;
    };
    let mut buffer = plantstereo_runtime::TfBuffer::new();
    buffer.insert_static(&msg);
    buffer.insert_dynamic(&msg);
    let frames = buffer.frames();
    let stamp = msg.transforms.first().map(|t| t.header.stamp).unwrap_or_default();
    for target in frames.iter().take(6) {
        for source in frames.iter().take(6) {
            if let Ok(t) = buffer.lookup(target, source, stamp) {
                let norm = t.rotation.quaternion().norm();
                assert!(
                    (norm - 1.0).abs() < 1e-6,
                    "a looked-up rotation is a unit quaternion: {t:?}"
                );
            }
        }
    }
}

/// The registration check (read by rerun_node and by users): decodes and round-trips.
pub fn registration_check(data: &[u8]) {
    let _ = decoded::<RegistrationCheck>(data);
}

/// An MCAP file of a bag: every message the reader yields has a CDR body, and the scan counts them.
pub fn mcap(data: &[u8]) {
    let mut count = 0u64;
    let visited = plantstereo_bag::reader::visit_bytes(data, Path::new("fuzz.mcap"), &mut |_, m| {
        cdr::body(&m.data)?;
        count += 1;
        Ok(true)
    });
    if let Ok((scan, more)) = visited {
        assert!(more, "nothing asked to stop");
        assert_eq!(scan.messages, count, "the scan counts what it yielded");
    }
}

/// A bag's metadata.yaml.
pub fn metadata_yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = plantstereo_bag::metadata::BagInfo::parse(text, "metadata.yaml");
}

/// A params file as the register node reads it: merged for `/register`, its parameters deserialized,
/// validated and made into settings.
pub fn params_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut params = plantstereo_runtime::Parameters::default();
    if params
        .merge_params_file(text, Path::new("params.yaml"), "/register")
        .is_err()
    {
        return;
    }
    let Ok(register) = params.deserialize::<plantstereo_register::params::Params>() else {
        return;
    };
    if register.validate().is_ok() {
        let _ = register.settings();
    }
}

/// A launch file: parsed, each entry's action, and every string's `$(…)` substitutions parsed (not
/// run: `$(command …)` would start programs) and evaluated as a Python expression.
pub fn launch_yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = plantstereo_launch::file::parse(text, "fuzz.launch.yaml") {
        for (i, entry) in file.launch.into_iter().enumerate() {
            if let Ok(action) = entry.action(&format!("entry {i}")) {
                let _ = (action.tag(), action.condition());
            }
        }
    }
    let Ok(value) = serde_yaml::from_str::<serde_yaml::Value>(text) else {
        return;
    };
    let mut strings = Vec::new();
    collect_strings(&value, &mut strings);
    for s in strings.into_iter().take(64) {
        let _ = plantstereo_launch::substitution::parse(s);
        let _ = plantstereo_launch::python_expr::evaluate(s);
    }
}

fn collect_strings<'a>(value: &'a serde_yaml::Value, out: &mut Vec<&'a str>) {
    match value {
        serde_yaml::Value::String(s) => out.push(s),
        serde_yaml::Value::Sequence(items) => items.iter().for_each(|v| collect_strings(v, out)),
        serde_yaml::Value::Mapping(map) => map.iter().for_each(|(k, v)| {
            collect_strings(k, out);
            collect_strings(v, out);
        }),
        serde_yaml::Value::Tagged(t) => collect_strings(&t.value, out),
        _ => {}
    }
}

pub mod seeds;

/// What a target runs on its bytes.
pub type Target = fn(&[u8]);

/// The targets, by name, as `scripts/fuzz` and the seed tests know them.
pub const TARGETS: [(&str, Target); 10] = [
    ("cdr_image", image),
    ("cdr_camera_info", camera_info),
    ("cdr_disparity_image", disparity_image),
    ("cdr_point_cloud2", point_cloud2),
    ("cdr_tf_message", tf_message),
    ("cdr_registration_check", registration_check),
    ("mcap", mcap),
    ("metadata_yaml", metadata_yaml),
    ("params_file", params_file),
    ("launch_yaml", launch_yaml),
];

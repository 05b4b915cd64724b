//! A tf buffer with tf2's semantics: every edge from every `/tf_static` publisher (later messages replace
//! the same child's edge), timed edges from `/tf`, and `lookup(target, source)` composing the chain.
//!
//! Each frame has one parent (the latest message naming it as child decides, as in tf2). Static edges
//! hold for all time; dynamic edges keep [`DYNAMIC_HISTORY`] of samples each and are interpolated at the
//! asked stamp (time 0 means the latest, like `tf2::TimePointZero`). Memory stays bounded: history is
//! pruned by age and by count. Transforms tf2 ignores (a value not finite, a rotation that is not a unit
//! quaternion) are ignored here too, and reported.

use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

use futures::StreamExt as _;
use nalgebra::Isometry3;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::tf2_msgs::TFMessage;
use ros2_client::Subscription;

use crate::RosNode;

/// How long a dynamic edge's samples are kept behind its newest one (tf2's default cache time).
pub const DYNAMIC_HISTORY: Duration = Duration::from_secs(10);
/// At most this many samples per dynamic edge, whatever their stamps.
const MAX_SAMPLES: usize = 1000;

/// Why a lookup failed; every variant names the frames and what is known.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error("frame '{frame}' is not in the tf tree (known frames: {known})")]
    UnknownFrame { frame: String, known: String },
    #[error("no tf chain connects '{target}' and '{from}': '{from}' reaches [{from_chain}], '{target}' reaches [{target_chain}]")]
    NotConnected {
        target: String,
        from: String,
        from_chain: String,
        target_chain: String,
    },
    #[error("tf '{parent}' → '{child}' is known from {first:.3} s to {last:.3} s, not at {at:.3} s (extrapolation)")]
    Extrapolation {
        parent: String,
        child: String,
        first: f64,
        last: f64,
        at: f64,
    },
    #[error("tf frame chain longer than {0} edges: is there a loop?")]
    TooDeep(usize),
}

#[derive(Debug, Clone)]
enum Edge {
    Static(Isometry3<f64>),
    /// Samples in stamp order (ns, pose of the child in the parent).
    Dynamic(VecDeque<(i64, Isometry3<f64>)>),
}

/// How far the squared norm of a transform's quaternion may be from 1: tf2's
/// `QUATERNION_NORMALIZATION_TOLERANCE` (tf2/src/buffer_core.cpp, `BufferCore::setTransformImpl`).
const QUATERNION_NORMALIZATION_TOLERANCE: f64 = 10e-3;

/// What tf2 checks before it stores a transform (`setTransformImpl`): finite values (TF_NAN_INPUT) and a
/// unit quaternion (TF_DENORMALIZED_QUATERNION); tf2 ignores the transform otherwise, and so do we.
fn check(t: &plantstereo_msgs::geometry_msgs::TransformStamped) -> Result<(), String> {
    let (v, q) = (&t.transform.translation, &t.transform.rotation);
    let values = [v.x, v.y, v.z, q.x, q.y, q.z, q.w];
    let edge = format!("'{}' → '{}'", t.header.frame_id, t.child_frame_id);
    if !values.iter().all(|x| x.is_finite()) {
        return Err(format!(
            "ignoring the transform {edge}: a value is not finite (translation {} {} {}, rotation {} {} {} {})",
            v.x, v.y, v.z, q.x, q.y, q.z, q.w
        ));
    }
    let norm2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if (norm2 - 1.0).abs() >= QUATERNION_NORMALIZATION_TOLERANCE {
        return Err(format!(
            "ignoring the transform {edge}: its rotation ({} {} {} {}) is not a unit quaternion (|q|² = {norm2:.4}, tf2 takes 1 ± 0.01)",
            q.x, q.y, q.z, q.w
        ));
    }
    Ok(())
}

/// The tf tree: per child frame, its parent and the edge's transform(s).
#[derive(Debug, Clone, Default)]
pub struct TfBuffer {
    edges: BTreeMap<String, (String, Edge)>,
}

impl TfBuffer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds every transform of a `/tf_static` message; a child already known gets the new edge.
    /// Transforms tf2 would ignore are left out, each with the reason returned.
    pub fn insert_static(&mut self, msg: &TFMessage) -> Vec<String> {
        let mut rejected = Vec::new();
        for t in &msg.transforms {
            if let Err(why) = check(t) {
                rejected.push(why);
                continue;
            }
            let (child, parent) = edge_frames(t);
            self.edges
                .insert(child, (parent, Edge::Static(t.transform.to_isometry())));
        }
        rejected
    }

    /// Adds every transform of a `/tf` message at its stamp; as `insert_static`, transforms tf2 would
    /// ignore are left out and their reasons returned.
    pub fn insert_dynamic(&mut self, msg: &TFMessage) -> Vec<String> {
        let mut rejected = Vec::new();
        for t in &msg.transforms {
            if let Err(why) = check(t) {
                rejected.push(why);
                continue;
            }
            let (child, parent) = edge_frames(t);
            let stamp = t.header.stamp.as_nanos();
            let pose = t.transform.to_isometry();
            let entry = self
                .edges
                .entry(child)
                .or_insert_with(|| (parent.clone(), Edge::Dynamic(VecDeque::new())));
            if entry.0 != parent || matches!(entry.1, Edge::Static(_)) {
                *entry = (parent, Edge::Dynamic(VecDeque::new())); // re-parented: tf2 keeps the latest
            }
            let Edge::Dynamic(samples) = &mut entry.1 else {
                unreachable!("made dynamic above")
            };
            let at = samples.partition_point(|(s, _)| *s <= stamp);
            if at > 0 && samples[at - 1].0 == stamp {
                samples[at - 1].1 = pose;
            } else {
                samples.insert(at, (stamp, pose));
            }
            let newest = samples.back().map(|(s, _)| *s).unwrap_or(stamp);
            let horizon = newest - DYNAMIC_HISTORY.as_nanos() as i64;
            while samples.len() > MAX_SAMPLES || samples.front().is_some_and(|(s, _)| *s < horizon) {
                samples.pop_front();
            }
        }
        rejected
    }

    /// Frames known, sorted (parents and children).
    pub fn frames(&self) -> Vec<String> {
        let mut frames: Vec<String> = self
            .edges
            .iter()
            .flat_map(|(child, (parent, _))| [child.clone(), parent.clone()])
            .collect();
        frames.sort();
        frames.dedup();
        frames
    }

    /// The pose of `source` in `target` (maps points in `source` coordinates into `target`) at `stamp`
    /// (zero: the latest of every dynamic edge).
    pub fn lookup(&self, target: &str, source: &str, stamp: Time) -> Result<Isometry3<f64>, TfError> {
        let (target, source) = (target.trim_start_matches('/'), source.trim_start_matches('/'));
        if target == source {
            return Ok(Isometry3::identity());
        }
        for frame in [target, source] {
            let known_frame = self.edges.contains_key(frame) || self.edges.values().any(|(p, _)| p == frame);
            if !known_frame {
                let known = self.frames();
                return Err(TfError::UnknownFrame {
                    frame: frame.to_owned(),
                    known: if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    },
                });
            }
        }
        let up_source = self.chain_to_root(source)?;
        let up_target = self.chain_to_root(target)?;
        // The nearest common ancestor: the first frame of the source's chain that the target's holds.
        let Some((i_source, i_target)) = up_source
            .iter()
            .enumerate()
            .find_map(|(i, f)| up_target.iter().position(|g| g == f).map(|j| (i, j)))
        else {
            return Err(TfError::NotConnected {
                target: target.to_owned(),
                from: source.to_owned(),
                from_chain: up_source.join(" → "),
                target_chain: up_target.join(" → "),
            });
        };
        let ancestor_from_source = self.compose_up(&up_source[..=i_source], stamp)?;
        let ancestor_from_target = self.compose_up(&up_target[..=i_target], stamp)?;
        Ok(ancestor_from_target.inverse() * ancestor_from_source)
    }

    /// `frame`, its parent, its grandparent, ... up to a frame without parent.
    fn chain_to_root(&self, frame: &str) -> Result<Vec<String>, TfError> {
        let mut chain = vec![frame.to_owned()];
        while let Some((parent, _)) = self.edges.get(chain.last().expect("never empty")) {
            if chain.len() > self.edges.len() {
                return Err(TfError::TooDeep(self.edges.len()));
            }
            chain.push(parent.clone());
        }
        Ok(chain)
    }

    /// The pose of `chain[0]` in `chain[last]`, along child → parent edges.
    fn compose_up(&self, chain: &[String], stamp: Time) -> Result<Isometry3<f64>, TfError> {
        let mut pose = Isometry3::identity();
        for child in &chain[..chain.len() - 1] {
            let (parent, edge) = &self.edges[child];
            pose = edge_pose(parent, child, edge, stamp)? * pose;
        }
        Ok(pose)
    }
}

/// (child, parent) of a transform, without tf1's leading slashes.
fn edge_frames(t: &plantstereo_msgs::geometry_msgs::TransformStamped) -> (String, String) {
    (
        t.child_frame_id.trim_start_matches('/').to_owned(),
        t.header.frame_id.trim_start_matches('/').to_owned(),
    )
}

fn edge_pose(parent: &str, child: &str, edge: &Edge, stamp: Time) -> Result<Isometry3<f64>, TfError> {
    let samples = match edge {
        Edge::Static(pose) => return Ok(*pose),
        Edge::Dynamic(samples) => samples,
    };
    let (first, last) = match (samples.front(), samples.back()) {
        (Some(f), Some(l)) => (f, l),
        _ => unreachable!("a dynamic edge is made with its first sample"),
    };
    let at = stamp.as_nanos();
    if at == 0 {
        return Ok(last.1);
    }
    if at < first.0 || at > last.0 {
        if samples.len() == 1 && at == first.0 {
            return Ok(first.1);
        }
        return Err(TfError::Extrapolation {
            parent: parent.to_owned(),
            child: child.to_owned(),
            first: first.0 as f64 * 1e-9,
            last: last.0 as f64 * 1e-9,
            at: at as f64 * 1e-9,
        });
    }
    let i = samples.partition_point(|(s, _)| *s < at);
    let (t1, p1) = samples[i];
    if t1 == at || i == 0 {
        return Ok(p1);
    }
    let (t0, p0) = samples[i - 1];
    let s = (at - t0) as f64 / (t1 - t0) as f64;
    Ok(p0.lerp_slerp(&p1, s))
}

/// The `/tf_static` and `/tf` subscriptions of a node that uses a [`TfBuffer`], with tf2_ros's listener
/// QoS: static reliable transient-local depth 100 (several latched publishers each replay their message
/// to a late joiner), dynamic reliable depth 100.
pub struct TfListener {
    static_sub: Subscription<TFMessage>,
    dynamic_sub: Subscription<TFMessage>,
}

/// One received tf message, with whether it came on `/tf_static`.
pub type TfUpdate = ros2_client::ReadResult<(bool, TFMessage)>;

impl TfListener {
    pub fn new(node: &mut RosNode) -> anyhow::Result<Self> {
        Ok(TfListener {
            static_sub: node.subscribe::<TFMessage>(
                crate::drivers::ours::TF_STATIC,
                crate::qos::latched().history(ros2_client::qos::History::KeepLast { depth: 100 }),
            )?,
            dynamic_sub: node.subscribe::<TFMessage>(crate::drivers::ours::TF, crate::qos::reliable(100))?,
        })
    }

    /// Both topics as one stream.
    pub fn updates(&self) -> futures::stream::BoxStream<'_, TfUpdate> {
        futures::stream::select(
            self.static_sub
                .async_stream()
                .map(|m| m.map(|(tf, _)| (true, tf))),
            self.dynamic_sub
                .async_stream()
                .map(|m| m.map(|(tf, _)| (false, tf))),
        )
        .boxed()
    }
}

impl TfBuffer {
    /// Applies an update from [`TfListener::updates`]; a message that does not decode is reported.
    /// Transforms tf2 would ignore are reported too (the others of the message are applied).
    pub fn apply(&mut self, update: TfUpdate) -> Result<(), String> {
        let rejected = match update {
            Ok((true, tf)) => self.insert_static(&tf),
            Ok((false, tf)) => self.insert_dynamic(&tf),
            Err(e) => return Err(format!("dropped a tf message that does not decode: {e:?}")),
        };
        if rejected.is_empty() {
            Ok(())
        } else {
            Err(rejected.join("; "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use plantstereo_msgs::geometry_msgs::{Transform, TransformStamped};
    use plantstereo_msgs::std_msgs::Header;

    fn edge(parent: &str, child: &str, pose: Isometry3<f64>, stamp_ns: i64) -> TransformStamped {
        TransformStamped {
            header: Header::new(Time::from_nanos(stamp_ns), parent.to_owned()),
            child_frame_id: child.to_owned(),
            transform: Transform::from_isometry(&pose),
        }
    }

    fn msg(edges: Vec<TransformStamped>) -> TFMessage {
        TFMessage { transforms: edges }
    }

    #[test]
    fn transforms_tf2_ignores_are_ignored_and_named() {
        let good = edge("world", "zed", Isometry3::translation(1.0, 0.0, 0.0), 0);
        let mut zero = edge("zed", "mech", Isometry3::identity(), 0);
        zero.transform.rotation.w = 0.0;
        let mut nan = edge("zed", "cam", Isometry3::identity(), 0);
        nan.transform.translation.y = f64::NAN;
        // 0.7² + 0.7² = 0.98: outside tf2's tolerance; 0.705² · 2 = 0.99405 inside.
        let mut rounded = edge("zed", "arm", Isometry3::identity(), 0);
        (rounded.transform.rotation.z, rounded.transform.rotation.w) = (0.7, 0.7);
        let mut close = edge("zed", "tool", Isometry3::identity(), 0);
        (close.transform.rotation.z, close.transform.rotation.w) = (0.705, 0.705);
        for dynamic in [false, true] {
            let mut buffer = TfBuffer::new();
            let tf = msg(vec![
                good.clone(),
                zero.clone(),
                nan.clone(),
                rounded.clone(),
                close.clone(),
            ]);
            let rejected = if dynamic {
                buffer.insert_dynamic(&tf)
            } else {
                buffer.insert_static(&tf)
            };
            assert_eq!(rejected.len(), 3, "{rejected:?}");
            assert!(rejected[0].contains("'zed' → 'mech'") && rejected[0].contains("not a unit quaternion"));
            assert!(rejected[1].contains("'zed' → 'cam'") && rejected[1].contains("not finite"));
            assert!(rejected[2].contains("|q|² = 0.9800"), "{}", rejected[2]);
            assert_eq!(buffer.frames(), vec!["tool", "world", "zed"]);
            assert!(matches!(
                buffer.lookup("zed", "mech", Time::from_nanos(0)),
                Err(TfError::UnknownFrame { .. })
            ));
            let at = buffer.lookup("world", "tool", Time::from_nanos(0)).unwrap();
            assert!((at.translation.vector.x - 1.0).abs() < 1e-12);
        }
        let mut buffer = TfBuffer::new();
        let err = buffer.apply(Ok((true, msg(vec![zero])))).unwrap_err();
        assert!(err.contains("not a unit quaternion"), "{err}");
    }

    fn pose(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    }

    fn close(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
        (a.to_homogeneous() - b.to_homogeneous()).abs().max() < 1e-9
    }

    /// The ZED's own tree and a calibration hanging off the camera link (as on a robot).
    fn robot_tree() -> (TFMessage, TFMessage, [Isometry3<f64>; 4]) {
        let base_to_link = pose(0.2, 0.0, 0.5, 0.0, 0.3, 0.0);
        let link_to_left = pose(0.0, 0.06, 0.0, 0.0, 0.0, 0.0);
        let left_to_optical = pose(
            0.0,
            0.0,
            0.0,
            -std::f64::consts::FRAC_PI_2,
            0.0,
            -std::f64::consts::FRAC_PI_2,
        );
        let link_to_mech = pose(0.03, -0.05, 0.02, 0.01, -0.14, 0.02);
        let zed = msg(vec![
            edge("base_link", "zed_camera_link", base_to_link, 0),
            edge("zed_camera_link", "zed_left_camera_frame", link_to_left, 0),
            edge(
                "zed_left_camera_frame",
                "zed_left_camera_frame_optical",
                left_to_optical,
                0,
            ),
        ]);
        let calib = msg(vec![edge(
            "zed_camera_link",
            "mechmind_camera/depth_map",
            link_to_mech,
            0,
        )]);
        (
            zed,
            calib,
            [base_to_link, link_to_left, left_to_optical, link_to_mech],
        )
    }

    #[test]
    fn chains_of_three_in_both_directions_and_publishers_in_either_order() {
        let (zed, calib, [base_to_link, link_to_left, left_to_optical, link_to_mech]) = robot_tree();
        // The depth camera in the left optical frame: up one edge (depth → link), down two (link → optical).
        let expected = (link_to_left * left_to_optical).inverse() * link_to_mech;
        for order in [[&zed, &calib], [&calib, &zed]] {
            let mut tf = TfBuffer::new();
            for m in order {
                tf.insert_static(m);
            }
            let got = tf
                .lookup(
                    "zed_left_camera_frame_optical",
                    "mechmind_camera/depth_map",
                    Time::default(),
                )
                .unwrap();
            assert!(close(&got, &expected), "{got} vs {expected}");
            let back = tf
                .lookup(
                    "mechmind_camera/depth_map",
                    "zed_left_camera_frame_optical",
                    Time::default(),
                )
                .unwrap();
            assert!(close(&back, &expected.inverse()));
            // Three edges straight up, and the same chain down.
            let up = tf
                .lookup("base_link", "zed_left_camera_frame_optical", Time::default())
                .unwrap();
            assert!(close(&up, &(base_to_link * link_to_left * left_to_optical)));
            let down = tf
                .lookup("zed_left_camera_frame_optical", "base_link", Time::default())
                .unwrap();
            assert!(close(&down, &up.inverse()));
        }
    }

    #[test]
    fn a_late_or_updated_calibration_replaces_the_edge() {
        let (zed, calib, [_, link_to_left, left_to_optical, link_to_mech]) = robot_tree();
        let mut tf = TfBuffer::new();
        tf.insert_static(&zed);
        let err = tf
            .lookup(
                "zed_left_camera_frame_optical",
                "mechmind_camera/depth_map",
                Time::default(),
            )
            .unwrap_err();
        assert!(
            matches!(&err, TfError::UnknownFrame { frame, known } if frame == "mechmind_camera/depth_map" && known.contains("zed_camera_link")),
            "{err}"
        );
        tf.insert_static(&calib);
        let moved = pose(0.031, -0.05, 0.02, 0.01, -0.14, 0.02);
        tf.insert_static(&msg(vec![edge(
            "zed_camera_link",
            "mechmind_camera/depth_map",
            moved,
            0,
        )]));
        let got = tf
            .lookup(
                "zed_left_camera_frame_optical",
                "mechmind_camera/depth_map",
                Time::default(),
            )
            .unwrap();
        let optical = link_to_left * left_to_optical;
        assert!(close(&got, &(optical.inverse() * moved)));
        assert!(!close(&got, &(optical.inverse() * link_to_mech)));
    }

    #[test]
    fn dynamic_transforms_interpolate_at_the_stamp_and_stay_bounded() {
        let mut tf = TfBuffer::new();
        tf.insert_static(&msg(vec![edge(
            "arm_tool",
            "zed_camera_link",
            pose(0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
            0,
        )]));
        let s = 1_000_000_000i64;
        for k in 0..2000 {
            // The arm moves 1 cm along x per 10 ms.
            let t = 100 * s + k * 10_000_000;
            tf.insert_dynamic(&msg(vec![edge(
                "odom",
                "arm_tool",
                pose(k as f64 * 0.01, 0.0, 0.0, 0.0, 0.0, 0.0),
                t,
            )]));
        }
        let at = Time::from_nanos(100 * s + 1995 * 10_000_000 + 5_000_000);
        let got = tf.lookup("odom", "zed_camera_link", at).unwrap();
        assert!(
            (got.translation.vector - Vector3::new(19.955, 0.0, 0.1)).norm() < 1e-9,
            "{got}"
        );
        let latest = tf.lookup("odom", "zed_camera_link", Time::default()).unwrap();
        assert!((latest.translation.vector.x - 19.99).abs() < 1e-9);
        // Only the last 10 s (and at most 1000 samples) are kept: an old stamp is an extrapolation.
        let err = tf
            .lookup("odom", "zed_camera_link", Time::from_nanos(100 * s))
            .unwrap_err();
        assert!(matches!(err, TfError::Extrapolation { .. }), "{err}");
        assert!(err.to_string().contains("'odom' → 'arm_tool'"), "{err}");
        let Some((_, Edge::Dynamic(samples))) = tf.edges.get("arm_tool") else {
            panic!()
        };
        assert_eq!(samples.len(), MAX_SAMPLES);
    }

    #[test]
    fn a_missing_link_names_the_frames() {
        let mut tf = TfBuffer::new();
        tf.insert_static(&msg(vec![
            edge(
                "zed_camera_link",
                "zed_left_camera_frame",
                Isometry3::identity(),
                0,
            ),
            edge(
                "robot_base",
                "mechmind_camera/depth_map",
                Isometry3::identity(),
                0,
            ),
        ]));
        let err = tf
            .lookup(
                "zed_left_camera_frame",
                "mechmind_camera/depth_map",
                Time::default(),
            )
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no tf chain connects 'zed_left_camera_frame' and 'mechmind_camera/depth_map'")
                && err.contains("mechmind_camera/depth_map → robot_base")
                && err.contains("zed_left_camera_frame → zed_camera_link"),
            "{err}"
        );
        let empty = TfBuffer::new()
            .lookup("a", "b", Time::default())
            .unwrap_err()
            .to_string();
        assert!(
            empty.contains("'a' is not in the tf tree (known frames: none)"),
            "{empty}"
        );
    }
}

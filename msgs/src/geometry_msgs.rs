//! `geometry_msgs`: vectors, quaternions and (stamped) rigid transforms, as carried by `/tf_static`.

use serde::{Deserialize, Serialize};

use crate::ros_message;
use crate::std_msgs::Header;

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(
    Vector3,
    "geometry_msgs/msg/Vector3",
    "float64 x\nfloat64 y\nfloat64 z\n",
    []
);

/// `geometry_msgs/msg/Quaternion` (x, y, z, w; identity is w = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
ros_message!(
    Quaternion,
    "geometry_msgs/msg/Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    []
);

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_message!(
    Transform,
    "geometry_msgs/msg/Transform",
    "Vector3 translation\nQuaternion rotation\n",
    [Vector3, Quaternion]
);

impl Transform {
    /// As a nalgebra isometry (child frame → parent frame).
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let t = nalgebra::Translation3::new(self.translation.x, self.translation.y, self.translation.z);
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            self.rotation.w,
            self.rotation.x,
            self.rotation.y,
            self.rotation.z,
        ));
        nalgebra::Isometry3::from_parts(t, q)
    }

    /// From a nalgebra isometry.
    pub fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Transform {
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        }
    }
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_message!(
    TransformStamped,
    "geometry_msgs/msg/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    [Header, Transform]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isometry_round_trip() {
        let iso = nalgebra::Isometry3::new(
            nalgebra::Vector3::new(0.03682, -0.05459, -0.02353),
            nalgebra::Vector3::new(0.02, -0.14, 0.01),
        );
        let back = Transform::from_isometry(&iso).to_isometry();
        assert!((back.to_homogeneous() - iso.to_homogeneous()).abs().max() < 1e-12);
        assert_eq!(
            Transform::default().to_isometry(),
            nalgebra::Isometry3::identity()
        );
    }
}

//! Pinhole and rectified-stereo camera models in nalgebra, built from `sensor_msgs/CameraInfo`.
//! The right camera's projection carries the baseline: `P[0][3] = Tx = −fx·B`.

use nalgebra::{Matrix3, Matrix3x4, Point2, Point3};

use crate::sensor_msgs::CameraInfo;
use crate::std_msgs::Header;

/// Why a CameraInfo cannot serve as a camera model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("camera_info of frame '{frame}' is uncalibrated: K has fx = {fx}, fy = {fy} (expected > 0)")]
    Uncalibrated { frame: String, fx: f64, fy: f64 },
    #[error("camera_info of frame '{frame}' has a {what} that is not finite: {values:?}")]
    NotFinite {
        frame: String,
        what: &'static str,
        values: Vec<f64>,
    },
    #[error("camera_info of frame '{frame}' has {what} focal lengths fx = {fx}, fy = {fy} px: expected 0 < f ≤ 1e7")]
    Focal {
        frame: String,
        what: &'static str,
        fx: f64,
        fy: f64,
    },
    #[error("camera_info of frame '{frame}' puts the principal point of its {what} at ({cx}, {cy}), far outside its {width}×{height} image (expected within one image size of it)")]
    PrincipalPoint {
        frame: String,
        what: &'static str,
        cx: f64,
        cy: f64,
        width: u32,
        height: u32,
    },
    #[error("camera_info of frame '{frame}' has image size {width}×{height} (expected non-zero)")]
    ZeroSize { frame: String, width: u32, height: u32 },
    #[error("right camera_info '{frame}' has P[0][3] = Tx = {tx}: expected Tx = −fx·B < 0 for a rectified right camera")]
    NoBaseline { frame: String, tx: f64 },
    #[error("camera_info of frame '{frame}' has roi: {error}")]
    Roi {
        frame: String,
        error: crate::roi::WindowError,
    },
    #[error("camera_info of frame '{frame}' has binning {x}×{y}: binned images are not supported (expected 0 or 1)")]
    Binning { frame: String, x: u32, y: u32 },
    #[error("stereo camera_infos cut different windows: left roi at ({left_x}, {left_y}), right at ({right_x}, {right_y}) (a disparity needs the same columns in both)")]
    RoiMismatch {
        left_x: u32,
        left_y: u32,
        right_x: u32,
        right_y: u32,
    },
    #[error("stereo camera_infos differ: left {left_w}×{left_h}, right {right_w}×{right_h}")]
    SizeMismatch {
        left_w: u32,
        left_h: u32,
        right_w: u32,
        right_h: u32,
    },
}

/// The largest focal length a camera_info may give, in pixels: a 10⁷ px focal length is a 100 mm lens
/// on 10 nm pixels. Beyond it a calibration is corrupt, and pixel coordinates overflow integer maths.
pub const MAX_FOCAL_PX: f64 = 1e7;

/// Whether `f` (px) can be a calibrated focal length: 0 < f ≤ [`MAX_FOCAL_PX`] (false for NaN).
pub fn focal_in_range(f: f64) -> bool {
    f > 0.0 && f <= MAX_FOCAL_PX
}

/// The intrinsics alone of an undistorted (rectified) pinhole camera, in pixels: what projection and
/// registration use. The one plain pinhole type of the workspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
}

impl Pinhole {
    /// Whether these intrinsics can project: pixels, finite values and focal lengths in range.
    pub fn is_usable(&self) -> bool {
        self.width > 0
            && self.height > 0
            && [self.cx, self.cy].iter().all(|v| v.is_finite())
            && focal_in_range(self.fx)
            && focal_in_range(self.fy)
    }

    /// Pixel coordinates of a point in the camera frame (z forward), with its depth; `None` behind it.
    pub fn project(&self, p: &nalgebra::Point3<f64>) -> Option<(f64, f64, f64)> {
        (p.z > 1e-9).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy, p.z))
    }
}

impl From<&PinholeCamera> for Pinhole {
    fn from(camera: &PinholeCamera) -> Self {
        Pinhole {
            fx: camera.fx(),
            fy: camera.fy(),
            cx: camera.cx(),
            cy: camera.cy(),
            width: camera.width as usize,
            height: camera.height as usize,
        }
    }
}

/// A pinhole camera: intrinsics K, rectified projection P, distortion.
#[derive(Debug, Clone, PartialEq)]
pub struct PinholeCamera {
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub k: Matrix3<f64>,
    pub r: Matrix3<f64>,
    pub p: Matrix3x4<f64>,
    pub distortion_model: String,
    pub d: Vec<f64>,
}

impl PinholeCamera {
    /// Validates a CameraInfo: finite K, P, R and D; calibrated K (0 < f ≤ [`MAX_FOCAL_PX`], in K and
    /// P); principal points within one image size of the image; non-zero size; no binning. A P of all
    /// zeros is taken as `[K | 0]`. A `roi` makes this the camera of that window of the image, as
    /// image_geometry's `PinholeCameraModel` reads it: the window's size, and K's and P's principal
    /// points moved by its offsets ([`crate::roi`]).
    pub fn from_camera_info(info: &CameraInfo) -> Result<Self, CameraError> {
        let frame = info.header.frame_id.clone();
        for (what, values) in [
            ("K", &info.k[..]),
            ("P", &info.p[..]),
            ("R", &info.r[..]),
            ("D", &info.d[..]),
        ] {
            if !values.iter().all(|v| v.is_finite()) {
                return Err(CameraError::NotFinite {
                    frame,
                    what,
                    values: values.to_vec(),
                });
            }
        }
        let k = Matrix3::from_row_slice(&info.k);
        if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
            return Err(CameraError::Uncalibrated {
                frame,
                fx: k[(0, 0)],
                fy: k[(1, 1)],
            });
        }
        if info.width == 0 || info.height == 0 {
            return Err(CameraError::ZeroSize {
                frame,
                width: info.width,
                height: info.height,
            });
        }
        let mut p = Matrix3x4::from_row_slice(&info.p);
        if p.iter().all(|v| *v == 0.0) {
            p.fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
        }
        let (w, h) = (info.width as f64, info.height as f64);
        for (what, fx, fy, cx, cy) in [
            ("K", k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]),
            ("P", p[(0, 0)], p[(1, 1)], p[(0, 2)], p[(1, 2)]),
        ] {
            if !(focal_in_range(fx) && focal_in_range(fy)) {
                return Err(CameraError::Focal { frame, what, fx, fy });
            }
            if !((-w..=2.0 * w).contains(&cx) && (-h..=2.0 * h).contains(&cy)) {
                return Err(CameraError::PrincipalPoint {
                    frame,
                    what,
                    cx,
                    cy,
                    width: info.width,
                    height: info.height,
                });
            }
        }
        let r = Matrix3::from_row_slice(&info.r);
        let r = if r.iter().all(|v| *v == 0.0) {
            Matrix3::identity()
        } else {
            r
        };
        if info.binning_x > 1 || info.binning_y > 1 {
            return Err(CameraError::Binning {
                frame,
                x: info.binning_x,
                y: info.binning_y,
            });
        }
        let window = crate::roi::Window::of_info(info).map_err(|error| CameraError::Roi {
            frame: frame.clone(),
            error,
        })?;
        let mut k = k;
        let (dx, dy) = (window.x as f64, window.y as f64);
        (k[(0, 2)], k[(1, 2)]) = (k[(0, 2)] - dx, k[(1, 2)] - dy);
        (p[(0, 2)], p[(1, 2)]) = (p[(0, 2)] - dx, p[(1, 2)] - dy);
        Ok(PinholeCamera {
            frame_id: frame,
            width: window.width,
            height: window.height,
            k,
            r,
            p,
            distortion_model: info.distortion_model.clone(),
            d: info.d.clone(),
        })
    }

    /// An ideal rectified camera (no distortion) with `P = [K | (tx, 0, 0)ᵀ]`.
    #[allow(clippy::too_many_arguments)]
    pub fn rectified(
        frame_id: &str,
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        tx: f64,
    ) -> Self {
        let k = Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
        let p = Matrix3x4::new(fx, 0.0, cx, tx, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0);
        PinholeCamera {
            frame_id: frame_id.to_owned(),
            width,
            height,
            k,
            r: Matrix3::identity(),
            p,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
        }
    }

    /// Focal length in x of the rectified projection P.
    pub fn fx(&self) -> f64 {
        self.p[(0, 0)]
    }
    pub fn fy(&self) -> f64 {
        self.p[(1, 1)]
    }
    pub fn cx(&self) -> f64 {
        self.p[(0, 2)]
    }
    pub fn cy(&self) -> f64 {
        self.p[(1, 2)]
    }
    /// `P[0][3]`: `−fx·B` for the right camera of a rectified pair, 0 for the left.
    pub fn tx(&self) -> f64 {
        self.p[(0, 3)]
    }

    /// Pixel of a point in this camera's (rectified) optical frame; `None` behind the camera.
    pub fn project(&self, point: &Point3<f64>) -> Option<Point2<f64>> {
        if point.z <= 0.0 {
            return None;
        }
        Some(Point2::new(
            self.fx() * point.x / point.z + self.cx(),
            self.fy() * point.y / point.z + self.cy(),
        ))
    }

    /// The point at depth `z` seen through pixel (u, v).
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new(
            (u - self.cx()) * z / self.fx(),
            (v - self.cy()) * z / self.fy(),
            z,
        )
    }

    /// This model as a CameraInfo message.
    pub fn to_camera_info(&self, header: Header) -> CameraInfo {
        let mut info = CameraInfo {
            header,
            width: self.width,
            height: self.height,
            distortion_model: self.distortion_model.clone(),
            d: self.d.clone(),
            ..Default::default()
        };
        for row in 0..3 {
            for col in 0..3 {
                info.k[row * 3 + col] = self.k[(row, col)];
                info.r[row * 3 + col] = self.r[(row, col)];
            }
            for col in 0..4 {
                info.p[row * 4 + col] = self.p[(row, col)];
            }
        }
        info
    }
}

/// A rectified stereo pair: disparity d ↔ depth Z by `Z = f·B / d`.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCamera {
    pub left: PinholeCamera,
    pub right: PinholeCamera,
}

impl StereoCamera {
    pub fn from_camera_infos(left_info: &CameraInfo, right_info: &CameraInfo) -> Result<Self, CameraError> {
        let left = PinholeCamera::from_camera_info(left_info)?;
        let right = PinholeCamera::from_camera_info(right_info)?;
        if (left.width, left.height) != (right.width, right.height) {
            return Err(CameraError::SizeMismatch {
                left_w: left.width,
                left_h: left.height,
                right_w: right.width,
                right_h: right.height,
            });
        }
        // Both windows of one pair start at the same pixel (sizes checked above).
        let (l, r) = (
            crate::roi::Window::of_info(left_info),
            crate::roi::Window::of_info(right_info),
        );
        if let (Ok(l), Ok(r)) = (l, r) {
            if (l.x, l.y) != (r.x, r.y) {
                return Err(CameraError::RoiMismatch {
                    left_x: l.x,
                    left_y: l.y,
                    right_x: r.x,
                    right_y: r.y,
                });
            }
        }
        if right.tx().is_nan() || right.tx() >= 0.0 {
            return Err(CameraError::NoBaseline {
                frame: right.frame_id.clone(),
                tx: right.tx(),
            });
        }
        Ok(StereoCamera { left, right })
    }

    /// Focal length f (pixels) of the rectified pair.
    pub fn focal(&self) -> f64 {
        self.right.fx()
    }

    /// Baseline B (metres): `B = −Tx / fx` of the right camera (minus the left's own Tx, normally 0).
    pub fn baseline(&self) -> f64 {
        -(self.right.tx() - self.left.tx()) / self.right.fx()
    }

    /// Disparity of a point at depth `z` (metres).
    pub fn disparity_from_depth(&self, z: f64) -> f64 {
        self.focal() * self.baseline() / z
    }

    /// Depth of disparity `d` (pixels).
    pub fn depth_from_disparity(&self, d: f64) -> f64 {
        self.focal() * self.baseline() / d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zed_pair() -> (CameraInfo, CameraInfo) {
        let f = 1384.4;
        let left = PinholeCamera::rectified("zed_left", 1046, 606, f, f, 523.0, 303.0, 0.0);
        let right = PinholeCamera::rectified("zed_right", 1046, 606, f, f, 523.0, 303.0, -f * 0.1216);
        (
            left.to_camera_info(Header::default()),
            right.to_camera_info(Header::default()),
        )
    }

    #[test]
    fn baseline_from_right_projection() {
        let (l, r) = zed_pair();
        let rig = StereoCamera::from_camera_infos(&l, &r).unwrap();
        assert!((rig.baseline() - 0.1216).abs() < 1e-12);
        assert!((rig.focal() - 1384.4).abs() < 1e-12);
        assert!((rig.disparity_from_depth(0.7) - 1384.4 * 0.1216 / 0.7).abs() < 1e-9);
        assert!((rig.depth_from_disparity(rig.disparity_from_depth(0.8)) - 0.8).abs() < 1e-12);
    }

    #[test]
    fn a_roi_is_the_camera_of_the_window() {
        let (l, r) = zed_pair();
        let window = crate::roi::Window {
            x: 200,
            y: 100,
            width: 400,
            height: 300,
        };
        let (lc, rc) = (window.crop_info(&l).unwrap(), window.crop_info(&r).unwrap());
        let (full, cropped) = (
            StereoCamera::from_camera_infos(&l, &r).unwrap(),
            StereoCamera::from_camera_infos(&lc, &rc).unwrap(),
        );
        assert_eq!((cropped.left.width, cropped.left.height), (400, 300));
        assert_eq!((cropped.left.cx(), cropped.left.cy()), (323.0, 203.0));
        assert_eq!((cropped.left.k[(0, 2)], cropped.left.k[(1, 2)]), (323.0, 203.0));
        assert_eq!(
            (cropped.focal(), cropped.baseline()),
            (full.focal(), full.baseline())
        );
        // A point seen at full-image pixel (u, v) is at (u − x, v − y) of the window, same depth.
        let point = full.left.back_project(512.5, 260.25, 0.7);
        let (a, b) = (
            full.left.project(&point).unwrap(),
            cropped.left.project(&point).unwrap(),
        );
        assert!((a.x - 200.0 - b.x).abs() < 1e-9 && (a.y - 100.0 - b.y).abs() < 1e-9);
        assert!((cropped.left.back_project(b.x, b.y, 0.7) - point).norm() < 1e-12);
        let shifted = crate::roi::Window { x: 216, ..window }.crop_info(&r).unwrap();
        let err = StereoCamera::from_camera_infos(&lc, &shifted)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(
                "stereo camera_infos cut different windows: left roi at (200, 100), right at (216, 100)"
            ),
            "{err}"
        );
        let mut binned = l.clone();
        binned.binning_x = 2;
        assert!(matches!(
            PinholeCamera::from_camera_info(&binned),
            Err(CameraError::Binning { x: 2, y: 0, .. })
        ));
        let mut outside = lc.clone();
        outside.roi.x_offset = 900;
        let err = PinholeCamera::from_camera_info(&outside).unwrap_err().to_string();
        assert!(err.contains("has roi: window [900, 100, 400, 300]"), "{err}");
    }

    #[test]
    fn camera_info_round_trip_keeps_model() {
        let (l, _) = zed_pair();
        let cam = PinholeCamera::from_camera_info(&l).unwrap();
        assert_eq!(cam.to_camera_info(Header::default()), l);
        assert_eq!(cam.distortion_model, "plumb_bob");
        let px = cam.project(&cam.back_project(100.25, 400.5, 0.73)).unwrap();
        assert!((px.x - 100.25).abs() < 1e-9 && (px.y - 400.5).abs() < 1e-9);
        assert!(cam.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn bad_camera_infos_are_named() {
        let (mut l, r) = zed_pair();
        l.header.frame_id = "zed_left".into();
        l.k[0] = 0.0;
        let err = StereoCamera::from_camera_infos(&l, &r).unwrap_err();
        assert!(
            matches!(err, CameraError::Uncalibrated { ref frame, .. } if frame == "zed_left"),
            "{err}"
        );

        let (l, mut r) = zed_pair();
        r.p[3] = 0.0;
        r.header.frame_id = "zed_right".into();
        let err = StereoCamera::from_camera_infos(&l, &r).unwrap_err();
        assert!(err.to_string().contains("Tx = 0"), "{err}");

        let (l, mut r) = zed_pair();
        r.width = 1920;
        assert!(matches!(
            StereoCamera::from_camera_infos(&l, &r),
            Err(CameraError::SizeMismatch { .. })
        ));

        let (mut l, _) = zed_pair();
        l.height = 0;
        assert!(matches!(
            PinholeCamera::from_camera_info(&l),
            Err(CameraError::ZeroSize { .. })
        ));
    }

    #[test]
    fn not_finite_absurd_focal_and_far_principal_points_are_named() {
        let (good, _) = zed_pair();
        let bad = |edit: &dyn Fn(&mut CameraInfo)| {
            let mut info = good.clone();
            info.header.frame_id = "zed_left".into();
            edit(&mut info);
            PinholeCamera::from_camera_info(&info).unwrap_err()
        };
        let err = bad(&|i| i.k[2] = f64::NAN);
        assert!(matches!(err, CameraError::NotFinite { what: "K", .. }), "{err}");
        assert!(err.to_string().contains("zed_left") && err.to_string().contains("not finite"));
        assert!(matches!(
            bad(&|i| i.p[3] = f64::INFINITY),
            CameraError::NotFinite { what: "P", .. }
        ));
        assert!(matches!(
            bad(&|i| i.r[4] = f64::NEG_INFINITY),
            CameraError::NotFinite { what: "R", .. }
        ));
        assert!(matches!(
            bad(&|i| i.d = vec![0.0, f64::NAN]),
            CameraError::NotFinite { what: "D", .. }
        ));
        assert!(matches!(
            bad(&|i| i.k[0] = f64::NAN),
            CameraError::NotFinite { what: "K", .. }
        ));

        // The register node's overflow: K[0] = 1e20 passed `> 0`.
        let err = bad(&|i| i.k[0] = 1e20);
        assert!(matches!(err, CameraError::Focal { what: "K", .. }), "{err}");
        assert!(err.to_string().contains("expected 0 < f ≤ 1e7"), "{err}");
        assert!(matches!(
            bad(&|i| i.p[5] = 2e7),
            CameraError::Focal { what: "P", .. }
        ));
        assert!(matches!(
            bad(&|i| i.p[0] = 0.0),
            CameraError::Focal { what: "P", .. }
        ));
        // 1e7 itself is allowed.
        let mut edge = good.clone();
        edge.k[0] = MAX_FOCAL_PX;
        edge.p[0] = MAX_FOCAL_PX;
        assert!(PinholeCamera::from_camera_info(&edge).is_ok());

        // Principal points: one image size outside is allowed (crops), further is not.
        let err = bad(&|i| i.k[2] = 2.0 * 1046.0 + 1.0);
        assert!(
            matches!(err, CameraError::PrincipalPoint { what: "K", .. }),
            "{err}"
        );
        assert!(matches!(
            bad(&|i| i.p[6] = -607.0),
            CameraError::PrincipalPoint { what: "P", .. }
        ));
        let mut crop = good.clone();
        (crop.k[2], crop.p[2], crop.k[5], crop.p[6]) = (-1000.0, -1000.0, 1200.0, 1200.0);
        assert!(PinholeCamera::from_camera_info(&crop).is_ok());
    }

    #[test]
    fn zero_projection_falls_back_to_intrinsics() {
        let (mut l, _) = zed_pair();
        l.p = [0.0; 12];
        let cam = PinholeCamera::from_camera_info(&l).unwrap();
        assert_eq!(cam.fx(), 1384.4);
        assert_eq!(cam.tx(), 0.0);
    }
}

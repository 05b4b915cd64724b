//! Calibration (PlantStereo Sec. III-B): the Mech-Mind → ZED-left transform from both cameras' poses
//! w.r.t. the same chessboard (eq. 1), averaged over several boards on SO(3), with its spread; the
//! calibration file; and the registration error report of Sec. IV-C.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A camera's pose w.r.t. a calibration board, as Zhang's method gives it: P_cam = R·P_board + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardPose {
    pub rotation: Rotation3<f64>,
    pub translation: Vector3<f64>,
}

/// Eq. 1: R = R_ZED·R_mech⁻¹, t = t_ZED − R_ZED·R_mech⁻¹·t_mech (P_zed = R·P_mech + t).
pub fn mech_to_zed(zed: &BoardPose, mech: &BoardPose) -> Isometry3<f64> {
    let r = zed.rotation * mech.rotation.inverse();
    let t = zed.translation - r * mech.translation;
    Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_rotation_matrix(&r))
}

/// How much several calibrations disagree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub count: usize,
    /// RMS and largest angle between a calibration's rotation and the mean (degrees).
    pub rotation_rms_deg: f64,
    pub rotation_max_deg: f64,
    /// RMS and largest distance between a calibration's translation and the mean (mm).
    pub translation_rms_mm: f64,
    pub translation_max_mm: f64,
}

/// The mean of several transforms: the rotation's Karcher (geodesic L2) mean on SO(3), the
/// translations' arithmetic mean; with the spread around it.
pub fn average(transforms: &[Isometry3<f64>]) -> Option<(Isometry3<f64>, Spread)> {
    let first = transforms.first()?;
    let mut mean = first.rotation;
    for _ in 0..50 {
        let step: Vector3<f64> = transforms
            .iter()
            .map(|t| (mean.inverse() * t.rotation).scaled_axis())
            .sum::<Vector3<f64>>()
            / transforms.len() as f64;
        mean *= UnitQuaternion::from_scaled_axis(step);
        if step.norm() < 1e-15 {
            break;
        }
    }
    let t_mean = transforms
        .iter()
        .map(|t| t.translation.vector)
        .sum::<Vector3<f64>>()
        / transforms.len() as f64;
    let angles: Vec<f64> = transforms
        .iter()
        .map(|t| mean.angle_to(&t.rotation).to_degrees())
        .collect();
    let dists: Vec<f64> = transforms
        .iter()
        .map(|t| (t.translation.vector - t_mean).norm() * 1e3)
        .collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let spread = Spread {
        count: transforms.len(),
        rotation_rms_deg: rms(&angles),
        rotation_max_deg: angles.iter().copied().fold(0.0, f64::max),
        translation_rms_mm: rms(&dists),
        translation_max_mm: dists.iter().copied().fold(0.0, f64::max),
    };
    Some((Isometry3::from_parts(Translation3::from(t_mean), mean), spread))
}

/// The calibration file: the extrinsic (required), intrinsics (optional, else from camera_info).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// P_zed_left = R·P_mech + t.
    pub mech_to_zed_left: Extrinsic,
    /// Mech-Mind intrinsics (row-major K) and size; when absent the depth camera_info is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_camera: Option<Intrinsics>,
    /// How the averaged calibrations disagreed (written by `register calib`, informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spread: Option<Spread>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extrinsic {
    /// Row-major 3×3 rotation.
    pub rotation: [f64; 9],
    /// Translation in metres.
    pub translation_m: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub k: [f64; 9],
}

/// Why a calibration file cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("calibration file {path}: {field}: {message}")]
pub struct CalibrationError {
    pub path: String,
    pub field: String,
    pub message: String,
}

impl CalibrationFile {
    /// Reads and checks the calibration file at `path`; an unreadable file is an error naming it.
    pub fn load(path: &std::path::Path) -> Result<Self, CalibrationError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CalibrationError {
            path: name.clone(),
            field: "file".into(),
            message: format!("cannot be read: {e}"),
        })?;
        Self::parse(&text, &name)
    }

    pub fn parse(text: &str, path: &str) -> Result<Self, CalibrationError> {
        let err = |field: String, message: String| CalibrationError {
            path: path.to_owned(),
            field,
            message,
        };
        let file: CalibrationFile =
            serde_path_to_error::deserialize(serde_yaml::Deserializer::from_str(text))
                .map_err(|e| err(e.path().to_string(), e.inner().to_string()))?;
        let r = Matrix3::from_row_slice(&file.mech_to_zed_left.rotation);
        let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
        if deviation > 1e-3 || r.determinant() < 0.0 {
            return Err(err(
                "mech_to_zed_left.rotation".into(),
                format!(
                    "is not a rotation (|RᵀR − I| = {deviation:.1e}, det = {:.4})",
                    r.determinant()
                ),
            ));
        }
        Ok(file)
    }

    pub fn from_transform(iso: &Isometry3<f64>, spread: Option<Spread>) -> Self {
        let r = iso.rotation.to_rotation_matrix();
        let mut rotation = [0.0; 9];
        for (k, v) in rotation.iter_mut().enumerate() {
            *v = r.matrix()[(k / 3, k % 3)];
        }
        let t = iso.translation.vector;
        CalibrationFile {
            mech_to_zed_left: Extrinsic {
                rotation,
                translation_m: [t.x, t.y, t.z],
            },
            depth_camera: None,
            spread,
        }
    }

    /// The extrinsic as an isometry (rotation re-orthonormalised).
    pub fn transform(&self) -> Isometry3<f64> {
        let r = Rotation3::from_matrix(&Matrix3::from_row_slice(&self.mech_to_zed_left.rotation));
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.mech_to_zed_left.translation_m)),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    /// The file's text, with a header saying what it is.
    pub fn to_yaml(&self) -> String {
        format!(
            "# plantstereo registration calibration: P_zed_left = R·P_mech + t (metres).\n{}",
            serde_yaml::to_string(self).expect("serialisable")
        )
    }
}

/// A correspondence for the registration error report: a depth-image pixel with its depth, and where
/// the same feature was detected in ZED-left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Correspondence {
    pub depth_px: [f64; 2],
    pub depth_m: f64,
    pub zed_px: [f64; 2],
}

/// Depths around a corner within this radius (px) give its depth: the plane through them, evaluated at
/// the corner, averages the depth camera's noise.
const CORNER_DEPTH_RADIUS: f64 = 4.0;
/// Fewer valid depths than this around a corner and it has no depth.
const CORNER_DEPTH_MIN: usize = 12;

/// Why a board corner has no correspondence.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardCorrespondenceError {
    #[error("{depth} corners found in the depth camera's image and {zed} in ZED-left: the same board has as many in both")]
    Count { depth: usize, zed: usize },
    #[error("corner {index} at depth pixel ({u:.1}, {v:.1}): {valid} valid depths within {radius} px, {min} needed")]
    NoDepth {
        index: usize,
        u: f64,
        v: f64,
        valid: usize,
        radius: f64,
        min: usize,
    },
}

/// The paper's corner-based registration test (Sec. IV-C) as correspondences: the board's corners found
/// in the depth camera's 2D image (its pixels are the depth map's), each one's depth from the plane
/// through the valid depths around it, and the same corner found in ZED-left.
pub fn board_correspondences(
    depth_corners: &[[f64; 2]],
    depth: &crate::DepthMetres,
    zed_corners: &[[f64; 2]],
) -> Result<Vec<Correspondence>, BoardCorrespondenceError> {
    if depth_corners.len() != zed_corners.len() {
        return Err(BoardCorrespondenceError::Count {
            depth: depth_corners.len(),
            zed: zed_corners.len(),
        });
    }
    depth_corners
        .iter()
        .zip(zed_corners)
        .enumerate()
        .map(|(index, (&[u, v], &zed_px))| {
            let (depth_m, valid) = plane_depth(depth, u, v);
            match depth_m {
                Some(depth_m) => Ok(Correspondence {
                    depth_px: [u, v],
                    depth_m,
                    zed_px,
                }),
                None => Err(BoardCorrespondenceError::NoDepth {
                    index,
                    u,
                    v,
                    valid,
                    radius: CORNER_DEPTH_RADIUS,
                    min: CORNER_DEPTH_MIN,
                }),
            }
        })
        .collect()
}

/// The depth at (u, v) of the plane z = a + b·dx + c·dy fitted to the valid depths within
/// [`CORNER_DEPTH_RADIUS`], and how many there were.
fn plane_depth(depth: &crate::DepthMetres, u: f64, v: f64) -> (Option<f64>, usize) {
    let r = CORNER_DEPTH_RADIUS;
    let (x0, x1) = (
        (u - r).ceil().max(0.0) as usize,
        (u + r).floor().min(depth.width as f64 - 1.0),
    );
    let (y0, y1) = (
        (v - r).ceil().max(0.0) as usize,
        (v + r).floor().min(depth.height as f64 - 1.0),
    );
    if x1 < 0.0 || y1 < 0.0 {
        return (None, 0);
    }
    let mut normal = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    let mut valid = 0;
    for y in y0..=y1 as usize {
        for x in x0..=x1 as usize {
            let (dx, dy) = (x as f64 - u, y as f64 - v);
            let z = depth.data[y * depth.width + x] as f64;
            if dx * dx + dy * dy > r * r || !(z > 0.0 && z.is_finite()) {
                continue;
            }
            let row = Vector3::new(1.0, dx, dy);
            normal += row * row.transpose();
            rhs += row * z;
            valid += 1;
        }
    }
    if valid < CORNER_DEPTH_MIN {
        return (None, valid);
    }
    (normal.lu().solve(&rhs).map(|p| p.x), valid)
}

/// Reprojection error (px) of each correspondence through eqs. 2–4.
pub fn reprojection_errors(
    points: &[Correspondence],
    k_depth: &Matrix3<f64>,
    k_zed: &Matrix3<f64>,
    mech_to_zed: &Isometry3<f64>,
) -> Vec<f64> {
    points
        .iter()
        .map(|c| {
            let [u, v] = c.depth_px;
            let p_mech = Point3::new(
                (u - k_depth[(0, 2)]) / k_depth[(0, 0)] * c.depth_m,
                (v - k_depth[(1, 2)]) / k_depth[(1, 1)] * c.depth_m,
                c.depth_m,
            );
            let p = mech_to_zed * p_mech;
            let x = k_zed[(0, 0)] * p.x / p.z + k_zed[(0, 2)];
            let y = k_zed[(1, 1)] * p.y / p.z + k_zed[(1, 2)];
            ((x - c.zed_px[0]).powi(2) + (y - c.zed_px[1]).powi(2)).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn board_corners_take_the_depth_of_the_plane_around_them() {
        // A tilted plane z = 0.6 + 0.001·x − 0.0005·y (m) with a hole.
        let (width, height) = (40, 30);
        let mut data: Vec<f32> = (0..width * height)
            .map(|k| (0.6 + 0.001 * (k % width) as f64 - 0.0005 * (k / width) as f64) as f32)
            .collect();
        for y in 0..10 {
            for x in 30..40 {
                data[y * width + x] = f32::NAN;
            }
        }
        let depth = crate::DepthMetres { width, height, data };
        let points = board_correspondences(&[[10.3, 12.7]], &depth, &[[100.0, 50.0]]).unwrap();
        let expected = 0.6 + 0.001 * 10.3 - 0.0005 * 12.7;
        assert!(
            (points[0].depth_m - expected).abs() < 1e-6,
            "{}",
            points[0].depth_m
        );
        assert_eq!(
            (points[0].depth_px, points[0].zed_px),
            ([10.3, 12.7], [100.0, 50.0])
        );
        let err = board_correspondences(&[[10.0, 10.0], [36.0, 3.0]], &depth, &[[0.0; 2]; 2]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "corner 1 at depth pixel (36.0, 3.0): 0 valid depths within 4 px, 12 needed"
        );
        let err = board_correspondences(&[[10.0, 10.0]], &depth, &[]).unwrap_err();
        assert!(
            matches!(err, BoardCorrespondenceError::Count { depth: 1, zed: 0 }),
            "{err}"
        );
    }

    fn pose(axis: Vector3<f64>, angle_deg: f64, t: [f64; 3]) -> BoardPose {
        BoardPose {
            rotation: Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(axis),
                angle_deg.to_radians(),
            ),
            translation: Vector3::from(t),
        }
    }

    #[test]
    fn equation_one_recovers_the_relative_pose() {
        let truth = Isometry3::new(
            Vector3::new(0.03682, -0.05459, -0.02353),
            Vector3::new(0.02, -0.139, 0.019),
        );
        for board in [
            pose(Vector3::new(1.0, 0.2, 0.0), 30.0, [0.1, -0.05, 0.7]),
            pose(Vector3::new(0.0, 1.0, 0.3), -20.0, [-0.1, 0.0, 0.9]),
        ] {
            // The Mech-Mind's pose w.r.t. the board follows from the ZED's and the truth.
            let board_to_zed = Isometry3::from_parts(
                Translation3::from(board.translation),
                UnitQuaternion::from_rotation_matrix(&board.rotation),
            );
            let board_to_mech = truth.inverse() * board_to_zed;
            let mech = BoardPose {
                rotation: board_to_mech.rotation.to_rotation_matrix(),
                translation: board_to_mech.translation.vector,
            };
            let got = mech_to_zed(&board, &mech);
            assert!((got.to_homogeneous() - truth.to_homogeneous()).abs().max() < 1e-12);
        }
    }

    #[test]
    fn averaging_on_so3_beats_elementwise_and_reports_spread() {
        let truth = Isometry3::new(Vector3::new(0.037, -0.055, -0.024), Vector3::new(0.0, 1.2, 0.0));
        let mut seed = 1u64;
        let mut noise = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let samples: Vec<Isometry3<f64>> = (0..12)
            .map(|_| {
                let dr = UnitQuaternion::from_scaled_axis(Vector3::new(noise(), noise(), noise()) * 0.02);
                let dt = Vector3::new(noise(), noise(), noise()) * 0.002;
                Isometry3::from_parts(
                    Translation3::from(truth.translation.vector + dt),
                    dr * truth.rotation,
                )
            })
            .collect();
        let (mean, spread) = average(&samples).unwrap();
        assert!(mean.rotation.angle_to(&truth.rotation).to_degrees() < 0.3);
        assert!((mean.translation.vector - truth.translation.vector).norm() < 0.001);
        assert_eq!(spread.count, 12);
        assert!(
            spread.rotation_rms_deg > 0.1 && spread.rotation_rms_deg < 1.0,
            "{spread:?}"
        );
        assert!(
            spread.translation_rms_mm > 0.2 && spread.translation_rms_mm < 2.0,
            "{spread:?}"
        );
        // The element-wise mean of rotation matrices is not a rotation; ours is.
        let elementwise: Matrix3<f64> = samples
            .iter()
            .map(|s| *s.rotation.to_rotation_matrix().matrix())
            .sum::<Matrix3<f64>>()
            / 12.0;
        assert!((elementwise.determinant() - 1.0).abs() > 1e-6);
        let r = mean.rotation.to_rotation_matrix();
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
        // Identical inputs: zero spread.
        let (_, none) = average(&[truth, truth]).unwrap();
        assert!(none.rotation_max_deg < 1e-9 && none.translation_max_mm < 1e-9);
    }

    #[test]
    fn an_unreadable_calibration_file_is_an_error_naming_it() {
        let err = CalibrationFile::load(std::path::Path::new("/nonexistent/calib.yaml")).unwrap_err();
        assert_eq!(err.path, "/nonexistent/calib.yaml");
        assert!(
            err.to_string()
                .starts_with("calibration file /nonexistent/calib.yaml: file: cannot be read"),
            "{err}"
        );
    }

    #[test]
    fn calibration_file_round_trip_and_errors() {
        let iso = Isometry3::new(
            Vector3::new(0.03682, -0.05459, -0.02353),
            Vector3::new(0.02, -0.139, 0.019),
        );
        let text = CalibrationFile::from_transform(&iso, None).to_yaml();
        let back = CalibrationFile::parse(&text, "calib.yaml").unwrap().transform();
        assert!((back.to_homogeneous() - iso.to_homogeneous()).abs().max() < 1e-12);
        let err = CalibrationFile::parse(
            "mech_to_zed_left: {rotation: [1,0,0,0,1,0,0,0,3], translation_m: [0,0,0]}",
            "c.yaml",
        )
        .unwrap_err();
        assert!(
            err.to_string()
                .contains("c.yaml: mech_to_zed_left.rotation: is not a rotation"),
            "{err}"
        );
        let err = CalibrationFile::parse(
            "mech_to_zed_left: {rotation: [1,0,0], translation_m: [0,0,0]}",
            "c.yaml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("mech_to_zed_left.rotation"), "{err}");
        assert!(CalibrationFile::parse("{}", "c.yaml")
            .unwrap_err()
            .to_string()
            .contains("mech_to_zed_left"));
        let with_k = format!("{text}depth_camera: {{width: 1920, height: 1200, k: [2734.99, 0, 964.9, 0, 2734.76, 622.05, 0, 0, 1]}}\n");
        let file = CalibrationFile::parse(&with_k, "calib.yaml").unwrap();
        assert_eq!(file.depth_camera.unwrap().k[2], 964.9);
    }

    #[test]
    fn reprojection_error_of_exact_and_shifted_points() {
        let k_depth = Matrix3::new(2734.99, 0.0, 964.9, 0.0, 2734.76, 622.05, 0.0, 0.0, 1.0);
        let k_zed = Matrix3::new(1384.4, 0.0, 600.0, 0.0, 1384.4, 300.0, 0.0, 0.0, 1.0);
        let iso = Isometry3::new(
            Vector3::new(0.03682, -0.05459, -0.02353),
            Vector3::new(0.02, -0.139, 0.019),
        );
        let exact = |u: f64, v: f64, z: f64| {
            let p = iso * Point3::new((u - 964.9) / 2734.99 * z, (v - 622.05) / 2734.76 * z, z);
            [1384.4 * p.x / p.z + 600.0, 1384.4 * p.y / p.z + 300.0]
        };
        let mut points = vec![
            Correspondence {
                depth_px: [900.0, 600.0],
                depth_m: 0.75,
                zed_px: exact(900.0, 600.0, 0.75),
            },
            Correspondence {
                depth_px: [1200.0, 300.0],
                depth_m: 0.7,
                zed_px: exact(1200.0, 300.0, 0.7),
            },
        ];
        points[1].zed_px[0] += 0.6;
        points[1].zed_px[1] -= 0.8;
        let errors = reprojection_errors(&points, &k_depth, &k_zed, &iso);
        assert!(errors[0] < 1e-9 && (errors[1] - 1.0).abs() < 1e-9, "{errors:?}");
    }
}

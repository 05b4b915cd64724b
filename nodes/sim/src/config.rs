//! The scene file: rig, scene and output settings, with the paper's own rig as defaults (ZED at HD2K
//! rectified and cropped, Mech-Mind Pro S with its calibrated transform). YAML, every field optional.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Why a scene file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("scene file {path}: {field}: {message}")]
    Field {
        path: String,
        field: String,
        message: String,
    },
}

/// The plant presets, after the PlantStereo subsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// A rosette of broad leaves.
    Spinach,
    /// A taller stem with compound leaves of several leaflets.
    Tomato,
    /// Elliptic leaves alternating on a stem.
    Pepper,
    /// A few large lobed leaves on long petioles.
    Pumpkin,
}

impl PlantKind {
    pub const ALL: [PlantKind; 4] = [
        PlantKind::Spinach,
        PlantKind::Tomato,
        PlantKind::Pepper,
        PlantKind::Pumpkin,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Spinach => "spinach",
            PlantKind::Tomato => "tomato",
            PlantKind::Pepper => "pepper",
            PlantKind::Pumpkin => "pumpkin",
        }
    }
}

impl std::str::FromStr for PlantKind {
    type Err = String;

    /// A preset by its name.
    fn from_str(name: &str) -> Result<Self, String> {
        PlantKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| format!("unknown plant '{name}': expected spinach, tomato, pepper or pumpkin"))
    }
}

/// How the Mech-Mind camera marks pixels without depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InvalidDepth {
    Zero,
    Nan,
}

/// What the ZED driver publishes, as zed-ros2-wrapper does: the whole rectified frame at
/// `general.grab_resolution` with `general.pub_resolution` NATIVE, or divided by
/// `general.pub_downscale_factor` (2 by default) with CUSTOM (`zed_wrapper/config/common_stereo.yaml`;
/// `zed_camera_component_main.cpp` rounds `grab / factor` to the published size). `paper_crop` is the
/// paper's offline crop of HD2K around the depth camera's view.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZedPublish {
    /// HD2K grab, NATIVE: 2208×1242.
    Hd2kNative,
    /// HD2K grab, CUSTOM ÷ 2: 1104×621.
    #[default]
    Hd2kHalf,
    /// HD1080 grab (a ZED 2i's stock `zed2i.yaml`), CUSTOM ÷ 2: 960×540.
    Hd1080Half,
    /// The paper's crop of the HD2K frame (`width` × `height` at `crop`).
    PaperCrop,
}

/// The HD2K frame: the ZED's whole sensor area, the frame the calibration (`f`, `cx_full`, `cy_full`)
/// describes.
pub const HD2K: (u32, u32) = (2208, 1242);
/// The HD1080 frame: the centred 1920×1080 of the HD2K one at the same pixel pitch (the SDK's FHD
/// calibration has the HD2K focal length and a principal point moved by the margins).
pub const HD1080: (u32, u32) = (1920, 1080);

/// The published images' pinhole: size, focal length and principal point (rectified, square pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZedImaging {
    pub width: u32,
    pub height: u32,
    pub f: f64,
    pub cx: f64,
    pub cy: f64,
}

/// The ZED stereo pair, rectified: the HD2K calibration and what the driver publishes of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZedConfig {
    /// The driver's published resolution.
    pub publish: ZedPublish,
    /// Size of the paper's crop (`publish: paper_crop` only).
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Rectified focal length at HD2K (px); the published images' f is this times their scale.
    pub f: f64,
    /// Principal point of the full HD2K (2208×1242) rectified image.
    pub cx_full: f64,
    pub cy_full: f64,
    /// Baseline (m).
    pub baseline: f64,
    /// Top-left corner of the paper's crop in the HD2K image (`publish: paper_crop` only); unset centres
    /// the crop on what the Mech-Mind sees.
    pub crop: Option<[u32; 2]>,
    /// Samples per pixel along each axis for anti-aliasing (2 → 4 samples).
    pub supersampling: u32,
}

/// The paper's crop size (PlantStereo's 1046×606 images).
pub const PAPER_CROP: (u32, u32) = (1046, 606);

impl Default for ZedConfig {
    fn default() -> Self {
        ZedConfig {
            publish: ZedPublish::default(),
            width: None,
            height: None,
            f: 1384.4,
            cx_full: 1093.5342,
            cy_full: 606.4279,
            baseline: 0.1216,
            crop: None,
            supersampling: 2,
        }
    }
}

impl ZedConfig {
    /// The paper crop's size (defaults 1046×606).
    pub fn crop_size(&self) -> (u32, u32) {
        (
            self.width.unwrap_or(PAPER_CROP.0),
            self.height.unwrap_or(PAPER_CROP.1),
        )
    }

    /// The published images' pinhole. A whole frame at a downscale `s` has size `round(grab / s)` and
    /// the calibration scaled by the size ratio, as the ZED SDK's `getCameraInformation(resolution)`
    /// gives the wrapper for its camera_info (`fillCamInfo`, zed_camera_component_video_depth.cpp).
    /// `crop` is the paper crop's top-left corner (from [`Self::crop`] or centred by the caller).
    pub fn imaging(&self, crop: [u32; 2]) -> ZedImaging {
        let scaled = |(gw, gh): (u32, u32), (dx, dy): (f64, f64), factor: f64| {
            let (w, h) = ((gw as f64 / factor).round(), (gh as f64 / factor).round());
            let (sx, sy) = (w / gw as f64, h / gh as f64);
            ZedImaging {
                width: w as u32,
                height: h as u32,
                f: self.f * sx,
                cx: (self.cx_full - dx) * sx,
                cy: (self.cy_full - dy) * sy,
            }
        };
        let hd1080_margin = ((HD2K.0 - HD1080.0) as f64 / 2.0, (HD2K.1 - HD1080.1) as f64 / 2.0);
        match self.publish {
            ZedPublish::Hd2kNative => scaled(HD2K, (0.0, 0.0), 1.0),
            ZedPublish::Hd2kHalf => scaled(HD2K, (0.0, 0.0), 2.0),
            ZedPublish::Hd1080Half => scaled(HD1080, hd1080_margin, 2.0),
            ZedPublish::PaperCrop => {
                let (w, h) = self.crop_size();
                ZedImaging {
                    width: w,
                    height: h,
                    f: self.f,
                    cx: self.cx_full - crop[0] as f64,
                    cy: self.cy_full - crop[1] as f64,
                }
            }
        }
    }
}

/// The Mech-Mind Pro S structured-light camera and its pose relative to ZED-left.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MechConfig {
    pub width: u32,
    pub height: u32,
    /// Intrinsics, row-major.
    pub k: [f64; 9],
    /// Rotation Mech → ZED-left, row-major (P_zed = R·P_mech + t).
    pub r: [f64; 9],
    /// Translation Mech → ZED-left in millimetres.
    pub t_mm: [f64; 3],
    /// Projector position in the Mech camera frame (mm); pixels it does not light have no depth.
    pub projector_offset_mm: [f64; 3],
    /// Depth noise σ (mm) at 0.6 m, growing with Z².
    pub noise_mm_at_0_6m: f64,
    /// Working range (m); depth outside is invalid.
    pub min_range_m: f64,
    pub max_range_m: f64,
    pub invalid: InvalidDepth,
    /// Also render the Mech-Mind's 2D image (grey texture, in the depth camera's pixels), as the camera's
    /// 2D capture gives it; the chessboard report detects the board's corners in it.
    pub color_image: bool,
}

impl Default for MechConfig {
    fn default() -> Self {
        MechConfig {
            width: 1920,
            height: 1200,
            k: [2734.9911, 0.0, 964.9017, 0.0, 2734.7569, 622.0475, 0.0, 0.0, 1.0],
            r: [
                0.99022184,
                0.01741097,
                -0.13840878,
                -0.02072163,
                0.99953165,
                -0.0225139,
                0.13795202,
                0.02516189,
                0.990118958,
            ],
            t_mm: [36.82, -54.59, -23.53],
            projector_offset_mm: [-120.0, 0.0, 0.0],
            noise_mm_at_0_6m: 0.05,
            min_range_m: 0.5,
            max_range_m: 1.0,
            invalid: InvalidDepth::Zero,
            color_image: false,
        }
    }
}

/// Soil, pot and plant placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneLayout {
    pub plant: PlantKind,
    /// Distance from ZED-left to the ground at the plant's base, along the view centre (m).
    pub ground_distance_m: f64,
    /// Angle between the ground normal and the viewing direction (degrees).
    pub ground_tilt_deg: f64,
    /// Height of the plant above the ground (m).
    pub plant_height_m: f64,
    pub pebbles: bool,
    pub pot: bool,
    /// A chessboard held in front of the plant, as in the paper's registration test (Sec. IV-C).
    pub board: Option<BoardConfig>,
}

/// A printed chessboard facing the Mech-Mind camera: its inner-corner grid centred on the camera's optical
/// axis at `distance_m`, tilted about its own axes, with a white margin around the squares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoardConfig {
    /// Inner corners: rows × columns (the paper's board has 8 × 11).
    pub inner_corners: [u32; 2],
    pub square_mm: f64,
    /// From the Mech-Mind camera to the board's centre, along its optical axis (m).
    pub distance_m: f64,
    /// Rotation of the board about its row and column directions (degrees).
    pub tilt_deg: [f64; 2],
}

impl Default for BoardConfig {
    fn default() -> Self {
        BoardConfig {
            inner_corners: [8, 11],
            square_mm: 15.0,
            distance_m: 0.6,
            tilt_deg: [8.0, -12.0],
        }
    }
}

impl Default for SceneLayout {
    fn default() -> Self {
        SceneLayout {
            plant: PlantKind::Spinach,
            ground_distance_m: 0.82,
            ground_tilt_deg: 25.0,
            plant_height_m: 0.17,
            pebbles: true,
            pot: false,
            board: None,
        }
    }
}

/// Light and sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImagingConfig {
    /// Share of light that is ambient (0–1); the rest comes from `light_direction`.
    pub ambient: f64,
    /// Direction towards the light, in ZED-left coordinates (normalised).
    pub light_direction: [f64; 3],
    /// Sensor noise σ in grey levels (0–255).
    pub noise_sigma: f64,
    /// Gain of the right camera relative to the left.
    pub right_gain: f64,
}

impl Default for ImagingConfig {
    fn default() -> Self {
        ImagingConfig {
            ambient: 0.35,
            light_direction: [0.3, -0.8, -0.5],
            noise_sigma: 1.5,
            right_gain: 0.985,
        }
    }
}

/// A sequence of frames: the plant turns on its base between frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FramesConfig {
    pub count: u32,
    pub rotation_deg_per_frame: f64,
    pub rate_hz: f64,
    /// Mech-Mind stamps lag the ZED's by this much (the cameras are not hardware-synchronised).
    pub mech_delay_ms: f64,
    /// The Mech-Mind captures every n-th ZED frame (structured light takes a few frames' time: 5 → 3 Hz).
    pub mech_every: u32,
}

impl Default for FramesConfig {
    fn default() -> Self {
        FramesConfig {
            count: 10,
            rotation_deg_per_frame: 3.0,
            rate_hz: 15.0,
            mech_delay_ms: 4.0,
            mech_every: 5,
        }
    }
}

/// A whole scene file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    pub seed: u64,
    pub zed: ZedConfig,
    pub mech: MechConfig,
    pub scene: SceneLayout,
    pub imaging: ImagingConfig,
    pub frames: FramesConfig,
    /// Which driver releases' topics and frames the messages follow.
    pub drivers: plantstereo_runtime::Drivers,
}

impl SceneConfig {
    /// Parses and validates a scene file; errors name the file and the field.
    pub fn from_yaml(text: &str, path: &str) -> Result<Self, ConfigError> {
        let field_error = |field: String, message: String| ConfigError::Field {
            path: path.to_owned(),
            field,
            message,
        };
        let de = serde_yaml::Deserializer::from_str(text);
        let config: SceneConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." || path == "?" {
                "(top level)".into()
            } else {
                path
            };
            field_error(field, e.inner().to_string())
        })?;
        config
            .validate()
            .map_err(|(field, message)| field_error(field.to_owned(), message))?;
        Ok(config)
    }

    /// Checks values serde cannot: sizes, positivity, that R is a rotation, ranges.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = |field: &'static str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((field, format!("must be > 0, got {v}")))
            }
        };
        if self.zed.publish != ZedPublish::PaperCrop {
            for (field, set) in [
                ("zed.width", self.zed.width.is_some()),
                ("zed.height", self.zed.height.is_some()),
                ("zed.crop", self.zed.crop.is_some()),
            ] {
                if set {
                    return Err((
                        field,
                        "sizes the paper's crop: only with publish: paper_crop (the driver publishes whole frames)".into(),
                    ));
                }
            }
        }
        let (w, h) = self.zed.crop_size();
        if w == 0 || h == 0 || w > HD2K.0 || h > HD2K.1 {
            return Err((
                "zed.width",
                format!(
                    "crop size {w}×{h} must be non-zero and within the HD2K frame {}×{}",
                    HD2K.0, HD2K.1
                ),
            ));
        }
        if let Some([x, y]) = self.zed.crop {
            let beyond =
                |offset: u32, size: u32, limit: u32| offset.checked_add(size).is_none_or(|end| end > limit);
            if beyond(x, w, HD2K.0) || beyond(y, h, HD2K.1) {
                return Err((
                    "zed.crop",
                    format!(
                        "[{x}, {y}] puts the {w}×{h} crop outside the HD2K frame {}×{}",
                        HD2K.0, HD2K.1
                    ),
                ));
            }
        }
        if !(1..=4).contains(&self.zed.supersampling) {
            return Err((
                "zed.supersampling",
                format!("must be 1 to 4, got {}", self.zed.supersampling),
            ));
        }
        if self.mech.width == 0 || self.mech.height == 0 {
            return Err((
                "mech.width",
                format!(
                    "image size {}×{} must be non-zero",
                    self.mech.width, self.mech.height
                ),
            ));
        }
        positive("zed.f", self.zed.f)?;
        positive("zed.baseline", self.zed.baseline)?;
        positive("mech.k", self.mech.k[0])?;
        positive("mech.k", self.mech.k[4])?;
        let r = Matrix3::from_row_slice(&self.mech.r);
        let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
        if deviation > 1e-3 || r.determinant() < 0.0 {
            return Err((
                "mech.r",
                format!(
                    "is not a rotation matrix (|RᵀR − I| = {deviation:.2e}, det = {:.4})",
                    r.determinant()
                ),
            ));
        }
        positive("scene.ground_distance_m", self.scene.ground_distance_m)?;
        positive("scene.plant_height_m", self.scene.plant_height_m)?;
        if self.scene.plant_height_m >= self.scene.ground_distance_m - 0.1 {
            return Err((
                "scene.plant_height_m",
                format!(
                    "{} m reaches the camera (ground at {} m)",
                    self.scene.plant_height_m, self.scene.ground_distance_m
                ),
            ));
        }
        if !(0.0..80.0).contains(&self.scene.ground_tilt_deg) {
            return Err((
                "scene.ground_tilt_deg",
                format!("must be in [0, 80), got {}", self.scene.ground_tilt_deg),
            ));
        }
        if !(0.0..=1.0).contains(&self.imaging.ambient) {
            return Err((
                "imaging.ambient",
                format!("must be in [0, 1], got {}", self.imaging.ambient),
            ));
        }
        positive("imaging.right_gain", self.imaging.right_gain)?;
        if Vector3::from(self.imaging.light_direction).norm() == 0.0 {
            return Err(("imaging.light_direction", "must not be zero".into()));
        }
        positive("frames.rate_hz", self.frames.rate_hz)?;
        if self.frames.mech_every == 0 {
            return Err(("frames.mech_every", "must be ≥ 1".into()));
        }
        if let Some(board) = &self.scene.board {
            if board.inner_corners.iter().any(|&n| n < 2) {
                return Err((
                    "scene.board.inner_corners",
                    format!("needs ≥ 2 corners each way, got {:?}", board.inner_corners),
                ));
            }
            positive("scene.board.square_mm", board.square_mm)?;
            if !(self.mech.min_range_m..=self.mech.max_range_m).contains(&board.distance_m) {
                return Err((
                    "scene.board.distance_m",
                    format!(
                        "{} m is outside the depth camera's range {}–{} m",
                        board.distance_m, self.mech.min_range_m, self.mech.max_range_m
                    ),
                ));
            }
            if !board.tilt_deg.iter().all(|t| t.abs() < 60.0) {
                return Err((
                    "scene.board.tilt_deg",
                    format!("must be within ±60°, got {:?}", board.tilt_deg),
                ));
            }
        }
        if self.mech.min_range_m >= self.mech.max_range_m {
            return Err((
                "mech.min_range_m",
                format!(
                    "{} must be below max_range_m {}",
                    self.mech.min_range_m, self.mech.max_range_m
                ),
            ));
        }
        Ok(())
    }

    /// The pose of the Mech-Mind camera in ZED-left coordinates (P_zed = iso · P_mech), R orthonormalised.
    pub fn mech_to_zed(&self) -> Isometry3<f64> {
        let r = Rotation3::from_matrix(&Matrix3::from_row_slice(&self.mech.r));
        let t = Vector3::from(self.mech.t_mm) * 1e-3;
        Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_rotation_matrix(&r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_rig() {
        let c = SceneConfig::from_yaml("", "empty.yaml").unwrap();
        assert_eq!(c.zed.publish, ZedPublish::Hd2kHalf);
        assert_eq!(c.zed.crop_size(), (1046, 606));
        assert_eq!((c.mech.width, c.mech.height), (1920, 1200));
        let iso = c.mech_to_zed();
        assert!((iso.translation.vector - Vector3::new(0.03682, -0.05459, -0.02353)).norm() < 1e-9);
        let r = iso.rotation.to_rotation_matrix();
        assert!((r.matrix()[(0, 2)] - -0.13840878).abs() < 1e-3);
    }

    #[test]
    fn partial_files_override_defaults() {
        let c = SceneConfig::from_yaml(
            "seed: 9\nscene: {plant: pumpkin, pot: true}\nframes: {count: 3}\n",
            "s.yaml",
        )
        .unwrap();
        assert_eq!(
            (c.seed, c.scene.plant, c.scene.pot, c.frames.count),
            (9, PlantKind::Pumpkin, true, 3)
        );
        assert_eq!(c.zed, ZedConfig::default());
    }

    #[test]
    fn bad_files_name_the_field() {
        let cases = [
            ("scene: {plant: cactus}", "scene.plant"),
            ("zed: {widht: 3}", "zed"),
            ("zed: {width: -3}", "zed.width"),
            ("zed: {width: 800}", "zed.width"),
            ("zed: {publish: hd2k_native, crop: [0, 0]}", "zed.crop"),
            ("zed: {publish: paper_crop, width: 3000}", "zed.width"),
            ("zed: {publish: paper_crop, crop: [2000, 0]}", "zed.crop"),
            ("zed: {publish: paper_crop, crop: [4294967295, 0]}", "zed.crop"),
            ("zed: {publish: vga}", "zed.publish"),
            ("mech: {r: [1, 0, 0, 0, 1, 0, 0, 0, 2]}", "mech.r"),
            ("mech: {r: [1, 0, 0]}", "mech.r"),
            ("scene: {plant_height_m: 0.9}", "scene.plant_height_m"),
            ("frames: {rate_hz: 0}", "frames.rate_hz"),
            ("seed: [1, 2]", "seed"),
            (
                "scene: {board: {inner_corners: [1, 11]}}",
                "scene.board.inner_corners",
            ),
            ("scene: {board: {distance_m: 2.0}}", "scene.board.distance_m"),
            ("{]", "(top level)"),
        ];
        for (text, field) in cases {
            let err = SceneConfig::from_yaml(text, "bad.yaml").unwrap_err().to_string();
            assert!(
                err.starts_with(&format!("scene file bad.yaml: {field}")),
                "{text} → {err}"
            );
        }
    }

    #[test]
    fn presets_publish_what_the_wrapper_publishes() {
        let zed = |publish| ZedConfig {
            publish,
            ..ZedConfig::default()
        };
        let native = zed(ZedPublish::Hd2kNative).imaging([0, 0]);
        assert_eq!((native.width, native.height), (2208, 1242));
        assert_eq!((native.f, native.cx, native.cy), (1384.4, 1093.5342, 606.4279));
        let half = zed(ZedPublish::Hd2kHalf).imaging([0, 0]);
        assert_eq!((half.width, half.height), (1104, 621));
        assert!((half.f - 692.2).abs() < 1e-9 && (half.cx - 546.7671).abs() < 1e-9);
        assert!((half.cy - 303.21395).abs() < 1e-9);
        // HD1080: the centred 1920×1080 of HD2K (144 and 81 px margins), then halved.
        let fhd = zed(ZedPublish::Hd1080Half).imaging([0, 0]);
        assert_eq!((fhd.width, fhd.height), (960, 540));
        assert!((fhd.f - 692.2).abs() < 1e-9);
        assert!((fhd.cx - (1093.5342 - 144.0) / 2.0).abs() < 1e-9);
        assert!((fhd.cy - (606.4279 - 81.0) / 2.0).abs() < 1e-9);
        // One ray, the same in every preset: a point's HD2K pixel maps by the preset's own geometry.
        let (x, y, z) = (0.05, -0.03, 0.8);
        let pixel = |i: ZedImaging| (i.f * x / z + i.cx, i.f * y / z + i.cy);
        let (u2k, v2k) = pixel(native);
        let (uh, vh) = pixel(half);
        assert!((uh - u2k / 2.0).abs() < 1e-9 && (vh - v2k / 2.0).abs() < 1e-9);
        let crop = zed(ZedPublish::PaperCrop).imaging([500, 300]);
        assert_eq!((crop.width, crop.height), (1046, 606));
        let (uc, vc) = pixel(crop);
        assert!((uc - (u2k - 500.0)).abs() < 1e-9 && (vc - (v2k - 300.0)).abs() < 1e-9);
    }
}

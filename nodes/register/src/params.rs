//! The registration node's parameters (`-p name:=value` or `--params-file`), their defaults and their
//! checks, in one place.

use serde::Deserialize;

use crate::frame::Settings;
use crate::{DepthUnit, Mode};
use plantstereo_runtime::roi::Roi;
use plantstereo_runtime::Drivers;

/// Node parameters (`-p name:=value` or `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Which driver releases' topics to read (`drivers.zed`, `drivers.depth`).
    pub drivers: Drivers,
    pub mode: Mode,
    /// Unit of 32FC1 depth: auto (decided from the values once), mm or m.
    pub depth_unit: DepthUnit,
    pub min_depth: f64,
    pub max_depth: f64,
    /// Relative depth jump above which mesh triangles are not drawn.
    pub max_jump: f64,
    /// Calibration file with the depth camera → ZED-left transform; empty: take it from the tf tree.
    pub calibration_file: String,
    /// Value of unregistered disparity pixels (below min_disparity, as the message defines).
    pub invalid_value: f64,
    /// Warn when the ZED publishes but no depth image came for this long (s).
    pub depth_timeout: f64,
    /// Measure each registered frame's error against the ZED (its views, and stereo's matches: the
    /// stereo node with `dense: true`) and publish it on /plantstereo/registered/check.
    pub check: bool,
    /// Also correct the depth camera → ZED-left transform online from those measurements, publish it
    /// on /plantstereo/registered/refined_transform (latched) and register with it.
    pub refine: bool,
    /// A depth image and the ZED messages closer than this (s) to its exposure are checked against
    /// each other.
    pub check_slop: f64,
    /// How far the depth camera's stamps lag its exposure (s): the Mech-Eye interface stamps each
    /// image when it publishes it, after capture and processing (`robot.launch.yaml`: 0.5). The check
    /// pairs a depth image with the ZED messages nearest its stamp minus this.
    pub depth_delay: f64,
    /// The depth camera's 2D image (`/mechmind/color_image`) closer than this (s) to a depth image is
    /// its texture in the check (the interface stamps each image when it publishes it); a depth frame
    /// waits 1–2 s for it once the camera sends them.
    pub texture_slop: f64,
    /// The window of ZED-left the outputs cover: auto (the default: where this frame's depth pixels
    /// land, or with none where the depth camera looks over min_depth..max_depth), full, or
    /// [x, y, width, height].
    pub roi: Roi,
}

impl Default for Params {
    fn default() -> Self {
        let s = Settings::default();
        Params {
            drivers: Drivers::default(),
            mode: s.mode,
            depth_unit: s.depth_unit,
            min_depth: s.min_depth,
            max_depth: s.max_depth,
            max_jump: s.max_jump,
            calibration_file: String::new(),
            invalid_value: s.invalid_value as f64,
            depth_timeout: 3.0,
            check: false,
            refine: false,
            check_slop: 0.02,
            depth_delay: 0.0,
            texture_slop: 0.2,
            roi: s.roi,
        }
    }
}

impl Params {
    /// Checks the values serde cannot: each error names the parameter and what it needs.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            (
                self.min_depth > 0.0 && self.min_depth < self.max_depth,
                format!(
                    "parameter min_depth/max_depth: need 0 < min_depth < max_depth, got {} / {}",
                    self.min_depth, self.max_depth
                ),
            ),
            (
                self.check_slop > 0.0,
                format!("parameter check_slop: need > 0 s, got {}", self.check_slop),
            ),
            (
                self.depth_delay >= 0.0 && self.depth_delay.is_finite(),
                format!("parameter depth_delay: need ≥ 0 s, got {}", self.depth_delay),
            ),
            (
                self.texture_slop > 0.0,
                format!("parameter texture_slop: need > 0 s, got {}", self.texture_slop),
            ),
        ];
        plantstereo_runtime::params::first_failed(checks)
    }

    /// The registration settings these parameters give.
    pub fn settings(&self) -> Settings {
        Settings {
            mode: self.mode,
            depth_unit: self.depth_unit,
            min_depth: self.min_depth,
            max_depth: self.max_depth,
            max_jump: self.max_jump,
            invalid_value: self.invalid_value as f32,
            roi: self.roi,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pass_and_each_bad_value_is_named() {
        assert_eq!(Params::default().validate(), Ok(()));
        let bad = |edit: &dyn Fn(&mut Params), name: &str| {
            let mut p = Params::default();
            edit(&mut p);
            let err = p.validate().unwrap_err();
            assert!(err.starts_with(&format!("parameter {name}")), "{err}");
        };
        bad(&|p| p.min_depth = 0.0, "min_depth/max_depth");
        bad(&|p| p.max_depth = p.min_depth, "min_depth/max_depth");
        bad(&|p| p.min_depth = f64::NAN, "min_depth/max_depth");
        bad(&|p| p.check_slop = 0.0, "check_slop");
        bad(&|p| p.depth_delay = -0.1, "depth_delay");
        bad(&|p| p.depth_delay = f64::INFINITY, "depth_delay");
        bad(&|p| p.texture_slop = f64::NAN, "texture_slop");
        let s = Params::default().settings();
        assert_eq!(
            (s.min_depth, s.max_depth),
            (Params::default().min_depth, Params::default().max_depth)
        );
    }
}

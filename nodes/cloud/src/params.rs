//! The cloud node's parameters (`-p name:=value` or `--params-file`), their defaults and their checks,
//! in one place.

use serde::Deserialize;

use crate::frame::{Settings, Sources};
use crate::{CloudParams, SegmentParams};
use plantstereo_runtime::Drivers;

/// Node parameters (`-p name:=value`, `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Which ZED driver release's topics to read (`drivers.zed`).
    pub drivers: Drivers,
    /// Depth range kept (m).
    pub min_depth: f64,
    pub max_depth: f64,
    /// Publish organised clouds (one point per pixel, NaN where none) instead of dense ones.
    pub organised: bool,
    /// Write every n-th frame's labelled cloud as PLY into `ply_dir`; 0 never.
    pub ply_every: u64,
    pub ply_dir: String,
    pub ground_tolerance: f64,
    pub excess_green: f64,
    /// Statistical outlier removal over a (2r + 1)² pixel window; 0 off.
    pub outlier_radius: usize,
    pub outlier_std_ratio: f64,
    /// The published clouds' voxel down-sampling cube side (m); 0 off. Traits and PLY use every point.
    pub voxel_size: f64,
    /// Points a published cloud holds at most, thinned evenly (an organised cloud: every s-th pixel row
    /// and column); 0 no limit. 300 000 points are 4.8 MB a cloud: 15 Hz over DDS on one link.
    pub max_points: usize,
    /// Disparity/image stamps closer than this (s) belong together.
    pub slop: f64,
    /// Keep only disparities of these sources (`matched`, `border`, `interpolated`, `plane`, comma
    /// separated) from the stereo node's `/plantstereo/stereo/confidence` (its `dense: true`); empty: all.
    pub sources: String,
}

impl Default for Params {
    fn default() -> Self {
        let segment = SegmentParams::default();
        let cloud = CloudParams::default();
        Params {
            drivers: Drivers::default(),
            min_depth: cloud.min_depth,
            max_depth: cloud.max_depth,
            organised: false,
            ply_every: 0,
            ply_dir: "clouds".into(),
            ground_tolerance: segment.ground_tolerance,
            excess_green: segment.excess_green,
            outlier_radius: 0,
            outlier_std_ratio: 2.0,
            voxel_size: 0.0,
            max_points: 300_000,
            slop: 0.005,
            sources: String::new(),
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
                self.voxel_size >= 0.0 && self.voxel_size.is_finite(),
                format!(
                    "parameter voxel_size: need ≥ 0 m (0: off), got {}",
                    self.voxel_size
                ),
            ),
            (
                self.outlier_std_ratio > 0.0 && self.outlier_std_ratio.is_finite(),
                format!(
                    "parameter outlier_std_ratio: need > 0, got {}",
                    self.outlier_std_ratio
                ),
            ),
            (
                self.slop >= 0.0 && self.slop.is_finite(),
                format!("parameter slop: need ≥ 0 s, got {}", self.slop),
            ),
            (
                self.ground_tolerance > 0.0 && self.ground_tolerance.is_finite(),
                format!(
                    "parameter ground_tolerance: need > 0 m, got {}",
                    self.ground_tolerance
                ),
            ),
        ];
        plantstereo_runtime::params::first_failed(checks)?;
        self.sources().map(|_| ())
    }

    /// The disparity sources to keep (`None`: all).
    pub fn sources(&self) -> Result<Option<Sources>, String> {
        (!self.sources.is_empty())
            .then(|| self.sources.parse())
            .transpose()
            .map_err(|e| format!("parameter sources: {e}"))
    }

    /// The pipeline settings these parameters give.
    pub fn settings(&self) -> Settings {
        Settings {
            cloud: CloudParams {
                min_depth: self.min_depth,
                max_depth: self.max_depth,
            },
            segment: SegmentParams {
                ground_tolerance: self.ground_tolerance,
                excess_green: self.excess_green,
                ..Default::default()
            },
            traits: Default::default(),
            organised: self.organised,
            outlier_radius: self.outlier_radius,
            outlier_std_ratio: self.outlier_std_ratio,
            voxel_size: self.voxel_size,
            max_points: self.max_points,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pass_and_each_bad_value_is_named() {
        let p = Params::default();
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(p.settings().cloud, CloudParams::default());
        assert_eq!(p.sources(), Ok(None));
        let cases: [(Params, &str); 6] = [
            (
                Params {
                    min_depth: 2.0,
                    max_depth: 1.0,
                    ..Default::default()
                },
                "parameter min_depth/max_depth",
            ),
            (
                Params {
                    voxel_size: -0.01,
                    ..Default::default()
                },
                "parameter voxel_size",
            ),
            (
                Params {
                    outlier_std_ratio: f64::NAN,
                    ..Default::default()
                },
                "parameter outlier_std_ratio",
            ),
            (
                Params {
                    slop: -1.0,
                    ..Default::default()
                },
                "parameter slop",
            ),
            (
                Params {
                    ground_tolerance: 0.0,
                    ..Default::default()
                },
                "parameter ground_tolerance",
            ),
            (
                Params {
                    sources: "matched,glued".into(),
                    ..Default::default()
                },
                "parameter sources: 'glued'",
            ),
        ];
        for (params, named) in cases {
            let err = params.validate().unwrap_err();
            assert!(err.starts_with(named), "{err}");
        }
        let keep = Params {
            sources: "matched, plane".into(),
            ..Default::default()
        }
        .sources()
        .unwrap()
        .unwrap();
        assert!(keep.keeps(plantstereo_msgs::plantstereo::StereoSource::Matched as u8));
        assert!(!keep.keeps(plantstereo_msgs::plantstereo::StereoSource::Border as u8));
    }
}

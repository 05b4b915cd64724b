//! The stereo node's own parameters (`-p name:=value` or `--params-file`), their defaults and their
//! checks, in one place; the matcher's (`method`, `block_size`, `p1`, …) are
//! [`crate::matcher::MatcherConfig`]'s, the same names as the CLI's flags.

use serde::Deserialize;

use crate::window::window_for;
use crate::Window;
use plantstereo_runtime::roi::Roi;
use plantstereo_runtime::Drivers;

#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Which ZED driver release's topics to read (`drivers.zed`).
    pub drivers: Drivers,
    /// fixed (min_disparity, num_disparities) or auto (from the registered disparity, else the last frame).
    pub window: String,
    pub min_disparity: i32,
    pub num_disparities: usize,
    /// auto: pixels added on both sides of the observed range.
    pub auto_margin: f64,
    /// Left/right stamps closer than this (s) form a pair.
    pub slop: f64,
    /// Value of pixels without disparity (below min_disparity, as the message defines).
    pub invalid_value: f64,
    /// Fill what matching rejected (`crate::dense`) and publish each pixel's source on
    /// `/plantstereo/stereo/confidence`.
    pub dense: bool,
    /// The window of ZED-left to match and publish: auto (the register node's window, where the depth
    /// camera looks; the whole frame until it publishes one), full, or [x, y, width, height].
    pub roi: Roi,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            drivers: Drivers::default(),
            window: "fixed".into(),
            min_disparity: 0,
            num_disparities: 256,
            auto_margin: 8.0,
            slop: 0.005,
            invalid_value: -1.0,
            dense: false,
            roi: Roi::Auto,
        }
    }
}

impl Params {
    /// Checks the values serde cannot: each error names the parameter and what it needs.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            (
                self.window == "fixed" || self.window == "auto",
                format!(
                    "parameter window: '{}' is not a window mode: expected fixed or auto",
                    self.window
                ),
            ),
            (
                self.num_disparities > 0,
                "parameter num_disparities: need > 0".to_owned(),
            ),
            (
                self.auto_margin >= 0.0 && self.auto_margin.is_finite(),
                format!("parameter auto_margin: need ≥ 0 px, got {}", self.auto_margin),
            ),
            (
                self.slop >= 0.0 && self.slop.is_finite(),
                format!("parameter slop: need ≥ 0 s, got {}", self.slop),
            ),
        ];
        plantstereo_runtime::params::first_failed(checks)
    }

    /// The window to search: the fixed one, or with `auto` the observed disparity range widened by
    /// `auto_margin` (the fixed one until a range is observed).
    pub fn window(&self, observed: Option<(f32, f32)>) -> Window {
        let fixed = Window {
            min_disparity: self.min_disparity,
            num_disparities: self.num_disparities,
        };
        match (self.window.as_str(), observed) {
            ("auto", Some(range)) => window_for(range, self.auto_margin as f32, 16),
            _ => fixed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pass_each_bad_value_is_named_and_auto_follows_the_range() {
        let p = Params::default();
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(
            p.window(Some((20.0, 40.0))),
            Window {
                min_disparity: 0,
                num_disparities: 256
            }
        );
        let cases: [(Params, &str); 4] = [
            (
                Params {
                    window: "wide".into(),
                    ..Default::default()
                },
                "parameter window: 'wide' is not a window mode",
            ),
            (
                Params {
                    num_disparities: 0,
                    ..Default::default()
                },
                "parameter num_disparities",
            ),
            (
                Params {
                    auto_margin: -1.0,
                    ..Default::default()
                },
                "parameter auto_margin",
            ),
            (
                Params {
                    slop: f64::INFINITY,
                    ..Default::default()
                },
                "parameter slop",
            ),
        ];
        for (params, named) in cases {
            let err = params.validate().unwrap_err();
            assert!(err.starts_with(named), "{err}");
        }
        let auto = Params {
            window: "auto".into(),
            ..Default::default()
        };
        assert_eq!(
            auto.window(None),
            p.window(None),
            "fixed until a range is observed"
        );
        assert_eq!(auto.window(Some((20.0, 40.0))), window_for((20.0, 40.0), 8.0, 16));
    }
}

//! The eval node's parameters (`-p name:=value` or `--params-file`) and their defaults.

use serde::Deserialize;

/// Node parameters (`-p name:=value`, `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// D_max: ground truth counts where 0 < d* < D_max.
    pub max_disparity: f64,
    pub thresholds: Vec<f64>,
    /// Warn (rate-limited) when a frame's valid-only bad-3 exceeds this (%).
    pub warn_bad3: f64,
    /// Stereo and registered stamps closer than this (s) are one frame.
    pub slop: f64,
    /// Seconds the depth camera's stamps lag the exposure (the Mech-Eye interface stamps at publish
    /// time): subtracted from registered stamps before pairing them with stereo frames.
    pub depth_delay: f64,
    /// Log the running summary every this many frames.
    pub summary_every: u64,
    /// Warn (rate-limited) when the register node measures a registration error above this (px): the
    /// ground truth itself is that far off.
    pub warn_registration_px: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            max_disparity: 256.0,
            thresholds: vec![1.0, 3.0, 5.0],
            warn_bad3: 10.0,
            slop: 0.03,
            depth_delay: 0.0,
            summary_every: 20,
            warn_registration_px: 2.0,
        }
    }
}

//! The matcher settings, defined once for the node (parameters, serde) and the file CLI (flags, clap) with
//! the same names and defaults, and the matcher they build: SGM, BM or a loaded GwcNet.

use std::path::Path;
use std::sync::{Arc, Mutex};

use anyhow::Context as _;
use serde::Deserialize;

use crate::bm::BmParams;
use crate::gwcnet::{GwcNet, Runtime};
use crate::sgm::{MatchingCost, Paths, SgmParams};
use crate::{DisparityMap, Window};

/// Every matcher setting. 0 (or a negative uniqueness) takes the method's default where a comment says
/// so; as node parameters the names are the same (`-p block_size:=5`).
#[derive(Debug, Clone, PartialEq, Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct MatcherConfig {
    /// Matcher: sgm, bm or gwcnet (needs --model; the window's minimum is the disparity offset).
    #[arg(long, default_value = "sgm", value_parser = ["sgm", "bm", "gwcnet"])]
    pub method: String,
    /// GwcNet: the exported ONNX model (its .json sidecar beside it).
    #[arg(long, default_value = "")]
    pub model: String,
    /// GwcNet runtime: tract (CPU) or ort (ONNX Runtime, build feature `ort`, ORT_DYLIB_PATH).
    #[arg(long, default_value = "tract")]
    pub runtime: String,
    /// GwcNet device with ort: cpu, cuda or tensorrt.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Block size; 0 takes the method's (SGM 3, BM 15).
    #[arg(long, default_value_t = 0)]
    pub block_size: usize,
    /// SGM penalty for ±1 px steps; 0 takes the cost's (bt 216, census 72).
    #[arg(long, default_value_t = 0)]
    pub p1: u16,
    /// SGM penalty for larger steps; 0 takes the cost's (bt 864, census 288).
    #[arg(long, default_value_t = 0)]
    pub p2: u16,
    /// Uniqueness ratio in percent; negative takes the method's (SGM 10, BM 15).
    #[arg(long, default_value_t = -1, allow_negative_numbers = true)]
    pub uniqueness_ratio: i64,
    /// Left-right check tolerance (px); negative disables it.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub disp12_max_diff: i32,
    #[arg(long, default_value_t = 100)]
    pub speckle_window_size: usize,
    /// Largest disparity step (px) within one speckle region (OpenCV's speckleRange, which it
    /// multiplies by 16). OpenCV's documentation: "1 or 2 is good enough"; 32 (its sample's, the
    /// paper's) joins a leaf's stray patch to any surface within 32 px.
    #[arg(long, default_value_t = 2)]
    pub speckle_range: i32,
    /// Clip of the x-Sobel prefilter, 1..=63; 0 takes the method's (SGM 15, BM 31).
    #[arg(long, default_value_t = 0)]
    pub pre_filter_cap: i32,
    /// BM: minimum texture over the block.
    #[arg(long, default_value_t = 10)]
    pub texture_threshold: u32,
    /// SGM aggregation paths: 3 or 5 (one pass; 5 is OpenCV's default), 4 or 8 (two passes).
    #[arg(long, default_value_t = 5)]
    pub paths: u8,
    /// SGM matching cost: bt (Birchfield–Tomasi, OpenCV's) or census (5×5, Hamming distance).
    #[arg(long, default_value = "bt")]
    pub cost: String,
    /// SGM left border: full (every column from min_disparity on, over the disparities feasible there)
    /// or opencv (only x ≥ min + D, bit-identical to OpenCV's StereoSGBM).
    #[arg(long, default_value = "full", value_parser = ["full", "opencv"])]
    pub borders: String,
    /// SGM colour-adaptive P2: P2 falls as τ / (τ + Δ) with the colour step Δ along each path, so
    /// disparity may jump at a leaf's edge (τ = this, grey levels); 0 keeps P2 constant (OpenCV's).
    #[arg(long, default_value_t = 10)]
    pub p2_colour_scale: u16,
    /// Worker threads for matching; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

impl Default for MatcherConfig {
    /// The flags' defaults: one definition for both.
    fn default() -> Self {
        #[derive(clap::Parser)]
        struct Defaults {
            #[command(flatten)]
            config: MatcherConfig,
        }
        <Defaults as clap::Parser>::parse_from(["defaults"]).config
    }
}

/// The matcher and its parameters, whichever method.
#[derive(Debug, Clone)]
pub enum Matcher {
    Sgm(SgmParams),
    Bm(BmParams),
    /// One network, one pair at a time.
    GwcNet(Arc<Mutex<GwcNet>>),
}

impl MatcherConfig {
    /// The SGM the node and the CLI run when nothing is set: the paper's parameters over the full
    /// width, P2 adapted to colour, speckles within 2 px.
    pub fn default_sgm() -> SgmParams {
        match MatcherConfig::default().matcher() {
            Ok(Matcher::Sgm(params)) => params,
            _ => unreachable!("the default method is sgm, which needs no model"),
        }
    }

    /// The matcher these settings describe (GwcNet: loads the model); errors name the setting.
    pub fn matcher(&self) -> anyhow::Result<Matcher> {
        let or = |given: i64, default: u32| if given < 0 { default } else { given as u32 };
        let block = |default: usize| {
            if self.block_size == 0 {
                default
            } else {
                self.block_size
            }
        };
        let cap = |default: i32| {
            if self.pre_filter_cap == 0 {
                default
            } else {
                self.pre_filter_cap
            }
        };
        match self.method.as_str() {
            "sgm" => {
                let cost: MatchingCost = self.cost.parse().map_err(|e| anyhow::anyhow!("cost: {e}"))?;
                let (p1, p2) = cost.penalties();
                let nonzero = |given: u16, default: u16| if given == 0 { default } else { given };
                Ok(Matcher::Sgm(SgmParams {
                    block_size: block(3),
                    p1: nonzero(self.p1, p1),
                    p2: nonzero(self.p2, p2),
                    uniqueness_ratio: or(self.uniqueness_ratio, 10),
                    disp12_max_diff: self.disp12_max_diff,
                    speckle_window_size: self.speckle_window_size,
                    speckle_range: self.speckle_range,
                    pre_filter_cap: cap(15),
                    paths: Paths::try_from(self.paths).map_err(|e| anyhow::anyhow!("paths: {e}"))?,
                    cost,
                    borders: self
                        .borders
                        .parse()
                        .map_err(|e| anyhow::anyhow!("borders: {e}"))?,
                    p2_colour_scale: self.p2_colour_scale,
                }))
            }
            "bm" => Ok(Matcher::Bm(BmParams {
                block_size: block(15),
                pre_filter_cap: cap(31),
                texture_threshold: self.texture_threshold,
                uniqueness_ratio: or(self.uniqueness_ratio, 15),
            })),
            "gwcnet" => {
                anyhow::ensure!(
                    !self.model.is_empty(),
                    "model: method gwcnet needs the path of an exported .onnx model"
                );
                let runtime = Runtime::parse(&self.runtime, &self.device).map_err(anyhow::Error::msg)?;
                let model = Path::new(&self.model);
                let net = GwcNet::load(model, runtime, self.threads)?;
                tracing::info!(model = %model.display(), runtime = runtime.name(), maxdisp = net.sidecar().maxdisp, "GwcNet loaded");
                Ok(Matcher::GwcNet(Arc::new(Mutex::new(net))))
            }
            other => anyhow::bail!("method: '{other}' is not a matcher: expected sgm, bm or gwcnet"),
        }
    }
}

impl Matcher {
    /// The disparities actually searched for `window`: GwcNet covers its maxdisp from the window's
    /// minimum (the disparity offset).
    pub fn searched(&self, window: Window) -> Window {
        match self {
            Matcher::GwcNet(net) => Window {
                min_disparity: window.min_disparity.max(0),
                num_disparities: net.lock().map_or(window.num_disparities, |n| n.sidecar().maxdisp),
            },
            _ => window,
        }
    }

    /// This matcher with SGM's OpenCV borders (its first matched column min + D): for a pair cut with
    /// that reach left of what is wanted (`region`). Other methods are unchanged.
    pub fn with_opencv_borders(&self) -> Matcher {
        match self {
            Matcher::Sgm(p) => Matcher::Sgm(SgmParams {
                borders: crate::Borders::OpenCv,
                ..*p
            }),
            other => other.clone(),
        }
    }

    /// Matches one rectified pair over `window`.
    pub fn run(
        &self,
        left: &image::RgbImage,
        right: &image::RgbImage,
        window: Window,
    ) -> anyhow::Result<DisparityMap> {
        Ok(match self {
            Matcher::Sgm(p) => crate::sgm::compute(left, right, window, p)?,
            Matcher::Bm(p) => crate::bm::compute(left, right, window, p)?,
            Matcher::GwcNet(net) => {
                let mut net = net
                    .lock()
                    .map_err(|_| anyhow::anyhow!("GwcNet failed on an earlier pair"))?;
                net.compute(left, right, window.min_disparity.max(0) as u32)?
            }
        })
    }
}

/// The worker pool matching runs on: `threads` workers, or one per core for 0.
pub fn thread_pool(threads: usize) -> anyhow::Result<Arc<rayon::ThreadPool>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("stereo-worker-{i}"))
        .build()
        .context("cannot start the matching threads")?;
    Ok(Arc::new(pool))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_parameters_and_flags_share_names_and_defaults() {
        let defaults = MatcherConfig::default();
        let from_params: MatcherConfig = serde_yaml::from_str("{}").unwrap();
        assert_eq!(from_params, defaults);
        let Matcher::Sgm(sgm) = defaults.matcher().unwrap() else {
            panic!("sgm by default")
        };
        assert_eq!(MatcherConfig::default_sgm(), sgm);
        assert_eq!(
            sgm,
            SgmParams {
                borders: crate::Borders::Full,
                p2_colour_scale: 10,
                speckle_range: 2,
                ..SgmParams::default()
            },
            "the paper's SGM parameters, over the full width, P2 adapted to colour steps, speckles \
             within 2 px"
        );
        // Every setting reachable both ways, with the same meaning.
        #[derive(clap::Parser)]
        struct Flags {
            #[command(flatten)]
            config: MatcherConfig,
        }
        let flags = <Flags as clap::Parser>::parse_from([
            "x",
            "--method",
            "bm",
            "--pre-filter-cap",
            "15",
            "--block-size",
            "9",
            "--uniqueness-ratio",
            "0",
        ])
        .config;
        let params: MatcherConfig =
            serde_yaml::from_str("{method: bm, pre_filter_cap: 15, block_size: 9, uniqueness_ratio: 0}")
                .unwrap();
        assert_eq!(flags, params);
        let Matcher::Bm(bm) = params.matcher().unwrap() else {
            panic!("bm")
        };
        assert_eq!(
            (bm.pre_filter_cap, bm.block_size, bm.uniqueness_ratio),
            (15, 9, 0),
            "15 stays 15 for BM"
        );
        let Matcher::Bm(bm) = MatcherConfig {
            method: "bm".into(),
            ..defaults.clone()
        }
        .matcher()
        .unwrap() else {
            panic!("bm")
        };
        assert_eq!(bm, BmParams::default(), "0 and −1 take BM's own defaults");
        let err = MatcherConfig {
            paths: 6,
            ..defaults.clone()
        }
        .matcher()
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("paths:"), "{err}");
        let err = MatcherConfig {
            method: "gwcnet".into(),
            ..defaults
        }
        .matcher()
        .unwrap_err()
        .to_string();
        assert!(err.contains("model: method gwcnet needs"), "{err}");
        assert!(
            serde_yaml::from_str::<MatcherConfig>("{blocksize: 3}").is_err(),
            "typos are errors"
        );
    }
}

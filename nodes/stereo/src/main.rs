//! `stereo`: the stereo node (ZED pair → stereo_msgs/DisparityImage by SGM, BM or GwcNet) and, with
//! `--left`, the same matchers on files (float32 tiff, 0 = invalid, the PlantStereo convention) with the
//! time spent.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use plantstereo_stereo::bm::BmParams;
use plantstereo_stereo::gwcnet::{GwcNet, Runtime};
use plantstereo_stereo::sgm::{compute, MatchingCost, Paths, SgmParams};
use plantstereo_stereo::{DisparityMap, Window};

mod node;

#[derive(Parser)]
#[command(
    name = "stereo",
    about = "Semi-global matching of a rectified pair (PlantStereo parameters by default)"
)]
struct Cli {
    /// Match files instead of running the node: left image.
    #[arg(long, requires_all = ["right", "out"])]
    left: Option<PathBuf>,
    #[arg(long)]
    right: Option<PathBuf>,
    /// Float32 TIFF, 0 where no disparity was found.
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    min_disparity: i32,
    #[arg(long, default_value_t = 256)]
    num_disparities: usize,
    /// Block size (default: 3 for SGM, 15 for BM).
    #[arg(long)]
    block_size: Option<usize>,
    /// SGM penalty for ±1 px steps (default: the cost's, 216 for bt and 72 for census).
    #[arg(long)]
    p1: Option<u16>,
    /// SGM penalty for larger steps (default: the cost's, 864 for bt and 288 for census).
    #[arg(long)]
    p2: Option<u16>,
    /// Uniqueness ratio in percent (default: 10 for SGM, 15 for BM).
    #[arg(long)]
    uniqueness_ratio: Option<u32>,
    /// Left-right check tolerance (px); negative disables it.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    disp12_max_diff: i32,
    #[arg(long, default_value_t = 100)]
    speckle_window_size: usize,
    #[arg(long, default_value_t = 32)]
    speckle_range: i32,
    #[arg(long, default_value_t = 15)]
    pre_filter_cap: i32,
    /// SGM aggregation paths: 3 or 5 (one pass; 5 is OpenCV's default), 4 or 8 (two passes).
    #[arg(long, default_value_t = 5, value_parser = parse_paths)]
    paths: u8,
    /// SGM matching cost: bt (Birchfield–Tomasi, OpenCV's) or census (5×5, Hamming distance).
    #[arg(long, default_value = "bt", value_parser = ["bt", "census"])]
    cost: String,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Matcher: sgm, bm (then --block-size defaults to 15, uniqueness to 15) or gwcnet (needs --model;
    /// --min-disparity is the disparity offset).
    #[arg(long, default_value = "sgm", value_parser = ["sgm", "bm", "gwcnet"])]
    method: String,
    /// GwcNet: exported ONNX model (its .json sidecar beside it).
    #[arg(long)]
    model: Option<PathBuf>,
    /// GwcNet runtime: tract (CPU) or ort (ONNX Runtime, build feature `ort`, ORT_DYLIB_PATH).
    #[arg(long, default_value = "tract")]
    runtime: String,
    /// GwcNet device for ort: cpu, cuda or tensorrt.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// BM: minimum texture over the block.
    #[arg(long, default_value_t = 10)]
    texture_threshold: u32,
}

fn parse_paths(text: &str) -> Result<u8, String> {
    let count: u8 = text.parse().map_err(|_| format!("'{text}' is not a number"))?;
    Paths::try_from(count).map(|_| count).map_err(|e| e.to_string())
}

/// The matcher and its parameters, whichever method.
#[derive(Debug, Clone)]
enum Matcher {
    Sgm(SgmParams),
    Bm(BmParams),
    /// One network, one pair at a time.
    GwcNet(Arc<Mutex<GwcNet>>),
}

impl Matcher {
    fn gwcnet(model: &Path, runtime: &str, device: &str, threads: usize) -> anyhow::Result<Matcher> {
        let runtime = Runtime::parse(runtime, device).map_err(anyhow::Error::msg)?;
        let net = GwcNet::load(model, runtime, threads)?;
        tracing::info!(model = %model.display(), runtime = runtime.name(), maxdisp = net.sidecar().maxdisp, "GwcNet loaded");
        Ok(Matcher::GwcNet(Arc::new(Mutex::new(net))))
    }

    /// The disparities actually searched for `window`: GwcNet covers its maxdisp from the window's
    /// minimum (the disparity offset).
    fn searched(&self, window: Window) -> Window {
        match self {
            Matcher::GwcNet(net) => Window {
                min_disparity: window.min_disparity.max(0),
                num_disparities: net.lock().map_or(window.num_disparities, |n| n.sidecar().maxdisp),
            },
            _ => window,
        }
    }

    fn run(
        &self,
        left: &image::RgbImage,
        right: &image::RgbImage,
        window: Window,
    ) -> anyhow::Result<DisparityMap> {
        Ok(match self {
            Matcher::Sgm(p) => compute(left, right, window, p)?,
            Matcher::Bm(p) => plantstereo_stereo::bm::compute(left, right, window, p)?,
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
fn thread_pool(threads: usize) -> anyhow::Result<std::sync::Arc<rayon::ThreadPool>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("stereo-worker-{i}"))
        .build()
        .context("cannot start the matching threads")?;
    Ok(std::sync::Arc::new(pool))
}

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("stereo");
    match cli.left.clone() {
        Some(left) => offline(&cli, &left),
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros)),
    }
}

fn offline(cli: &Cli, left_path: &PathBuf) -> anyhow::Result<()> {
    let open = |p: &PathBuf| -> anyhow::Result<image::RgbImage> {
        Ok(image::open(p)
            .with_context(|| format!("cannot read image {}", p.display()))?
            .to_rgb8())
    };
    let (right_path, out) = (
        cli.right.as_ref().expect("clap requires it"),
        cli.out.as_ref().expect("clap requires it"),
    );
    let (left, right) = (open(left_path)?, open(right_path)?);
    let matcher = if cli.method == "gwcnet" {
        let model = cli
            .model
            .as_ref()
            .context("--method gwcnet needs --model path.onnx")?;
        Matcher::gwcnet(model, &cli.runtime, &cli.device, cli.threads)?
    } else if cli.method == "bm" {
        Matcher::Bm(BmParams {
            block_size: cli.block_size.unwrap_or(15),
            pre_filter_cap: if cli.pre_filter_cap == 15 {
                31
            } else {
                cli.pre_filter_cap
            },
            texture_threshold: cli.texture_threshold,
            uniqueness_ratio: cli.uniqueness_ratio.unwrap_or(15),
        })
    } else {
        let (block_size, cost) = (cli.block_size.unwrap_or(3), cli.cost.parse::<MatchingCost>()?);
        let (p1, p2) = cost.penalties();
        Matcher::Sgm(SgmParams {
            block_size,
            p1: cli.p1.unwrap_or(p1),
            p2: cli.p2.unwrap_or(p2),
            uniqueness_ratio: cli.uniqueness_ratio.unwrap_or(10),
            disp12_max_diff: cli.disp12_max_diff,
            speckle_window_size: cli.speckle_window_size,
            speckle_range: cli.speckle_range,
            pre_filter_cap: cli.pre_filter_cap,
            paths: Paths::try_from(cli.paths)?,
            cost,
        })
    };
    let window = Window {
        min_disparity: cli.min_disparity,
        num_disparities: cli.num_disparities,
    };
    let pool = thread_pool(cli.threads)?;
    let started = Instant::now();
    let map = pool.install(|| matcher.run(&left, &right, window))?;
    let seconds = started.elapsed().as_secs_f64();
    let data: Vec<f32> = map
        .data
        .iter()
        .map(|d| if d.is_finite() { *d } else { 0.0 })
        .collect();
    plantstereo_msgs::float_tiff::write(out, map.width as u32, map.height as u32, &data)?;
    println!(
        "{{\"seconds\": {seconds:.4}, \"density\": {:.4}, \"width\": {}, \"height\": {}}}",
        map.density(),
        map.width,
        map.height
    );
    Ok(())
}

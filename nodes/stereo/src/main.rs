//! `stereo`: the stereo node (ZED pair → stereo_msgs/DisparityImage by SGM, BM or GwcNet) and, with
//! `--left`, the same matchers on files (float32 tiff, 0 = invalid, the PlantStereo convention) with the
//! time spent.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use plantstereo_stereo::matcher::{thread_pool, MatcherConfig};
use plantstereo_stereo::Window;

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
    /// Fill what matching rejected (occlusions from the far side, holes of one surface interpolated).
    #[arg(long)]
    dense: bool,
    /// With --dense: where each pixel's disparity came from, as a mono8 PNG (0 none, 1 matched,
    /// 2 right-border fill, 3 interpolated, 4 ground plane).
    #[arg(long, requires = "dense")]
    source_out: Option<PathBuf>,
    /// The matcher and its settings (the node's parameters of the same names).
    #[command(flatten)]
    matcher: MatcherConfig,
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
    let matcher = cli.matcher.matcher()?;
    let window = Window {
        min_disparity: cli.min_disparity,
        num_disparities: cli.num_disparities,
    };
    let pool = thread_pool(cli.matcher.threads)?;
    let started = Instant::now();
    let mut map = pool.install(|| matcher.run(&left, &right, window))?;
    if cli.dense {
        let dense = pool.install(|| {
            plantstereo_stereo::dense::densify_for(&map, &left, &right, &Default::default(), window)
        });
        if let Some(path) = &cli.source_out {
            image::GrayImage::from_raw(map.width as u32, map.height as u32, dense.source)
                .expect("one source per pixel")
                .save(path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        map = dense.map;
    }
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

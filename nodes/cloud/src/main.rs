//! `cloud`: the cloud node (disparity + ZED-left image + camera_info → PointCloud2s and traits), or
//! on files: a disparity TIFF + image + camera file → PLY.

mod node;

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Parser;
use plantstereo_cloud::encode::write_ply;
use plantstereo_cloud::{plant_traits, points_from_disparity, segment, CloudParams, StereoGeometry};

/// Plant point clouds from disparity: a ROS 2 node, or a converter from files to PLY.
#[derive(Parser, Debug)]
#[command(name = "cloud", version)]
struct Cli {
    /// Convert files instead of running the node: float32 disparity TIFF (0 or NaN = invalid).
    #[arg(long, requires_all = ["image", "camera", "out"])]
    disparity: Option<PathBuf>,
    /// The left image the disparity belongs to.
    #[arg(long)]
    image: Option<PathBuf>,
    /// YAML with fx, fy, cx, cy (px) and baseline (m), as the simulator's camera.yaml.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// PLY to write (binary little-endian, xyz + rgb + label).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value_t = 0.3)]
    min_depth: f64,
    #[arg(long, default_value_t = 1.0)]
    max_depth: f64,
}

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("cloud");
    match cli.disparity.clone() {
        Some(disparity) => offline(&cli, &disparity),
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros)),
    }
}

fn offline(cli: &Cli, disparity_path: &Path) -> anyhow::Result<()> {
    let (w, h, disparity) = plantstereo_msgs::float_tiff::read(disparity_path)?;
    let image_path = cli.image.as_ref().expect("clap requires it");
    let image = image::open(image_path)
        .with_context(|| format!("cannot read image {}", image_path.display()))?
        .to_rgb8();
    let camera_path = cli.camera.as_ref().expect("clap requires it");
    let text = std::fs::read_to_string(camera_path)
        .with_context(|| format!("cannot read camera file {}", camera_path.display()))?;
    let geometry: StereoGeometry = serde_yaml::from_str(&text).with_context(|| {
        format!(
            "{}: expected fx, fy, cx, cy (px) and baseline (m)",
            camera_path.display()
        )
    })?;
    let params = CloudParams {
        min_depth: cli.min_depth,
        max_depth: cli.max_depth,
    };
    let cloud = points_from_disparity(&disparity, w, h, &image, &geometry, &params)?;
    if cloud.is_empty() {
        tracing::warn!("no valid disparity in the depth range: the PLY has no points");
    }
    let (plane, labels) = segment(&cloud, &Default::default());
    let traits = plant_traits(&cloud, &labels, plane.as_ref(), &Default::default());
    let out = cli.out.as_ref().expect("clap requires it");
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?,
    );
    write_ply(&mut file, &cloud, &labels)?;
    std::io::Write::flush(&mut file)?;
    println!(
        "{{\"points\": {}, \"plant_points\": {}, \"plant_height_m\": {:.4}, \"canopy_area_m2\": {:.6}, \"footprint_area_m2\": {:.6}, \"ground_found\": {}}}",
        cloud.len(),
        traits.plant_points,
        traits.plant_height,
        traits.canopy_area,
        traits.footprint_area,
        plane.is_some()
    );
    Ok(())
}

//! `cloud`: the cloud node (disparity + ZED-left image + camera_info → PointCloud2s and traits), or
//! on files: a disparity TIFF + image + camera file → PLY, through the node's own `frame::process`.

mod node;

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Parser;
use plantstereo_cloud::encode::write_ply;
use plantstereo_cloud::frame::{process, Settings};
use plantstereo_cloud::{CloudParams, StereoGeometry};
use plantstereo_msgs::image_view::{from_f32, from_rgb8, FloatImage};
use plantstereo_msgs::sensor_msgs::CameraInfo;
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;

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
    /// Statistical outlier removal over a (2r + 1)² pixel window; 0 off (the node's `outlier_radius`).
    #[arg(long, default_value_t = 0)]
    outlier_radius: usize,
    #[arg(long, default_value_t = 2.0)]
    outlier_std_ratio: f64,
    /// Voxel down-sampling of the PLY: cube side (m); 0 off (the node's `voxel_size`, which thins the
    /// published clouds).
    #[arg(long, default_value_t = 0.0)]
    voxel_size: f64,
}

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("cloud");
    match cli.disparity.clone() {
        Some(disparity) => offline(&cli, &disparity),
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros)),
    }
}

/// The files as the messages the node receives, then the node's own pipeline (`frame::process`).
fn offline(cli: &Cli, disparity_path: &Path) -> anyhow::Result<()> {
    let (w, h, disparity) = plantstereo_msgs::float_tiff::read(disparity_path)?;
    let image_path = cli.image.as_ref().expect("clap requires it");
    let image = image::open(image_path)
        .with_context(|| format!("cannot read image {}", image_path.display()))?
        .to_rgb8();
    let camera_path = cli.camera.as_ref().expect("clap requires it");
    let text = std::fs::read_to_string(camera_path)
        .with_context(|| format!("cannot read camera file {}", camera_path.display()))?;
    let camera: StereoGeometry = serde_yaml::from_str(&text).with_context(|| {
        format!(
            "{}: expected fx, fy, cx, cy (px) and baseline (m)",
            camera_path.display()
        )
    })?;
    let header = Header::default();
    let values = FloatImage::from_raw(w as u32, h as u32, disparity)
        .context("the disparity TIFF's size does not match its data")?;
    let disparity = DisparityImage {
        header: header.clone(),
        image: from_f32(header.clone(), &values),
        f: camera.fx as f32,
        t: camera.baseline as f32,
        // 0 (and NaN) mark pixels without disparity in the PlantStereo files.
        min_disparity: f32::MIN_POSITIVE,
        ..Default::default()
    };
    let info = CameraInfo {
        width: w as u32,
        height: h as u32,
        k: [
            camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0,
        ],
        ..Default::default()
    };
    let settings = Settings {
        cloud: CloudParams {
            min_depth: cli.min_depth,
            max_depth: cli.max_depth,
        },
        outlier_radius: cli.outlier_radius,
        outlier_std_ratio: cli.outlier_std_ratio,
        voxel_size: cli.voxel_size,
        max_points: 0,
        ..Default::default()
    };
    let frame = process(&disparity, &from_rgb8(header, &image), &info, &settings)?;
    if frame.cloud.is_empty() {
        tracing::warn!("no valid disparity in the depth range: the PLY has no points");
    }
    let out = cli.out.as_ref().expect("clap requires it");
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?,
    );
    // The PLY of every point, or with --voxel-size of the cubes (as the node publishes them).
    let (cloud, labels) = plantstereo_cloud::frame::published_points(&frame.cloud, &frame.labels, &settings);
    write_ply(&mut file, &cloud, &labels)?;
    std::io::Write::flush(&mut file)?;
    let t = &frame.traits;
    println!(
        "{{\"points\": {}, \"plant_points\": {}, \"plant_height_m\": {:.4}, \"canopy_area_m2\": {:.6}, \"footprint_area_m2\": {:.6}, \"ground_found\": {}}}",
        frame.cloud.len(),
        t.plant_points,
        t.plant_height,
        t.canopy_area,
        t.footprint_area,
        t.ground_found
    );
    Ok(())
}

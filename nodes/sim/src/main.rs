//! `sim`: the scene simulator — render frames to files, write a rosbag2 bag or a PlantStereo-layout
//! dataset, or publish live on the real driver topics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use plantstereo_bag::Compression;
use plantstereo_sim::{output, produce, render, PlantKind, Scene, SceneConfig};

mod live;

#[derive(Parser)]
#[command(name = "sim", about = "Synthetic plant scenes with exact ground truth")]
struct Cli {
    /// Scene file (YAML); defaults are the PlantStereo rig with a spinach plant.
    #[arg(long, global = true)]
    scene: Option<PathBuf>,
    /// Driver releases whose topics and frames to follow, overriding the scene file's (e.g.
    /// `zed4,mecheye2.0` for zed-ros2-wrapper 4.x–5.0 and Mech-Eye SDK 2.0).
    #[arg(long, global = true)]
    drivers: Option<plantstereo_runtime::Drivers>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render frames to image files (left/right png, disparity and Mech-Mind depth tiff, labels).
    Render {
        #[arg(short, long)]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        frames: u32,
    },
    /// Write a rosbag2 bag of the scene's frames (real driver topics and /sim ground truth).
    Bag {
        #[arg(short, long)]
        out: PathBuf,
        /// Frames (default: the scene file's frames.count).
        #[arg(long)]
        frames: Option<u32>,
        #[arg(long)]
        zstd: bool,
    },
    /// Write a dataset in the PlantStereo layout (ROOT/<plant>/<split>/{left_view,right_view,disp,disp_high_acc}).
    Dataset {
        #[arg(short, long)]
        out: PathBuf,
        /// Frames per plant (default: the scene file's frames.count).
        #[arg(long)]
        frames: Option<u32>,
        /// Plants (subsets) to generate.
        #[arg(long, value_delimiter = ',', default_value = "spinach,tomato,pepper,pumpkin")]
        plants: Vec<String>,
        /// Shares of training, validation and testing frames.
        #[arg(long, value_delimiter = ',', default_value = "0.6,0.2,0.2")]
        split: Vec<f64>,
    },
    /// Publish live on the real driver topics (ZED, Mech-Mind, /tf_static) and /sim ground truth, looping
    /// over pre-rendered frames.
    Live {
        /// Frames to pre-render and cycle through (default: the scene file's frames.count).
        #[arg(long)]
        frames: Option<u32>,
        /// Publishing rate (Hz; default: the scene file's frames.rate_hz).
        #[arg(long)]
        rate: Option<f64>,
        /// Stop after publishing this many frame sets.
        #[arg(long)]
        count: Option<u64>,
        /// Pace by a consumer: after each frame set, wait for one message on this topic (e.g.
        /// /plantstereo/stereo/disparity) before the next; empty: publish at the rate alone.
        #[arg(long, default_value = "")]
        pace: String,
        /// Seconds to wait for --pace before publishing the next frame set anyway.
        #[arg(long, default_value_t = 30.0)]
        pace_timeout: f64,
    },
}

fn load(path: &Option<PathBuf>) -> anyhow::Result<SceneConfig> {
    match path {
        None => Ok(SceneConfig::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read scene file {}", p.display()))?;
            Ok(SceneConfig::from_yaml(&text, &p.display().to_string())?)
        }
    }
}

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("sim");
    let mut config = load(&cli.scene)?;
    if let Some(drivers) = cli.drivers {
        config.drivers = drivers;
    }
    match cli.command {
        Command::Render { out, frames } => {
            let started = Instant::now();
            let scene = Scene::build(&config);
            tracing::info!(seconds = started.elapsed().as_secs_f64(), "scene built");
            for i in 0..frames {
                let started = Instant::now();
                let set = render(&scene, i);
                tracing::info!(frame = i, seconds = started.elapsed().as_secs_f64(), "rendered");
                output::save_frame(&out.join(format!("{i:06}")), &set, &scene)?;
            }
        }
        Command::Bag { out, frames, zstd } => {
            config.frames.count = frames.unwrap_or(config.frames.count);
            let compression = if zstd {
                Compression::Zstd
            } else {
                Compression::None
            };
            let n = produce::write_bag(&config, &out, compression)?;
            println!(
                "wrote {n} messages ({} frames) to {}",
                config.frames.count,
                out.display()
            );
        }
        Command::Dataset {
            out,
            frames,
            plants,
            split,
        } => {
            config.frames.count = frames.unwrap_or(config.frames.count);
            let plants = plants
                .iter()
                .map(|p| p.parse::<PlantKind>().map_err(anyhow::Error::msg))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let [train, validation, test] = split[..] else {
                anyhow::bail!("--split needs three shares (training,validation,testing), got {split:?}");
            };
            anyhow::ensure!(
                train >= 0.0 && validation >= 0.0 && test >= 0.0 && train + validation + test > 0.0,
                "--split shares must be ≥ 0 and not all 0"
            );
            let n = produce::write_dataset(&config, &out, &plants, [train, validation, test])?;
            println!("wrote {n} pairs to {}", out.display());
        }
        Command::Live {
            frames,
            rate,
            count,
            pace,
            pace_timeout,
        } => {
            config.frames.count = frames.unwrap_or(config.frames.count).max(1);
            let rate = rate.unwrap_or(config.frames.rate_hz);
            anyhow::ensure!(rate > 0.0, "--rate must be > 0");
            let pace =
                (!pace.is_empty()).then(|| (pace, std::time::Duration::from_secs_f64(pace_timeout.max(0.1))));
            tokio::runtime::Runtime::new()?.block_on(live::run(config, rate, count, pace, ros))?;
        }
    }
    Ok(())
}

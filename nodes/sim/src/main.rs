//! `sim`: the scene simulator — render frames to files, write a rosbag2 bag or a PlantStereo-layout
//! dataset, or publish live on the real driver topics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use plantstereo_bag::Compression;
use plantstereo_sim::{output, produce, render, PlantKind, Scene, SceneConfig};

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
                .map(|p| {
                    PlantKind::ALL.into_iter().find(|k| k.name() == p).ok_or_else(|| {
                        anyhow::anyhow!("unknown plant '{p}': expected spinach, tomato, pepper or pumpkin")
                    })
                })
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
            tokio::runtime::Runtime::new()?.block_on(live(config, rate, count, pace, ros))?;
        }
    }
    Ok(())
}

/// The live camera simulator: pre-renders the frames, then publishes them in a loop with fresh stamps.
async fn live(
    config: SceneConfig,
    rate: f64,
    count: Option<u64>,
    pace: Option<(String, std::time::Duration)>,
    ros: plantstereo_runtime::RosArgs,
) -> anyhow::Result<()> {
    use output::topics;
    use plantstereo_msgs::builtin_interfaces::Time;
    use plantstereo_runtime::{qos, Publish};

    let mut node = plantstereo_runtime::RosNode::new("sim", &ros)?;
    let scene = Scene::build(&config);
    let indices: Vec<u32> = (0..config.frames.count).collect();
    let bar = indicatif::ProgressBar::new(indices.len() as u64);
    let frames = tokio::task::block_in_place(|| produce::render_frames(&scene, &indices, &bar));
    bar.finish_and_clear();
    // The drivers' QoS: the ZED wrapper's rclcpp::QoS(10), the Mech-Eye interface's depth 1 (reliable).
    let (stream, driver) = (qos::reliable(10), output::DriverTopics::of(scene.config.drivers));
    let left = node.publisher(driver.left_image, stream.clone())?;
    let right = node.publisher(driver.right_image, stream.clone())?;
    let left_info = node.publisher(driver.left_info, stream.clone())?;
    let right_info = node.publisher(driver.right_info, stream.clone())?;
    let depth = node.publisher(driver.depth, qos::reliable(1))?;
    let depth_info = node.publisher(driver.depth_info, qos::reliable(1))?;
    let gt_disparity = node.publisher(topics::GT_DISPARITY, stream.clone())?;
    let gt_depth = node.publisher(topics::GT_DEPTH, stream.clone())?;
    let gt_labels = node.publisher(topics::GT_LABELS, stream.clone())?;
    // Two latched /tf_static publishers, as on a robot: the ZED's tree and the calibration.
    let tf_publishers = output::tf_static(&scene, Time::now())
        .into_iter()
        .map(|tf| {
            let publisher = node.publisher(topics::TF_STATIC, qos::latched())?;
            publisher.send(tf)?;
            Ok(publisher)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut pacer = match &pace {
        Some((topic, timeout)) => Some(plantstereo_runtime::Pacer::connect(&node, topic, *timeout).await?),
        None => None,
    };
    tracing::info!(frames = frames.len(), rate, "publishing");
    let mut ticker = tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / rate));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut sent = 0u64;
    let publish_loop = async {
        while count.is_none_or(|n| sent < n) {
            ticker.tick().await;
            if let Some(pacer) = &mut pacer {
                pacer.arm();
            }
            let set = &frames[(sent % frames.len() as u64) as usize];
            let m = output::FrameMessages::new(&scene, set, Time::now());
            let result = (|| {
                left_info.send(m.left_info)?;
                right_info.send(m.right_info)?;
                left.send(m.left)?;
                right.send(m.right)?;
                if set.index % scene.config.frames.mech_every == 0 {
                    depth_info.send(m.mech_info)?;
                    depth.send(m.mech_depth)?;
                }
                gt_disparity.send(m.gt_disparity)?;
                gt_depth.send(m.gt_depth)?;
                gt_labels.send(m.gt_labels)
            })();
            if let Err(e) = result {
                tracing::warn!("a subscriber is not keeping up: {e}");
            }
            sent += 1;
            if let Some(pacer) = &mut pacer {
                pacer.wait().await;
            }
        }
    };
    tokio::select! {
        _ = publish_loop => {}
        _ = plantstereo_runtime::shutdown::signal() => {}
    }
    drop(tf_publishers);
    tracing::info!(sent, "stopped");
    Ok(())
}

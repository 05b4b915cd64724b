//! `sim`: the scene simulator — render frames to files, write a rosbag2 bag or a PlantStereo-layout
//! dataset, or publish live on the real driver topics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use plantstereo_sim::{output, render, Scene, SceneConfig};

#[derive(Parser)]
#[command(name = "sim", about = "Synthetic plant scenes with exact ground truth")]
struct Cli {
    /// Scene file (YAML); defaults are the PlantStereo rig with a spinach plant.
    #[arg(long, global = true)]
    scene: Option<PathBuf>,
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
    let (cli, _ros) = plantstereo_runtime::init::<Cli>("sim");
    let config = load(&cli.scene)?;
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
    }
    Ok(())
}

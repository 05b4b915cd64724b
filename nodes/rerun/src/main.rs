//! `rerun_node`: streams the robot's topics into Rerun — a running viewer (`--connect`), an `.rrd` file
//! (`--save`), a gRPC server for viewers on the network (`--serve`), or several — with the layout ready; `rerun_node inspect FILE.rrd` prints what a recording
//! holds as JSON. (Named so that it never shadows the `rerun` viewer CLI.)

mod node;
mod settings;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Rerun visualisation for plantstereo: a ROS 2 node, or a recording inspector. Every flag can also be
/// given as the node parameter of the same name (underscores); a flag wins.
#[derive(Parser, Debug)]
#[command(name = "rerun_node", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Stream to a running viewer (default when no other sink is given: the standard local viewer).
    #[arg(long, num_args = 0..=1, default_missing_value = DEFAULT_URL)]
    connect: Option<String>,
    /// Record: FILE.rrd, streamed to disk as it is logged; or a folder, of files named by their UTC
    /// start time that rotate with --max-file-mb / --max-file-s.
    #[arg(long)]
    save: Option<PathBuf>,
    /// End a --save FILE.rrd with rerun's chunk manifest (faster random access), which is held in memory
    /// until the file closes: for short recordings; without it memory stays flat however long the run.
    /// (Rotating files always end with one: it is bounded by the file's size.)
    #[arg(long)]
    save_footer: bool,
    /// --save DIR: close a file and begin the next at this size (MB).
    #[arg(long)]
    max_file_mb: Option<f64>,
    /// --save DIR: close a file and begin the next after this many seconds.
    #[arg(long)]
    max_file_s: Option<f64>,
    /// --save DIR: remove this run's oldest files while all of them together hold more (MB). Off unless set.
    #[arg(long)]
    max_total_mb: Option<f64>,
    /// Serve the stream over gRPC for viewers on the robot's network (`rerun --connect
    /// rerun+http://HOST:PORT/proxy`); late viewers get what was logged.
    #[arg(long)]
    serve: bool,
    /// Serve rerun's web viewer too (implies --serve), for a browser or tablet: http://HOST:WEB_PORT.
    #[arg(long)]
    serve_web: bool,
    /// Address --serve and --serve-web listen on: loopback unless set (e.g. 0.0.0.0 for every interface).
    #[arg(long)]
    bind: Option<String>,
    #[arg(long, default_value_t = 9876)]
    port: u16,
    #[arg(long)]
    web_port: Option<u16>,
    /// --serve: megabytes of history kept for viewers that connect late (the oldest goes first).
    #[arg(long, default_value_t = 256)]
    serve_history_mb: u64,
    /// Log the messages' exact images (RGB, float disparity and depth) and whole clouds, instead of JPEG
    /// colour, 16-bit PNG depth (mm) and disparity (1/16 px) and clouds thinned for viewing.
    #[arg(long)]
    exact: bool,
    /// JPEG quality of the colour image (1–100; default 90).
    #[arg(long)]
    jpeg_quality: Option<u8>,
    /// Clouds above this many points are evenly thinned to it (default 12 000; the plant and ground clouds to half as many each; with --exact, none).
    #[arg(long, alias = "point-budget")]
    view_points: Option<usize>,
    /// Log every Nth image of each image entity (ZED image, disparities, sources; default 1: all).
    #[arg(long)]
    image_every: Option<u32>,
    /// Log every Nth cloud of each cloud (default 1: all).
    #[arg(long)]
    cloud_every: Option<u32>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the entities of an .rrd (rows, points, scalars, image sizes) as JSON.
    Inspect { file: PathBuf },
}

/// The viewer's standard local gRPC address.
pub const DEFAULT_URL: &str = plantstereo_rerun::sinks::DEFAULT_URL;

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("rerun_node");
    match &cli.command {
        Some(Command::Inspect { file }) => {
            let summary = plantstereo_rerun::inspect::summarize(file)?;
            println!("{}", serde_json::to_string_pretty(&summary)?);
            Ok(())
        }
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros, &cli)),
    }
}

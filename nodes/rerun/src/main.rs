//! `rerun_node`: streams the robot's topics into Rerun — a running viewer (`--connect`), an `.rrd` file
//! (`--save`), a gRPC server for viewers on the network (`--serve`), or several — with the layout ready; `rerun_node inspect FILE.rrd` prints what a recording
//! holds as JSON. (Named so that it never shadows the `rerun` viewer CLI.)

mod node;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Rerun visualisation for plantstereo: a ROS 2 node, or a recording inspector.
#[derive(Parser, Debug)]
#[command(name = "rerun_node", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Stream to a running viewer (default when --save is not given: the standard local viewer).
    #[arg(long, num_args = 0..=1, default_missing_value = DEFAULT_URL)]
    connect: Option<String>,
    /// Write the recording to this .rrd file, streamed to disk as it is logged.
    #[arg(long)]
    save: Option<PathBuf>,
    /// End the --save file with rerun's chunk manifest (faster random access), which is held in memory
    /// until the file closes: for short recordings; without it memory stays flat however long the run.
    #[arg(long)]
    save_footer: bool,
    /// Serve the stream over gRPC for viewers on the robot's network (`rerun --connect
    /// rerun+http://HOST:PORT/proxy`, or the web viewer pointed at it); late viewers get what was logged.
    #[arg(long)]
    serve: bool,
    /// Address --serve listens on: loopback unless set (e.g. 0.0.0.0 for every interface).
    #[arg(long)]
    bind: Option<String>,
    #[arg(long, default_value_t = 9876)]
    port: u16,
    /// --serve: megabytes of history kept for viewers that connect late (the oldest goes first).
    #[arg(long, default_value_t = 256)]
    serve_history_mb: u64,
    /// Clouds above this many points are evenly thinned to it.
    #[arg(long, default_value_t = 300_000)]
    point_budget: usize,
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

//! `bag`: rosbag2 MCAP tools, modelled on `ros2 bag` (for now `info`).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use plantstereo_bag::BagReader;

#[derive(Parser)]
#[command(name = "bag", about = "rosbag2 MCAP bags: info")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Duration, start, message counts and types per topic, size.
    Info { dir: PathBuf },
}

fn main() -> anyhow::Result<()> {
    let (cli, _ros) = plantstereo_runtime::init::<Cli>("bag");
    match cli.command {
        Command::Info { dir } => {
            print!("{}", plantstereo_bag::info::describe(&BagReader::open(&dir)?)?);
            Ok(())
        }
    }
}

//! `launch FILE [name:=value …]`: runs a ROS 2 YAML launch file with no ROS install (nodes found in
//! their ament prefix through AMENT_PREFIX_PATH, else next to this executable; commands on PATH).

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use plantstereo_launch::supervise::{run, Outcome};

/// Run a ROS 2 YAML launch file.
#[derive(Parser, Debug)]
#[command(name = "launch", version)]
struct Cli {
    file: PathBuf,
    /// Launch arguments, name:=value.
    args: Vec<String>,
    /// Seconds processes get to stop after SIGINT before they are killed.
    #[arg(long, default_value_t = 10.0)]
    grace: f64,
    /// Print the command line of every process the file resolves to (shell-quoted), and exit.
    #[arg(long)]
    print: bool,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(
            std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none(),
        )
        .with_target(false)
        .init();
    let args = cli
        .args
        .iter()
        .map(|a| {
            a.split_once(":=")
                .map(|(n, v)| (n.to_string(), v.to_string()))
                .ok_or_else(|| anyhow::anyhow!("launch argument '{a}': expected name:=value"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let resolved = plantstereo_launch::resolve_all(&cli.file, &args)?;
    if cli.print {
        for s in &resolved.processes {
            println!("{}: {}", s.name, s.command_line());
        }
        return Ok(());
    }
    for message in &resolved.logs {
        tracing::info!("{message}");
    }
    let specs = resolved.processes;
    let outcome =
        tokio::runtime::Runtime::new()?.block_on(run(&specs, Duration::from_secs_f64(cli.grace)))?;
    match outcome {
        Outcome::Finished => Ok(()),
        Outcome::RequiredFailed { name, code } => {
            eprintln!(
                "launch: required process {name} failed ({})",
                code.map_or("killed".into(), |c| format!("exit code {c}"))
            );
            std::process::exit(1)
        }
    }
}

//! GwcNet benchmark: one full-size simulator pair (1046×606, padded to 608×1056) through an exported
//! model on tract and on ONNX Runtime (feature `ort`), each in a child process: seconds and peak memory.
//!
//! tools/gwcnet/make_benchmark_model && ORT_DYLIB_PATH=… cargo bench -p plantstereo_stereo --bench gwcnet

use std::process::Command;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use plantstereo_stereo::gwcnet::{GwcNet, Runtime};

#[derive(Parser)]
struct Args {
    /// Exported model (sidecar beside it), as tools/gwcnet/make_benchmark_model writes it.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/gwcnet/gwcnet-gc-256.onnx"))]
    model: std::path::PathBuf,
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Timed runs after one warm-up run.
    #[arg(long, default_value_t = 1)]
    runs: usize,
    /// Internal: measure this runtime in this process.
    #[arg(long, hide = true)]
    child: Option<String>,
    /// cargo bench passes this.
    #[arg(long, hide = true)]
    bench: bool,
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn child(args: &Args, runtime: &str) -> anyhow::Result<()> {
    let runtime = Runtime::parse(runtime, "cpu").map_err(anyhow::Error::msg)?;
    let frames = plantstereo_sim::render(
        &plantstereo_sim::Scene::build(
            &plantstereo_sim::SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop")
                .expect("preset"),
        ),
        0,
    );
    let loaded = Instant::now();
    let mut net = GwcNet::load(&args.model, runtime, args.threads)?;
    let load_s = loaded.elapsed().as_secs_f64();
    let offset = 0;
    let warm = Instant::now();
    net.compute(&frames.left, &frames.right, offset)?;
    let first_s = warm.elapsed().as_secs_f64();
    let mut times = Vec::new();
    for _ in 0..args.runs {
        let t = Instant::now();
        net.compute(&frames.left, &frames.right, offset)?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"runtime\": \"{}\", \"load_s\": {load_s:.2}, \"first_s\": {first_s:.2}, \"median_s\": {:.2}, \"peak_rss_mib\": {:.0}}}",
        runtime.name(),
        times[times.len() / 2],
        peak_rss_mib()
    );
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if let Some(runtime) = &args.child {
        return child(&args, runtime);
    }
    if !args.model.exists() {
        println!(
            "gwcnet bench: no model at {}; make it with tools/gwcnet/make_benchmark_model (needs PyTorch). Skipped.",
            args.model.display()
        );
        return Ok(());
    }
    let sidecar = plantstereo_stereo::gwcnet::Sidecar::load(&args.model.with_extension("json"))?;
    println!(
        "GwcNet {} maxdisp {} at 608×1056 (1046×606 padded), {} threads, {} timed run(s) after a warm-up",
        sidecar.model, sidecar.maxdisp, args.threads, args.runs
    );
    let mut rows = Vec::new();
    let runtimes: &[&str] = if cfg!(feature = "ort") {
        &["tract", "ort"]
    } else {
        &["tract"]
    };
    for runtime in runtimes {
        let out = Command::new(std::env::current_exe()?)
            .args(["--model", &args.model.display().to_string()])
            .args([
                "--threads",
                &args.threads.to_string(),
                "--runs",
                &args.runs.to_string(),
            ])
            .args(["--child", runtime])
            .output()
            .with_context(|| format!("cannot run the {runtime} measurement"))?;
        anyhow::ensure!(
            out.status.success(),
            "{runtime} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
        println!("{line}");
        let row: serde_json::Value = serde_json::from_str(&line)?;
        rows.push(row);
    }
    if let [tract, ort] = rows.as_slice() {
        println!(
            "tract / ort: time {:.2}×, peak memory {:.2}×",
            tract["median_s"].as_f64().unwrap_or(f64::NAN) / ort["median_s"].as_f64().unwrap_or(f64::NAN),
            tract["peak_rss_mib"].as_f64().unwrap_or(f64::NAN)
                / ort["peak_rss_mib"].as_f64().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

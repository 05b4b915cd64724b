//! `eval`: the online evaluation node (stereo vs registered disparity → `/plantstereo/eval/metrics`)
//! when run without a command; `eval dataset` scores matchers over a PlantStereo-layout dataset,
//! `eval sim` scores matchers on simulated scenes (exact visibility, labels and surfaces), `eval pair`
//! scores one estimate file, `eval record` builds a dataset from a bag.

mod node;
mod record_node;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use plantstereo_eval::dataset::{entries, Truth, SPLITS, SUBSETS};
use plantstereo_eval::metrics::{evaluate, Protocol};
use plantstereo_eval::record::DatasetWriter;
use plantstereo_eval::report;
use plantstereo_eval::run::{evaluate_entries, Method, WindowMode};
use plantstereo_eval::scene;
use plantstereo_stereo::Window;

/// Stereo evaluation with the PlantStereo metrics: a ROS 2 node, or offline commands.
#[derive(Parser, Debug)]
#[command(name = "eval", version)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Score matchers over a dataset in the PlantStereo layout and print the paper's tables.
    Dataset {
        root: PathBuf,
        /// sgm, bm, or a folder of float32 TIFFs (DIR/<subset>/<split>/NNNNNN.tiff); repeatable.
        #[arg(long = "method", required = true)]
        methods: Vec<String>,
        #[arg(long, value_delimiter = ',', default_values_t = SUBSETS.map(String::from))]
        subsets: Vec<String>,
        #[arg(long, value_delimiter = ',', default_values_t = SPLITS.map(String::from))]
        splits: Vec<String>,
        /// Ground truth: high-accuracy (disp_high_acc), integer (disp), or both (the paper's ablation).
        #[arg(long, value_delimiter = ',', default_value = "high-accuracy")]
        truth: Vec<Truth>,
        /// fixed (--min-disparity, --num-disparities) or auto (the ground truth's range ± 8 px).
        #[arg(long, default_value = "fixed", value_parser = ["fixed", "auto"])]
        window: String,
        #[arg(long, default_value_t = 0)]
        min_disparity: i32,
        #[arg(long, default_value_t = 256)]
        num_disparities: usize,
        /// D_max: ground truth counts where 0 < d* < D_max.
        #[arg(long, default_value_t = 256.0)]
        max_disparity: f64,
        #[arg(long, value_delimiter = ',', default_values_t = [1.0, 3.0, 5.0])]
        thresholds: Vec<f64>,
        /// Write estimates (OUT/<method>/<subset>/<split>/NNNNNN.tiff) and the tables (OUT/results.{md,csv,json}).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Table printed on stdout.
        #[arg(long, default_value = "markdown", value_parser = ["markdown", "csv", "json"])]
        format: String,
        /// Worker threads; 0 uses every core.
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Score matchers on simulated scenes with exact truth: the paper's counted metrics over the pixels
    /// both cameras see, over every surface pixel and over plant pixels, and the clouds' flying points,
    /// plant IoU, height and canopy-area error against the true surfaces.
    Sim {
        /// sgm (the node's defaults), dense, bm, or NAME=DIR (float32 TIFFs DIR/<preset>/<frame>.tiff
        /// made from the pairs --pairs-out writes); repeatable.
        #[arg(long = "method", required = true)]
        methods: Vec<String>,
        #[arg(long, value_delimiter = ',', default_value = "tomato,spinach,pepper,pumpkin")]
        presets: Vec<String>,
        /// What the ZED driver publishes: hd2k_native, hd2k_half (its default), hd1080_half or
        /// paper_crop (the scene file's `zed.publish`).
        #[arg(long, default_value = "hd2k_half", value_parser = ["hd2k_native", "hd2k_half", "hd1080_half", "paper_crop"])]
        zed: String,
        /// Frames per preset.
        #[arg(long, default_value_t = 5)]
        frames: u32,
        #[arg(long, default_value_t = 3)]
        seed: u64,
        /// fixed (--min-disparity, --num-disparities) or auto (the truth's range ± 8 px).
        #[arg(long, default_value = "auto", value_parser = ["fixed", "auto"])]
        window: String,
        /// What is matched and scored, as the nodes' `roi`: full (the whole frame, as outside matchers
        /// get it), auto (where the depth camera's pixels land: the nodes' default) or [x, y, w, h].
        #[arg(long, default_value = "full")]
        roi: String,
        #[arg(long, default_value_t = 72)]
        min_disparity: i32,
        #[arg(long, default_value_t = 64)]
        num_disparities: usize,
        /// Write the pairs as DIR/<preset>/<frame>_{left,right}.png and the window as <frame>_window.txt.
        #[arg(long)]
        pairs_out: Option<PathBuf>,
        /// Rows for each preset too.
        #[arg(long)]
        by_preset: bool,
        #[arg(long, default_value = "markdown", value_parser = ["markdown", "json"])]
        format: String,
        /// Worker threads; 0 uses every core.
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Score one estimate against one ground truth (float32 TIFFs) and print the metrics as JSON.
    Pair {
        estimate: PathBuf,
        truth: PathBuf,
        #[arg(long, default_value_t = 256.0)]
        max_disparity: f64,
        #[arg(long, value_delimiter = ',', default_values_t = [1.0, 3.0, 5.0])]
        thresholds: Vec<f64>,
    },
    /// Build a PlantStereo-layout dataset from a bag, or from the live topics when no bag is given (until
    /// Ctrl-C): ZED left/right + the registered disparity of the same frame.
    Record {
        #[arg(long)]
        bag: Option<PathBuf>,
        /// Dataset root; entries go to ROOT/<subset>/<split>/, numbered on from what is there.
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "spinach")]
        subset: String,
        /// Frames per split in each cycle: training, validation, testing.
        #[arg(long, value_delimiter = ',', default_values_t = [8, 1, 1])]
        ratios: Vec<u32>,
        /// Frames whose registered disparity covers less than this share of pixels are skipped (the
        /// depth camera sees about a fifth of a whole ZED frame).
        #[arg(long, default_value_t = 0.1)]
        min_density: f64,
        #[arg(long, default_value = ZedDriver::Zed5.topics().left_image)]
        left: String,
        #[arg(long, default_value = ZedDriver::Zed5.topics().right_image)]
        right: String,
        #[arg(long, default_value = ours::REGISTERED_DISPARITY)]
        disparity: String,
    },
}

use plantstereo_runtime::drivers::{ours, ZedDriver};

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("eval");
    match cli.command {
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros)),
        Some(Command::Dataset {
            root,
            methods,
            subsets,
            splits,
            truth,
            window,
            min_disparity,
            num_disparities,
            max_disparity,
            thresholds,
            out,
            format,
            threads,
        }) => {
            let methods = methods
                .iter()
                .map(|m| Method::parse(m))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let list = entries(&root, &subsets, &splits)?;
            let window = if window == "auto" {
                WindowMode::Auto { margin: 8.0 }
            } else {
                WindowMode::Fixed(Window {
                    min_disparity,
                    num_disparities,
                })
            };
            let protocol = Protocol {
                max_disparity,
                thresholds,
            };
            let bar = indicatif::ProgressBar::new((list.len() * methods.len()) as u64).with_style(
                indicatif::ProgressStyle::with_template("{msg:>24} [{bar:30}] {pos}/{len} images, ETA {eta}")
                    .expect("valid template"),
            );
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
            let rows = pool.install(|| {
                evaluate_entries(
                    &list,
                    &methods,
                    &truth,
                    window,
                    &protocol,
                    out.as_deref(),
                    |method, entry| {
                        bar.set_message(format!("{} {}/{}", method.name(), entry.subset, entry.split));
                        bar.inc(1);
                    },
                )
            })?;
            bar.finish_and_clear();
            let text = match format.as_str() {
                "csv" => report::csv(&rows),
                "json" => report::json(&rows),
                _ => report::markdown(&rows),
            };
            println!("{text}");
            if let Some(out) = out {
                for (ext, body) in [
                    ("md", report::markdown(&rows)),
                    ("csv", report::csv(&rows)),
                    ("json", report::json(&rows)),
                ] {
                    let path = out.join(format!("results.{ext}"));
                    std::fs::write(&path, body)
                        .with_context(|| format!("cannot write {}", path.display()))?;
                }
            }
            Ok(())
        }
        Some(Command::Sim {
            methods,
            presets,
            frames,
            seed,
            zed,
            window,
            roi,
            min_disparity,
            num_disparities,
            pairs_out,
            by_preset,
            format,
            threads,
        }) => {
            let methods = methods
                .iter()
                .map(|m| scene::SceneMethod::parse(m))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let presets = presets
                .iter()
                .map(|name| {
                    name.parse::<plantstereo_sim::PlantKind>()
                        .map_err(anyhow::Error::msg)
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            let zed: plantstereo_sim::ZedPublish =
                serde_yaml::from_str(&zed).map_err(|e| anyhow::anyhow!("--zed {zed}: {e}"))?;
            let roi: plantstereo_runtime::roi::Roi =
                serde_yaml::from_str(&roi).map_err(|e| anyhow::anyhow!("--roi {roi}: {e}"))?;
            let run = scene::SceneRun {
                frames,
                zed,
                seed,
                roi,
                window: (window == "fixed").then_some(Window {
                    min_disparity,
                    num_disparities,
                }),
                pairs_out,
                by_preset,
                presets,
            };
            let bar = indicatif::ProgressBar::new(run.presets.len() as u64 * frames as u64).with_style(
                indicatif::ProgressStyle::with_template("{msg:>10} [{bar:30}] {pos}/{len} pairs, ETA {eta}")
                    .expect("valid template"),
            );
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
            let rows = pool.install(|| {
                scene::run_scenes(&run, &methods, |preset, _| {
                    bar.set_message(preset.name());
                    bar.inc(1);
                })
            })?;
            bar.finish_and_clear();
            match format.as_str() {
                "json" => println!("{}", serde_json::to_string_pretty(&rows)?),
                _ => println!("{}", scene::markdown(&rows)),
            }
            Ok(())
        }
        Some(Command::Pair {
            estimate,
            truth,
            max_disparity,
            thresholds,
        }) => {
            let (ew, eh, est) = plantstereo_msgs::float_tiff::read(&estimate)?;
            let (tw, th, gt) = plantstereo_msgs::float_tiff::read(&truth)?;
            anyhow::ensure!(
                (ew, eh) == (tw, th),
                "estimate is {ew}×{eh} but the ground truth {tw}×{th}"
            );
            let m = evaluate(
                &est,
                &gt,
                &Protocol {
                    max_disparity,
                    thresholds,
                },
            )?
            .metrics();
            println!("{}", serde_json::to_string(&m)?);
            Ok(())
        }
        Some(Command::Record {
            bag,
            out,
            subset,
            ratios,
            min_density,
            left,
            right,
            disparity,
        }) => {
            let ratios: [u32; 3] = ratios.try_into().map_err(|r: Vec<u32>| {
                anyhow::anyhow!(
                    "--ratios: expected three numbers (training,validation,testing), got {}",
                    r.len()
                )
            })?;
            let mut writer = DatasetWriter::new(&out, &subset, ratios, min_density)?;
            let first = writer.next_number();
            let frames = match bag {
                Some(bag) => {
                    let frames = plantstereo_eval::record::frames_from_bag(&bag, &left, &right, &disparity)?;
                    for frame in &frames {
                        writer.add(&frame.left, &frame.right, &frame.disparity)?;
                    }
                    frames.len() as u64
                }
                None => tokio::runtime::Runtime::new()?.block_on(record_node::record_live(
                    ros,
                    &mut writer,
                    [&left, &right, &disparity],
                ))?,
            };
            println!(
                "{{\"frames\": {}, \"written\": {}, \"skipped\": {}, \"first_number\": {first}, \"next_number\": {}}}",
                frames,
                writer.written,
                writer.skipped,
                writer.next_number()
            );
            Ok(())
        }
    }
}

//! `register`: the registration node (Mech-Mind depth → disparity on ZED-left), and its calibration
//! tools: `register calib` (board poses → calibration file), `register report` (reprojection errors)
//! and `register refine --bag` (the online refinement over a recording → calibration file).

mod node;
mod refine_bag;

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use plantstereo_register::calib::{self, BoardPose, CalibrationFile, Correspondence};
use serde::Deserialize;

#[derive(Parser)]
#[command(
    name = "register",
    about = "Registers Mech-Mind depth onto the ZED-left image as disparity"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Turn board poses of both cameras (YAML list of {zed: {r, t}, mech: {r, t}}) into a calibration file.
    Calib {
        poses: PathBuf,
        #[arg(short, long)]
        out: PathBuf,
    },
    /// Print per-point and mean reprojection errors of correspondences through a calibration.
    Report {
        points: PathBuf,
        #[arg(long)]
        calibration: PathBuf,
        /// Depth camera K, row-major.
        #[arg(long, value_delimiter = ',', required = true)]
        k_depth: Vec<f64>,
        /// ZED-left K (rectified), row-major.
        #[arg(long, value_delimiter = ',', required = true)]
        k_zed: Vec<f64>,
    },
    /// Refine the depth camera → ZED-left transform on a recording, as `refine: true` does online, and
    /// write it as a calibration file; prints the measured error of each depth frame.
    Refine {
        /// The rosbag2 (MCAP) recording: ZED images and camera_infos, depth images and camera_info.
        #[arg(long)]
        bag: PathBuf,
        /// Start from this calibration file (default: the recording's /tf_static).
        #[arg(long)]
        calibration: Option<PathBuf>,
        /// Driver releases whose topic names the recording has (zed5|zed4, mecheye2.3|mecheye2.0).
        #[arg(long, default_value = "zed5,mecheye2.3")]
        drivers: plantstereo_runtime::Drivers,
        /// A depth image and ZED images closer than this (s) are one frame.
        #[arg(long, default_value_t = 0.02)]
        slop: f64,
        #[arg(short, long)]
        out: PathBuf,
    },
}

#[derive(Deserialize)]
struct PosePair {
    zed: PoseText,
    mech: PoseText,
}

/// A board pose as calibration tools print it: rotation (Rodrigues vector, 3 values, or matrix, 9) and
/// translation (metres).
#[derive(Deserialize)]
struct PoseText {
    r: Vec<f64>,
    t: [f64; 3],
}

impl PoseText {
    fn pose(&self) -> anyhow::Result<BoardPose> {
        let rotation = match self.r.len() {
            3 => Rotation3::from_scaled_axis(Vector3::new(self.r[0], self.r[1], self.r[2])),
            9 => Rotation3::from_matrix(&Matrix3::from_row_slice(&self.r)),
            n => anyhow::bail!("pose rotation has {n} values: expected 3 (Rodrigues) or 9 (matrix)"),
        };
        Ok(BoardPose {
            rotation,
            translation: Vector3::from(self.t),
        })
    }
}

fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("register");
    match cli.command {
        Some(Command::Calib { poses, out }) => {
            let text = std::fs::read_to_string(&poses)
                .with_context(|| format!("cannot read {}", poses.display()))?;
            let pairs: Vec<PosePair> = serde_yaml::from_str(&text).with_context(|| {
                format!(
                    "{}: expected a list of {{zed: {{r, t}}, mech: {{r, t}}}}",
                    poses.display()
                )
            })?;
            let transforms = pairs
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    Ok(calib::mech_to_zed(
                        &p.zed.pose().with_context(|| format!("pair {i}: zed"))?,
                        &p.mech.pose().with_context(|| format!("pair {i}: mech"))?,
                    ))
                })
                .collect::<anyhow::Result<Vec<Isometry3<f64>>>>()?;
            let (mean, spread) = calib::average(&transforms).context("no pose pairs in the file")?;
            std::fs::write(
                &out,
                CalibrationFile::from_transform(&mean, Some(spread)).to_yaml(),
            )?;
            println!(
                "{} calibrations averaged: rotation spread {:.3}° RMS ({:.3}° max), translation {:.2} mm RMS ({:.2} mm max) → {}",
                spread.count,
                spread.rotation_rms_deg,
                spread.rotation_max_deg,
                spread.translation_rms_mm,
                spread.translation_max_mm,
                out.display()
            );
            Ok(())
        }
        Some(Command::Report {
            points,
            calibration,
            k_depth,
            k_zed,
        }) => {
            anyhow::ensure!(
                k_depth.len() == 9 && k_zed.len() == 9,
                "--k-depth and --k-zed need 9 comma-separated values (row-major 3×3)"
            );
            let calib = node::load_calibration(&calibration)?;
            let text = std::fs::read_to_string(&points)
                .with_context(|| format!("cannot read {}", points.display()))?;
            let points: Vec<Correspondence> = serde_yaml::from_str(&text).with_context(|| {
                format!(
                    "{}: expected a list of {{depth_px, depth_m, zed_px}}",
                    points.display()
                )
            })?;
            let errors = calib::reprojection_errors(
                &points,
                &Matrix3::from_row_slice(&k_depth),
                &Matrix3::from_row_slice(&k_zed),
                &calib.transform(),
            );
            for (i, (p, e)) in points.iter().zip(&errors).enumerate() {
                println!(
                    "{i:>4}  depth px ({:.1}, {:.1}) at {:.4} m → error {e:.3} px",
                    p.depth_px[0], p.depth_px[1], p.depth_m
                );
            }
            println!(
                "mean reprojection error {:.3} px over {} points",
                errors.iter().sum::<f64>() / errors.len().max(1) as f64,
                errors.len()
            );
            Ok(())
        }
        Some(Command::Refine {
            bag,
            calibration,
            drivers,
            slop,
            out,
        }) => {
            let start_file = calibration.as_deref().map(node::load_calibration).transpose()?;
            let bar = indicatif::ProgressBar::new_spinner();
            let refined = refine_bag::refine_bag(&bag, start_file.as_ref(), drivers, slop, |f| {
                let error = f.error_px.map_or("—".to_string(), |e| format!("{e:.2} px"));
                let line = format!("{:>20} ns  measured {error:>9}  {}", f.stamp_ns, f.status);
                if bar.is_hidden() {
                    println!("{line}");
                } else {
                    bar.println(line);
                    bar.tick();
                }
            })?;
            bar.finish_and_clear();
            let measured: Vec<f64> = refined.frames.iter().filter_map(|f| f.error_px).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let n = measured.len().min(3);
            anyhow::ensure!(
                n > 0,
                "no frame of {} gave an estimate: see the statuses above",
                bag.display()
            );
            let file = CalibrationFile {
                depth_camera: start_file.and_then(|f| f.depth_camera),
                ..CalibrationFile::from_transform(&refined.transform, None)
            };
            std::fs::write(&out, file.to_yaml())
                .with_context(|| format!("cannot write {}", out.display()))?;
            let change = refined.transform * refined.start.inverse();
            println!(
                "measured registration error: {:.2} px over the first {n} frames, {:.2} px over the last {n} ({} frames with an estimate of {}); transform moved by {:.3}° and {:.2} mm → {}",
                mean(&measured[..n]),
                mean(&measured[measured.len() - n..]),
                measured.len(),
                refined.frames.len(),
                change.rotation.angle().to_degrees(),
                change.translation.vector.norm() * 1e3,
                out.display()
            );
            Ok(())
        }
        None => tokio::runtime::Runtime::new()?.block_on(node::run(ros)),
    }
}

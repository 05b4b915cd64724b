//! `register`: the registration node (Mech-Mind depth → disparity on ZED-left), and its calibration
//! tools: `register calib` (board poses → calibration file), `register report` (reprojection errors of
//! correspondences, or of a chessboard's corners found in both cameras' images: the paper's test) and
//! `register refine --bag` (the online refinement over a recording → calibration file).

mod node;
mod refine_bag;

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use plantstereo_register::calib::{self, BoardPose, CalibrationFile, Correspondence};
use plantstereo_register::chessboard::{self, Pattern};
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
    /// Print per-point and mean reprojection errors of correspondences through a calibration; with
    /// `--board`, of a chessboard's inner corners found in the depth camera's 2D image and in ZED-left
    /// (the paper's registration test, Sec. IV-C).
    Report {
        /// Correspondences (YAML list of {depth_px, depth_m, zed_px}).
        #[arg(required_unless_present = "board", conflicts_with = "board")]
        points: Option<PathBuf>,
        /// Inner corners of the board, ROWSxCOLS (the paper's: 8x11).
        #[arg(long, requires_all = ["depth_image", "depth_map", "zed_image"])]
        board: Option<Pattern>,
        /// The depth camera's 2D image of the board, in the depth map's pixels (png).
        #[arg(long, requires = "board")]
        depth_image: Option<PathBuf>,
        /// The depth map of the same capture (float32 tiff, mm or m: told from the values).
        #[arg(long, requires = "board")]
        depth_map: Option<PathBuf>,
        /// The rectified ZED-left image of the board (png).
        #[arg(long, requires = "board")]
        zed_image: Option<PathBuf>,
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
        /// The depth camera's 2D image closer than this (s) to a depth image is its own (the interface
        /// stamps each image when it publishes it).
        #[arg(long, default_value_t = 0.2)]
        texture_slop: f64,
        #[arg(short, long)]
        out: PathBuf,
    },
}

/// The `static_transform_publisher` line that puts `mech_to_zed_left` on `/tf_static`: parent the
/// ZED-left optical frame, child the depth image's frame (the current releases' names; tf's
/// parent → child transform is x_parent = R·x_child + t, which is the calibration's direction).
fn tf_static_command(mech_to_zed_left: &Isometry3<f64>) -> String {
    let t = mech_to_zed_left.translation.vector;
    let q = mech_to_zed_left.rotation.coords;
    let (zed_left, _) = plantstereo_runtime::drivers::ZedDriver::Zed5.optical_frames();
    let depth = plantstereo_runtime::drivers::DepthDriver::MechEye2_3.depth_frame();
    format!(
        "on /tf_static: ros2 run tf2_ros static_transform_publisher --x {:.6} --y {:.6} --z {:.6} \
         --qx {:.8} --qy {:.8} --qz {:.8} --qw {:.8} --frame-id {zed_left} --child-frame-id {depth}",
        t.x, t.y, t.z, q.x, q.y, q.z, q.w
    )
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

/// The paper's corner correspondences from image files: the board found in the depth camera's 2D image
/// and in ZED-left, each corner's depth from the depth map.
fn board_points(
    pattern: Pattern,
    depth_image: &std::path::Path,
    depth_map: &std::path::Path,
    zed_image: &std::path::Path,
) -> anyhow::Result<Vec<Correspondence>> {
    let corners = |path: &std::path::Path| -> anyhow::Result<Vec<[f64; 2]>> {
        let grey = image::open(path)
            .with_context(|| format!("cannot read image {}", path.display()))?
            .to_luma32f();
        let size = grey.dimensions();
        let grey = chessboard::Grey {
            width: size.0 as usize,
            height: size.1 as usize,
            data: grey.as_raw(),
        };
        chessboard::detect(grey, pattern).with_context(|| format!("{}", path.display()))
    };
    let (depth_corners, zed_corners) = (corners(depth_image)?, corners(zed_image)?);
    let depth_size = image::image_dimensions(depth_image)
        .with_context(|| format!("cannot read image {}", depth_image.display()))?;
    let (width, height, data) = plantstereo_msgs::float_tiff::read(depth_map)
        .with_context(|| format!("cannot read depth map {}", depth_map.display()))?;
    anyhow::ensure!(
        (width as u32, height as u32) == depth_size,
        "depth map {} is {width}×{height}, its 2D image {} {}×{}: the corners are looked up in the depth map's pixels",
        depth_map.display(),
        depth_image.display(),
        depth_size.0,
        depth_size.1
    );
    let image = plantstereo_msgs::image_view::from_f32(
        Default::default(),
        &plantstereo_msgs::image_view::FloatImage::from_raw(width as u32, height as u32, data).with_context(
            || {
                format!(
                    "depth map {}: {width}×{height} with a wrong number of values",
                    depth_map.display()
                )
            },
        )?,
    );
    let depth =
        plantstereo_register::depth_in_metres(&image, plantstereo_register::DepthUnit::Auto, 0.05, 20.0)
            .with_context(|| format!("depth map {}", depth_map.display()))?;
    Ok(calib::board_correspondences(
        &depth_corners,
        &depth,
        &zed_corners,
    )?)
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
            println!("{}", tf_static_command(&mean));
            Ok(())
        }
        Some(Command::Report {
            points,
            board,
            depth_image,
            depth_map,
            zed_image,
            calibration,
            k_depth,
            k_zed,
        }) => {
            anyhow::ensure!(
                k_depth.len() == 9 && k_zed.len() == 9,
                "--k-depth and --k-zed need 9 comma-separated values (row-major 3×3)"
            );
            let calib = CalibrationFile::load(&calibration)?;
            let (points, what) = match (points, board) {
                (_, Some(pattern)) => {
                    let required = |p: Option<PathBuf>| p.expect("clap requires it with --board");
                    let points = board_points(
                        pattern,
                        &required(depth_image),
                        &required(depth_map),
                        &required(zed_image),
                    )?;
                    (points, format!("{pattern} board corners"))
                }
                (Some(points), None) => {
                    let text = std::fs::read_to_string(&points)
                        .with_context(|| format!("cannot read {}", points.display()))?;
                    let points: Vec<Correspondence> = serde_yaml::from_str(&text).with_context(|| {
                        format!(
                            "{}: expected a list of {{depth_px, depth_m, zed_px}}",
                            points.display()
                        )
                    })?;
                    (points, "points".to_string())
                }
                (None, None) => unreachable!("clap requires points or --board"),
            };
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
                "mean reprojection error {:.3} px over {} {what}",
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
            texture_slop,
            out,
        }) => {
            let start_file = calibration.as_deref().map(CalibrationFile::load).transpose()?;
            let bar = indicatif::ProgressBar::new_spinner();
            let refined =
                refine_bag::refine_bag(&bag, start_file.as_ref(), drivers, slop, texture_slop, |f| {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tf_line_publishes_the_calibration_from_zed_left_to_the_depth_frame() {
        // Depth camera 3 cm right of ZED-left, turned 90° about z.
        let iso = Isometry3::new(
            Vector3::new(0.03, 0.0, -0.01),
            Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let line = tf_static_command(&iso);
        assert!(line.starts_with("on /tf_static: ros2 run tf2_ros static_transform_publisher --x 0.030000 --y 0.000000 --z -0.010000 --qx"), "{line}");
        assert!(line.contains("--qz 0.70710678 --qw 0.70710678"), "{line}");
        assert!(
            line.ends_with(
                "--frame-id zed_left_camera_frame_optical --child-frame-id mechmind_camera/depth_map"
            ),
            "{line}"
        );
        assert!(!line.contains('\n'), "one line");
    }
}

//! `register`: the registration node (Mech-Mind depth → disparity on ZED-left), and its calibration
//! tools: `register calib` (board poses → calibration file) and `register report` (reprojection errors).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use futures::StreamExt;
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::tf2_msgs::TFMessage;
use plantstereo_register::calib::{self, BoardPose, CalibrationFile, Correspondence};
use plantstereo_register::messages::{registration_from_infos, to_messages};
use plantstereo_register::{depth_in_metres, DepthUnit, Mode};
use plantstereo_runtime::{qos, Publish, RosNode, Throttle};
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
}

/// Node parameters (`-p name:=value` or `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    mode: Mode,
    /// Unit of 32FC1 depth: mm (Mech-Eye driver) or m.
    depth_unit: DepthUnit,
    min_depth: f64,
    max_depth: f64,
    /// Relative depth jump above which mesh triangles are not drawn.
    max_jump: f64,
    /// Calibration file with the Mech-Mind → ZED-left transform; empty: take it from /tf_static.
    calibration_file: String,
    /// Value of unregistered disparity pixels (below min_disparity, as the message defines).
    invalid_value: f64,
    /// Warn when the ZED publishes but no depth image came for this long (s).
    depth_timeout: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            mode: Mode::Mesh,
            depth_unit: DepthUnit::Mm,
            min_depth: 0.3,
            max_depth: 1.5,
            max_jump: 0.03,
            calibration_file: String::new(),
            invalid_value: -1.0,
            depth_timeout: 3.0,
        }
    }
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
            let calib = load_calibration(&calibration)?;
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
        None => tokio::runtime::Runtime::new()?.block_on(run(ros)),
    }
}

fn load_calibration(path: &std::path::Path) -> anyhow::Result<CalibrationFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read calibration file {}", path.display()))?;
    Ok(CalibrationFile::parse(&text, &path.display().to_string())?)
}

/// The Mech-Mind → ZED-left transform in a /tf_static message, either direction.
fn transform_from_tf(tf: &TFMessage, zed_frame: &str, depth_frame: &str) -> Option<Isometry3<f64>> {
    tf.transforms.iter().find_map(|t| {
        let iso = t.transform.to_isometry();
        if t.header.frame_id == zed_frame && t.child_frame_id == depth_frame {
            Some(iso)
        } else if t.header.frame_id == depth_frame && t.child_frame_id == zed_frame {
            Some(iso.inverse())
        } else {
            None
        }
    })
}

async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("register", &ros)?;
    let params: Params = node.params.deserialize()?;
    anyhow::ensure!(
        params.min_depth > 0.0 && params.min_depth < params.max_depth,
        "parameter min_depth/max_depth: need 0 < min_depth < max_depth, got {} / {}",
        params.min_depth,
        params.max_depth
    );
    let calibration = match params.calibration_file.as_str() {
        "" => None,
        path => Some(load_calibration(std::path::Path::new(path))?),
    };
    let fixed_transform = calibration.as_ref().map(CalibrationFile::transform);
    // Intrinsics in the calibration file take precedence over the depth camera_info's.
    let fixed_intrinsics = calibration.and_then(|c| c.depth_camera);
    // camera_info may be latched or not: one best-effort volatile reader matches every publisher, one
    // transient-local reader also gets a latched sample published before we started.
    let info_subs = [
        ("/mechmind/camera_info", 0usize),
        ("/zed/zed_node/left/camera_info", 1),
        ("/zed/zed_node/right/camera_info", 2),
    ]
    .iter()
    .map(|(topic, slot)| {
        Ok(node
            .subscribe_streamed_or_latched::<CameraInfo>(topic)?
            .map(|s| (s, *slot)))
    })
    .collect::<anyhow::Result<Vec<_>>>()?
    .into_iter()
    .flatten()
    .collect::<Vec<_>>();
    let tf_sub = node.subscribe::<TFMessage>("/tf_static", qos::latched())?;
    let disparity_pub = node.publisher("/plantstereo/registered/disparity", qos::reliable(5))?;
    let depth_pub = node.publisher("/plantstereo/registered/depth", qos::reliable(5))?;
    let info_pub = node.publisher("/plantstereo/registered/camera_info", qos::reliable(5))?;

    // Depth images are ~9 MB: subscribe reliably when the driver publishes reliably (a best-effort
    // reader loses the whole image to one lost fragment); keep a few, so a busy moment drops none.
    let depth_sub = node
        .subscribe_matching::<Image>("/mechmind/depth_image", 4)
        .await?;
    let mut infos: [Option<CameraInfo>; 3] = [None, None, None];
    let mut tf_transform: Option<TFMessage> = None;
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut depth_stream = Box::pin(depth_sub.async_stream());
    let mut info_stream = futures::stream::select_all(
        info_subs
            .iter()
            .map(|(s, slot)| s.async_stream().map(move |m| (*slot, m)).boxed()),
    );
    let mut tf_stream = Box::pin(tf_sub.async_stream());
    let shutdown = plantstereo_runtime::shutdown::signal();
    tokio::pin!(shutdown);

    let mut published = 0u64;
    // The depth camera can stop while the ZED goes on: say so (the stereo chain keeps working).
    let (mut last_depth, mut last_zed) = (std::time::Instant::now(), None::<std::time::Instant>);
    let mut watchdog = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = watchdog.tick() => {
                let zed_running = last_zed.is_some_and(|t| t.elapsed() < Duration::from_secs(2));
                let quiet = last_depth.elapsed().as_secs_f64();
                if zed_running && quiet > params.depth_timeout {
                    throttle.warn("no depth", format!("no Mech-Mind depth on /mechmind/depth_image for {quiet:.0} s while the ZED publishes: no registered disparity until it returns"));
                }
            },
            Some((slot, msg)) = info_stream.next() => match msg {
                Ok((info, _)) => {
                    if slot == 1 {
                        last_zed = Some(std::time::Instant::now());
                    }
                    infos[slot] = Some(info)
                }
                Err(e) => throttle.warn("bad camera_info", format!("dropped a camera_info that does not decode: {e:?}")),
            },
            Some(msg) = tf_stream.next() => if let Ok((tf, _)) = msg { tf_transform = Some(tf) },
            Some(msg) = depth_stream.next() => {
                last_depth = std::time::Instant::now();
                let depth = match msg {
                    Ok((depth, _)) => depth,
                    Err(e) => { throttle.warn("bad depth", format!("dropped a depth image that does not decode: {e:?}")); continue; }
                };
                let [Some(depth_info), Some(left), Some(right)] = &infos else {
                    let missing: Vec<&str> = ["/mechmind/camera_info", "ZED left camera_info", "ZED right camera_info"].iter().zip(&infos).filter(|(_, i)| i.is_none()).map(|(n, _)| *n).collect();
                    throttle.warn("missing info", format!("depth image received but no {} yet: not publishing", missing.join(", ")));
                    continue;
                };
                let Some(mech_to_zed) = fixed_transform.or_else(|| tf_transform.as_ref().and_then(|tf| transform_from_tf(tf, &left.header.frame_id, &depth_info.header.frame_id))) else {
                    throttle.warn("missing tf", format!("no Mech-Mind → ZED-left transform: set calibration_file or publish /tf_static {} → {}", left.header.frame_id, depth_info.header.frame_id));
                    continue;
                };
                let depth_info = match &fixed_intrinsics {
                    Some(i) => &CameraInfo { width: i.width, height: i.height, k: i.k, p: [0.0; 12], ..depth_info.clone() },
                    None => depth_info,
                };
                let reg = match registration_from_infos(depth_info, left, right, mech_to_zed, params.max_jump) {
                    Ok(reg) => reg,
                    Err(e) => { throttle.warn("bad info", format!("camera_info unusable: {e}")); continue; }
                };
                let result = depth_in_metres(&depth, params.depth_unit, params.min_depth as f32, params.max_depth as f32)
                    .and_then(|d| reg.register(&d, params.mode));
                let out = match result {
                    Ok(out) => out,
                    Err(e) => { throttle.warn("bad depth", format!("depth image rejected: {e}")); continue; }
                };
                let header = Header::new(depth.header.stamp, left.header.frame_id.clone());
                let m = to_messages(&reg, &out, header, left, (params.min_depth, params.max_depth), params.invalid_value as f32);
                for result in [disparity_pub.send(m.disparity), depth_pub.send(m.depth), info_pub.send(m.camera_info)] {
                    if let Err(e) = result {
                        throttle.warn("publish", e);
                    }
                }
                published += 1;
                if published == 1 {
                    tracing::info!(density = out.density(), "first registered frame published");
                }
            }
        }
    }
    tracing::info!(published, "stopped");
    Ok(())
}

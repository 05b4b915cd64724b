//! Logging at the camera's rate: 1046×606 rgb images and 300 k-point clouds at 15 Hz into an .rrd for
//! 4 s, paced like the robot (a frame that is not logged before the next arrives counts as dropped, as
//! the node drops it). Prints CPU % of one core, per-frame logging time and drops.
//! Run: `cargo bench -p plantstereo_rerun`.

use std::time::{Duration, Instant};

use plantstereo_msgs::image_view::from_rgb8;
use plantstereo_msgs::sensor_msgs::PointCloud2;
use plantstereo_msgs::std_msgs::Header;
use plantstereo_rerun::scene::CloudKind;
use plantstereo_rerun::{Scene, SceneOptions};

/// CPU seconds this process has used (user + system), from /proc.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("Linux /proc");
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap().split_whitespace().collect();
    // After the command name: state is field 3, utime 14 and stime 15 (1-based over the whole line).
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / 100.0
}

/// A 300 k-point surface, encoded as the cloud node publishes it.
fn cloud(n: usize, frame: usize) -> PointCloud2 {
    let xyz: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let (u, v) = ((i % 700) as f32, (i / 700) as f32);
            [
                u * 0.0005 - 0.17,
                v * 0.0005 - 0.1,
                0.5 + 0.02 * (u * 0.05 + frame as f32 * 0.1).sin(),
            ]
        })
        .collect();
    let c = plantstereo_cloud::Cloud {
        width: n,
        height: 1,
        rgb: vec![[48, 160, 64]; n],
        pixel: (0..n as u32).collect(),
        xyz,
    };
    plantstereo_cloud::encode::point_cloud2(&c, |_| true, false, Header::default())
}

fn main() {
    let path = std::env::temp_dir().join(format!("plantstereo-rerun-bench-{}.rrd", std::process::id()));
    let rec = rerun::RecordingStreamBuilder::new("plantstereo-bench")
        .save(&path)
        .unwrap();
    let mut scene = Scene::new(rec.clone(), SceneOptions::default()).unwrap();
    let rgb = image::RgbImage::from_fn(1046, 606, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    });
    let image = from_rgb8(Header::default(), &rgb);
    let clouds: Vec<PointCloud2> = (0..4).map(|f| cloud(300_000, f)).collect();
    let period = Duration::from_secs_f64(1.0 / 15.0);
    let frames = 60;
    let (start, cpu0) = (Instant::now(), cpu_seconds());
    let (mut dropped, mut busy) = (0usize, Duration::ZERO);
    let mut next = start;
    for f in 0..frames {
        let began = Instant::now();
        if began > next + period {
            // Logging overran a whole period: the node would have replaced this frame by a newer one.
            dropped += 1;
            next += period;
            continue;
        }
        scene.left_image(&image).unwrap();
        scene.cloud(CloudKind::All, &clouds[f % clouds.len()]).unwrap();
        busy += began.elapsed();
        next += period;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    rec.flush_blocking().unwrap();
    let (wall, cpu) = (start.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    println!(
        "15 Hz, 1046×606 rgb + 300 k points, {frames} frames: CPU {:.0} % of one core, logging {:.1} ms/frame on the caller, dropped {dropped}, {:.0} MB written",
        100.0 * cpu / wall,
        busy.as_secs_f64() * 1e3 / (frames - dropped) as f64,
        size as f64 / 1e6
    );
    std::fs::remove_file(path).ok();
}

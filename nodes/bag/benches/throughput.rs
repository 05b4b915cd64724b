//! Bag throughput: write and read 1046×606 rgb8 image bags (none / zstd), and play → record over DDS on
//! loopback as fast as it goes. Prints MB/s and CPU % of one core. Run: `cargo bench -p plantstereo_bag`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use plantstereo_bag::{play, record, BagReader, BagWriter, Compression, WriterOptions};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::sensor_msgs::Image;
use plantstereo_msgs::std_msgs::Header;
use plantstereo_runtime::{qos, RosArgs, RosNode};

const FRAMES: u32 = 150;
const TOPIC: &str = "/zed/zed_node/left/image_rect_color";

/// CPU seconds (user + system) this process has used.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks: f64 = fields
        .get(11..13)
        .map(|f| f.iter().filter_map(|v| v.parse::<f64>().ok()).sum())
        .unwrap_or(0.0);
    ticks / 100.0
}

fn measure<T>(what: &str, bytes: u64, f: impl FnOnce() -> T) -> T {
    let (wall, cpu) = (Instant::now(), cpu_seconds());
    let out = f();
    let (wall, cpu) = (wall.elapsed().as_secs_f64(), cpu_seconds() - cpu);
    println!(
        "{what:<44} {:>8.1} MB/s  CPU {:>5.0} % of one core",
        bytes as f64 / 1e6 / wall,
        100.0 * cpu / wall
    );
    out
}

fn image(i: u32) -> Image {
    let (w, h) = (1046u32, 606u32);
    Image {
        header: Header::new(
            Time::from_nanos(1_700_000_000_000_000_000 + i as i64 * 66_666_667),
            "zed_left",
        ),
        height: h,
        width: w,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: w * 3,
        // Camera-like content: gradients plus 6 bits of sensor-like noise, so zstd sees realistic entropy.
        data: (0..w * h * 3)
            .map(|p| {
                let noise = (p ^ i.wrapping_mul(0x9E37)).wrapping_mul(2654435761) >> 26;
                ((p % (w * 3)) / 5 + (p / (w * 3)) / 3 + noise) as u8
            })
            .collect(),
    }
}

fn main() -> anyhow::Result<()> {
    let root = std::env::temp_dir().join(format!("plantstereo-bag-bench-{}", std::process::id()));
    std::fs::create_dir_all(&root)?;
    let frames: Vec<Image> = (0..FRAMES).map(image).collect();
    let bytes = frames.iter().map(|f| f.data.len() as u64).sum::<u64>();
    println!("{FRAMES} frames of 1046×606 rgb8 ({:.0} MB)", bytes as f64 / 1e6);
    for (name, compression) in [("none", Compression::None), ("zstd", Compression::Zstd)] {
        let dir: PathBuf = root.join(name);
        measure(&format!("write ({name})"), bytes, || -> anyhow::Result<()> {
            let mut bag = BagWriter::create(
                &dir,
                &WriterOptions {
                    compression,
                    ..Default::default()
                },
            )?;
            for (i, f) in frames.iter().enumerate() {
                bag.write(TOPIC, 1_700_000_000_000_000_000 + i as u64 * 66_666_667, f)?;
            }
            bag.finish()?;
            Ok(())
        })?;
        let size: u64 = std::fs::read_dir(&dir)?
            .filter_map(|e| e.ok()?.metadata().ok())
            .map(|m| m.len())
            .sum();
        println!(
            "{:<44} {:>8.1} % of raw",
            format!("  file size ({name})"),
            100.0 * size as f64 / bytes as f64
        );
        measure(&format!("read ({name})"), bytes, || {
            BagReader::open(&dir)?.visit(|_, _| Ok(true))
        })?;
    }

    // play → record over DDS on loopback, both in this process, as fast as the transport allows.
    std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    std::env::set_var("ROS_DOMAIN_ID", "99");
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let player = RosNode::new("bench_player", &RosArgs::default())?;
        let recorder = RosNode::new("bench_recorder", &RosArgs::default())?;
        let out = root.join("recorded");
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let options = record::RecordOptions {
            dir: out.clone(),
            topics: vec![TOPIC.into()],
            all: false,
            writer: WriterOptions::default(),
            qos: Some(qos::reliable(100)),
            queue: 64,
        };
        let rec = async {
            record::record(&recorder, &options, async {
                let _ = stop_rx.await;
            })
            .await
        };
        let play_options = play::PlayOptions {
            dir: root.join("none"),
            rate: 5.0, // 75 Hz: well past the 15 Hz cameras
            looped: false,
            topics: vec![],
            remaps: vec![],
            start_offset: 0.0,
            clock_hz: None,
            qos_override: None,
            delay: Duration::from_secs(2),
            pace: None,
        };
        let playing = async {
            let (wall, cpu) = (Instant::now(), cpu_seconds());
            let n = play::play(&player, &play_options).await?;
            tokio::time::sleep(Duration::from_millis(500)).await;
            let _ = stop_tx.send(());
            Ok::<_, anyhow::Error>((n, wall.elapsed().as_secs_f64() - 2.0, cpu_seconds() - cpu))
        };
        let (recorded, played) = tokio::join!(rec, playing);
        let ((info, dropped), (n, wall, cpu)) = (recorded?, played?);
        println!(
            "{:<44} {:>8.1} MB/s  CPU {:>5.0} % of one core (player + recorder)",
            "play x5 → record over DDS",
            bytes as f64 / 1e6 / wall,
            100.0 * cpu / wall
        );
        println!("  played {n}, recorded {}, dropped {dropped}", info.message_count);
        Ok::<_, anyhow::Error>(())
    })?;
    std::fs::remove_dir_all(&root)?;
    Ok(())
}

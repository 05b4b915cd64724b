//! Producing many frames: render in parallel on every core, and write them as a rosbag2 bag or a
//! PlantStereo-layout dataset with progress bars.

use std::path::Path;

use anyhow::Context as _;
use indicatif::{ProgressBar, ProgressStyle};
use plantstereo_bag::{BagWriter, Compression, WriterOptions};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_runtime::qos;

use crate::output::{self, topics, FrameMessages};
use crate::{render, FrameSet, PlantKind, Scene, SceneConfig};

fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:30}] {pos}/{len} frames, {elapsed} (ETA {eta})")
            .expect("template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_owned());
    bar
}

/// Renders frames `indices` of `scene`, in parallel over the machine's cores, in order.
pub fn render_frames(scene: &Scene, indices: &[u32], bar: &ProgressBar) -> Vec<FrameSet> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(indices.len().max(1));
    let mut slots: Vec<Option<FrameSet>> = (0..indices.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let chunks: Vec<_> = slots.chunks_mut(indices.len().div_ceil(threads).max(1)).collect();
        let mut start = 0;
        for chunk in chunks {
            let mine = &indices[start..start + chunk.len()];
            start += chunk.len();
            s.spawn(move || {
                for (slot, &i) in chunk.iter_mut().zip(mine) {
                    *slot = Some(render(scene, i));
                    bar.inc(1);
                }
            });
        }
    });
    slots.into_iter().map(|f| f.expect("rendered")).collect()
}

/// First stamp of generated bags: fixed, so the same scene gives the same bag.
pub const BAG_START_NS: i64 = 1_700_000_000_000_000_000;

/// Writes `config.frames.count` frames as a rosbag2 bag on the real driver topics plus `/sim/...` truth.
pub fn write_bag(config: &SceneConfig, dir: &Path, compression: Compression) -> anyhow::Result<u64> {
    let scene = Scene::build(config);
    let count = config.frames.count;
    let mut bag = BagWriter::create(
        dir,
        &WriterOptions {
            compression,
            ..Default::default()
        },
    )?;
    let stream = plantstereo_bag::qos::offered_from_profile(&qos::reliable(10));
    let latched = plantstereo_bag::qos::offered_from_profile(&qos::latched());
    let bar = progress(count as u64, "bag");
    let start = Time::from_nanos(BAG_START_NS);
    bag.add_topic(
        topics::TF_STATIC,
        <plantstereo_msgs::tf2_msgs::TFMessage as plantstereo_msgs::RosMessage>::DEF,
        &latched,
    )?;
    // Two latched messages, as two publishers leave them: the ZED's tree and the calibration.
    for tf in output::tf_static(&scene, start) {
        bag.write(topics::TF_STATIC, BAG_START_NS as u64, &tf)?;
    }
    let (zed, depth) = (config.drivers.zed.topics(), config.drivers.depth.topics());
    // Render in batches of one frame per core, so memory stays bounded for long bags.
    let batch = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as u32;
    let mut next = 0;
    while next < count {
        let indices: Vec<u32> = (next..(next + batch).min(count)).collect();
        for frames in render_frames(&scene, &indices, &bar) {
            let t_ns = BAG_START_NS + (frames.index as f64 * 1e9 / config.frames.rate_hz) as i64;
            let m = FrameMessages::new(&scene, &frames, Time::from_nanos(t_ns));
            let mech_ns = m.mech_depth.header.stamp.as_nanos() as u64;
            let t = t_ns as u64;
            macro_rules! put {
                ($topic:expr, $time:expr, $msg:expr) => {{
                    let msg = &$msg;
                    bag.add_topic($topic, plantstereo_msgs::RosMessage::def_of(msg), &stream)?;
                    bag.write($topic, $time, msg)?;
                }};
            }
            put!(zed.left_info, t, m.left_info);
            put!(zed.right_info, t, m.right_info);
            put!(zed.left_image, t, m.left);
            put!(zed.right_image, t, m.right);
            if frames.index % config.frames.mech_every == 0 {
                put!(depth.info, mech_ns, m.mech_info);
                put!(depth.depth, mech_ns, m.mech_depth);
                if let Some(color) = &m.mech_color {
                    put!(depth.color, mech_ns, *color);
                }
            }
            put!(topics::GT_DISPARITY, t, m.gt_disparity);
            put!(topics::GT_DEPTH, t, m.gt_depth);
            put!(topics::GT_LABELS, t, m.gt_labels);
        }
        next += batch;
    }
    bar.finish();
    Ok(bag.finish()?.message_count)
}

/// Writes a dataset in the PlantStereo layout: `frames.count` frames for each plant of `plants`, split by
/// `ratios` (training, validation, testing); each subset's scene differs by seed. Returns frames written.
pub fn write_dataset(
    config: &SceneConfig,
    root: &Path,
    plants: &[PlantKind],
    ratios: [f64; 3],
) -> anyhow::Result<u32> {
    let count = config.frames.count;
    let mut written = 0;
    for (k, &plant) in plants.iter().enumerate() {
        let mut cfg = config.clone();
        cfg.scene.plant = plant;
        cfg.seed = config.seed.wrapping_add(k as u64 * 1000);
        let scene = Scene::build(&cfg);
        let subset = root.join(plant.name());
        std::fs::create_dir_all(&subset).with_context(|| format!("cannot create {}", subset.display()))?;
        std::fs::write(subset.join("scene.yaml"), serde_yaml::to_string(&cfg)?)?;
        let bar = progress(count as u64, plant.name());
        let indices: Vec<u32> = (0..count).collect();
        let mut numbers = [0u32; 3];
        let mut truth_rows: [Vec<String>; 3] = Default::default();
        for batch in indices.chunks(std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)) {
            for frames in render_frames(&scene, batch, &bar) {
                let split = output::split_of(frames.index, count, ratios);
                let s = output::SPLITS.iter().position(|x| *x == split).expect("split");
                output::write_dataset_entry(&subset.join(split), numbers[s], &frames)?;
                truth_rows[s].push(format!(
                    "{:06},{},{:.6}",
                    numbers[s], frames.index, frames.truth.plant_height
                ));
                numbers[s] += 1;
                written += 1;
            }
        }
        for (s, rows) in truth_rows.iter().enumerate() {
            if !rows.is_empty() {
                let text = format!("entry,frame,plant_height_m\n{}\n", rows.join("\n"));
                std::fs::write(subset.join(output::SPLITS[s]).join("truth.csv"), text)?;
            }
        }
        bar.finish();
    }
    Ok(written)
}

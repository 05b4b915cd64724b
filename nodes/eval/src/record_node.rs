//! The dataset recorder's wiring on live topics (`eval record` without `--bag`): ZED left, right and the
//! registered disparity, approximately synced, each set written as a PlantStereo entry until SIGINT. A
//! set whose disparity is cut to a window waits for the camera_info published with it (its own topic,
//! which may come later), so that its images are cut to that window (`roi::AwaitingWindow`).

use std::time::Duration;

use futures::StreamExt;
use plantstereo_eval::record::{disparity_values, info_topic, one_size, DatasetWriter};
use plantstereo_msgs::image_view::ImageView;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::roi::{AwaitingWindow, BySize};
use plantstereo_runtime::{inputs, qos, ApproximateTimeSync, RosNode, Throttle};

enum RecordInput {
    Image(Image),
    Disparity(DisparityImage),
}

/// Records until SIGINT/SIGTERM; returns how many frames came.
pub async fn record_live(
    ros: plantstereo_runtime::RosArgs,
    writer: &mut DatasetWriter,
    topics: [&str; 3],
) -> anyhow::Result<u64> {
    let mut node = RosNode::new("dataset_recorder", &ros)?;
    let left = node.subscribe::<Image>(topics[0], qos::sensor_data())?;
    let right = node.subscribe::<Image>(topics[1], qos::sensor_data())?;
    let disparity = node.subscribe::<DisparityImage>(topics[2], qos::reliable(5))?;
    // The window the registered disparity covers (roi), in the camera_info beside it.
    let info_sub = node.subscribe::<CameraInfo>(&info_topic(topics[2]), qos::reliable(5))?;
    let mut infos = inputs::tagged(&info_sub, |i| i);
    let mut windows = BySize::default();
    let mut inputs = inputs::merge(vec![
        inputs::tagged(&left, |i| (0, RecordInput::Image(i))),
        inputs::tagged(&right, |i| (1, RecordInput::Image(i))),
        inputs::tagged(&disparity, |d| (2, RecordInput::Disparity(d))),
    ]);
    let mut sync = ApproximateTimeSync::new(3, 0.03, 10);
    // Sets waiting for their window's camera_info: a few seconds of depth frames.
    let mut awaiting = AwaitingWindow::new(16);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut frames = 0u64;
    let mut shutdown = inputs::shutdown();
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(msg) = inputs.next() => {
                let Some((index, msg)) = inputs::decoded(msg, &mut throttle, "an image or disparity") else { continue };
                let stamp = match &msg { RecordInput::Image(i) => i.header.stamp, RecordInput::Disparity(d) => d.header.stamp };
                let Some(set) = sync.push(index, stamp, msg) else { continue };
                frames += 1;
                place(set, &windows, &mut awaiting, writer, &mut throttle);
            },
            Some(msg) = infos.next() => if let Some(info) = inputs::decoded(msg, &mut throttle, "a camera_info") {
                windows.keep(info);
                for set in awaiting.release(&windows) { write_set(&set, &windows, writer, &mut throttle) }
            },
        }
    }
    // Camera_infos already received, then the last frame, which waits for a later message that will not
    // come, and the sets still waiting for a window (with the newest window of their size, if any).
    while let Some(Some(msg)) = futures::FutureExt::now_or_never(infos.next()) {
        if let Some(info) = inputs::decoded(msg, &mut throttle, "a camera_info") {
            windows.keep(info);
        }
    }
    if let Some(set) = sync.flush() {
        frames += 1;
        place(set, &windows, &mut awaiting, writer, &mut throttle);
    }
    // In arrival order; each with its own window when it came, else the newest of its size.
    for set in awaiting.drain() {
        write_set(&set, &windows, writer, &mut throttle);
    }
    Ok(frames)
}

/// Writes a synced set now, or holds it while its disparity is a window whose camera_info has not come
/// (the oldest held set is written with the newest window of its size when too many wait).
fn place(
    set: Vec<RecordInput>,
    windows: &BySize,
    awaiting: &mut AwaitingWindow<Vec<RecordInput>>,
    writer: &mut DatasetWriter,
    throttle: &mut Throttle,
) {
    let (Some(RecordInput::Image(l)), Some(RecordInput::Disparity(d))) = (set.first(), set.get(2)) else {
        unreachable!("the sync returns one message per topic, in topic order");
    };
    let (w, h) = (d.image.width, d.image.height);
    let whole = (w, h) == (l.width, l.height);
    if whole || windows.places(d.header.stamp, w, h) {
        return write_set(&set, windows, writer, throttle);
    }
    if let Some(oldest) = awaiting.hold(d.header.stamp, w, h, set) {
        throttle.warn(
            "window",
            "a windowed disparity's camera_info did not come: written with the newest window of its size",
        );
        write_set(&oldest, windows, writer, throttle);
    }
}

/// Writes one synced (left, right, disparity) set as a dataset entry.
fn write_set(set: &[RecordInput], windows: &BySize, writer: &mut DatasetWriter, throttle: &mut Throttle) {
    let [RecordInput::Image(l), RecordInput::Image(r), RecordInput::Disparity(d)] = set else {
        unreachable!("the sync returns one message per topic, in topic order");
    };
    let stamp = d.header.stamp;
    let rgb = |m: &Image| {
        ImageView::new(m)
            .and_then(|v| v.to_rgb8())
            .map_err(|e| anyhow::anyhow!("{e}"))
    };
    let added = rgb(l).and_then(|l| Ok((l, rgb(r)?))).and_then(|(l, r)| {
        let (w, h, values) = disparity_values(d)?;
        let (l, r) = one_size(l, r, (w, h), windows.of_image(stamp, w, h))?;
        writer.add(&l, &r, &values)
    });
    match added {
        Ok(Some(entry)) => tracing::info!(entry = %entry.display(), "recorded"),
        Ok(None) => tracing::debug!("frame skipped: registered disparity too sparse"),
        Err(e) => throttle.warn(
            "bad frame",
            format!(
                "frame stamped {}.{:09} not recorded: {e:#}",
                stamp.sec, stamp.nanosec
            ),
        ),
    }
}

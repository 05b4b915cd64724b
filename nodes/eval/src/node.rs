//! The online evaluation node: the stereo disparity and the registered (depth-camera) disparity,
//! approximately synced, scored per frame on `/plantstereo/eval/metrics`, with running summaries logged
//! (with the register node's measured registration error when it publishes one).

use std::time::Duration;

use futures::StreamExt;
use plantstereo_eval::metrics::{to_message, Protocol, RegistrationErrors};
use plantstereo_eval::online::{self, Sources, Summaries};
use plantstereo_eval::params::Params;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::plantstereo::{EvalMetrics, RegistrationCheck};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::roi::BySize;
use plantstereo_runtime::{qos, ApproximateTimeSync, Publish, RosNode, Throttle};

fn log_summary(all: &Summaries, registration: &RegistrationErrors) {
    if registration.checks > 0 {
        tracing::info!(
            checks = registration.checks,
            measured = registration.measured,
            mean_px = registration.mean_px(),
            last_px = registration.last_px,
            max_px = registration.max_px,
            "registration error measured by the register node"
        );
    }
    let bad3 = |b: &[f64], t: &[f64]| t.iter().position(|t| *t == 3.0).map(|k| b[k]);
    // With dense stereo also its matched pixels alone (the fill's share is the difference).
    let summaries = [
        (&all.published, "the disparity as published"),
        (&all.raw, "raw: stereo's matched pixels only"),
    ];
    for (aggregate, of) in summaries {
        if let Some(m) = aggregate.pixel_weighted() {
            tracing::info!(
                of,
                frames = aggregate.images(),
                epe_valid_only = m.valid_only.epe,
                bad3_valid_only = bad3(&m.valid_only.bad, &m.thresholds),
                epe_counted = m.counted.epe,
                bad3_counted = bad3(&m.counted.bad, &m.thresholds),
                density = m.density,
                "running summary (pixel-weighted)"
            );
        }
    }
}

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("eval", &ros)?;
    let params: Params = node.params.deserialize()?;
    let protocol = Protocol {
        max_disparity: params.max_disparity,
        thresholds: params.thresholds.clone(),
    };
    let stereo = node.subscribe::<DisparityImage>(ours::STEREO_DISPARITY, qos::reliable(5))?;
    let registered = node.subscribe::<DisparityImage>(ours::REGISTERED_DISPARITY, qos::reliable(5))?;
    let publisher = node.advertise::<EvalMetrics>(ours::EVAL_METRICS)?;
    let check_sub = node.subscribe::<RegistrationCheck>(ours::REGISTRATION_CHECK, qos::reliable(10))?;
    // Where each disparity lies in the frame (with `roi`, the window it covers).
    let info_subs =
        [ours::STEREO_INFO, ours::REGISTERED_INFO].map(|t| node.subscribe::<CameraInfo>(t, qos::reliable(5)));
    let (stereo_infos, registered_infos) = match info_subs {
        [a, b] => (a?, b?),
    };
    // Each source's own: the two disparities of one frame may carry windows of the same size apart.
    let mut known = [BySize::default(), BySize::default()];
    let mut infos = inputs::merge(vec![
        inputs::tagged(&stereo_infos, |i| (0, i)),
        inputs::tagged(&registered_infos, |i| (1, i)),
    ]);
    let source_sub = node.subscribe::<Image>(ours::STEREO_SOURCE, qos::reliable(5))?;
    let mut sources = Sources::default();
    let mut source_stream = inputs::tagged(&source_sub, |s| s);
    let mut checks = inputs::tagged(&check_sub, |c| c);
    let mut registration = RegistrationErrors::default();
    let depth_delay_ns = (params.depth_delay * 1e9).round() as i64;
    let mut inputs = inputs::merge(vec![
        inputs::tagged(&stereo, |m| (0, m)),
        inputs::tagged(&registered, |m| (1, m)),
    ]);
    let mut sync = ApproximateTimeSync::new(2, params.slop, 10);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut all = Summaries::default();
    let mut shutdown = inputs::shutdown();
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(msg) = inputs.next() => {
                let Some((index, msg)) = inputs::decoded(msg, &mut throttle, "a disparity") else { continue };
                let stamp = match index {
                    1 => Time::from_nanos(msg.header.stamp.as_nanos() - depth_delay_ns),
                    _ => msg.header.stamp,
                };
                let Some(pair) = sync.push(index, stamp, msg) else { continue };
                score(&pair, &sources, &known, &protocol, &params, &mut all, &mut throttle, &publisher);
                if params.summary_every > 0 && (all.published.images() as u64).is_multiple_of(params.summary_every) {
                    log_summary(&all, &registration);
                }
            },
            Some(msg) = infos.next() => if let Some((k, info)) = inputs::decoded(msg, &mut throttle, "a camera_info") { known[k].keep(info) },
            Some(msg) = source_stream.next() => if let Some(image) = inputs::decoded(msg, &mut throttle, "a source image") { sources.keep(image) },
            Some(msg) = checks.next() => if let Some(check) = inputs::decoded(msg, &mut throttle, "a registration check") {
                registration.add(check.measured, check.error_px);
                if check.measured && check.error_px > params.warn_registration_px {
                    throttle.warn("registration", format!("the register node measures a registration error of {:.2} px (over warn_registration_px {}): the ground truth is off by about that much", check.error_px, params.warn_registration_px));
                }
            },
        }
    }
    // The last frame waits for a later message that will not come: score it now.
    if let Some(pair) = sync.flush() {
        score(
            &pair,
            &sources,
            &known,
            &protocol,
            &params,
            &mut all,
            &mut throttle,
            &publisher,
        );
    }
    log_summary(&all, &registration);
    tracing::info!(frames = all.published.images(), "stopped");
    Ok(())
}

/// Scores one (stereo, registered) pair where both cover the frame (and stereo's matched pixels alone
/// when its source image came), publishes its metrics and adds it to the running summaries.
#[allow(clippy::too_many_arguments)]
fn score(
    pair: &[DisparityImage],
    sources: &Sources,
    known: &[BySize; 2],
    protocol: &Protocol,
    params: &Params,
    all: &mut Summaries,
    throttle: &mut Throttle,
    publisher: &impl Publish<EvalMetrics>,
) {
    let stamp = pair[0].header.stamp;
    let source = sources.of(stamp);
    let scored = match online::score(&pair[0], &pair[1], source, known, protocol) {
        Ok(s) => s,
        Err(e) => {
            throttle.warn(
                "bad pair",
                format!(
                    "frame stamped {}.{:09} not scored: {e:#}",
                    stamp.sec, stamp.nanosec
                ),
            );
            return;
        }
    };
    all.add(&scored);
    let m = scored.published.metrics();
    if let Some(k) = m.thresholds.iter().position(|t| *t == 3.0) {
        if m.valid_only.bad[k] > params.warn_bad3 {
            throttle.warn(
                "bad3",
                format!(
                    "bad-3 {:.2} % (valid-only) is above warn_bad3 {} %",
                    m.valid_only.bad[k], params.warn_bad3
                ),
            );
        }
    }
    throttle.report(
        "publish",
        publisher.send(to_message(
            &m,
            pair[0].header.clone(),
            all.published.images() as u32,
        )),
    );
}

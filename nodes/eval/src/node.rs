//! The online evaluation node: the stereo disparity and the registered (depth-camera) disparity,
//! approximately synced, scored per frame on `/plantstereo/eval/metrics`, with running summaries logged
//! (with the register node's measured registration error when it publishes one).

use std::time::Duration;

use futures::StreamExt;
use plantstereo_eval::metrics::{evaluate, Aggregate, Metrics, Protocol, RegistrationErrors};
use plantstereo_eval::record::disparity_values;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::plantstereo::{EvalMetrics, RegistrationCheck};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::{qos, ApproximateTimeSync, Publish, RosNode, Throttle};
use serde::Deserialize;

/// Node parameters (`-p name:=value`, `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// D_max: ground truth counts where 0 < d* < D_max.
    max_disparity: f64,
    thresholds: Vec<f64>,
    /// Warn (rate-limited) when a frame's valid-only bad-3 exceeds this (%).
    warn_bad3: f64,
    /// Stereo and registered stamps closer than this (s) are one frame.
    slop: f64,
    /// Seconds the depth camera's stamps lag the exposure (the Mech-Eye interface stamps at publish
    /// time): subtracted from registered stamps before pairing them with stereo frames.
    depth_delay: f64,
    /// Log the running summary every this many frames.
    summary_every: u64,
    /// Warn (rate-limited) when the register node measures a registration error above this (px): the
    /// ground truth itself is that far off.
    warn_registration_px: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            max_disparity: 256.0,
            thresholds: vec![1.0, 3.0, 5.0],
            warn_bad3: 10.0,
            slop: 0.03,
            depth_delay: 0.0,
            summary_every: 20,
            warn_registration_px: 2.0,
        }
    }
}

/// The message of one frame's metrics.
pub fn to_message(m: &Metrics, header: Header, frames: u32) -> EvalMetrics {
    EvalMetrics {
        header,
        thresholds: m.thresholds.clone(),
        bad_counted: m.counted.bad.clone(),
        bad_valid_only: m.valid_only.bad.clone(),
        epe_counted: m.counted.epe,
        rmse_counted: m.counted.rmse,
        epe_valid_only: m.valid_only.epe,
        rmse_valid_only: m.valid_only.rmse,
        density: m.density,
        gt_pixels: m.gt_pixels as u32,
        frames,
    }
}

fn log_summary(all: &Aggregate, registration: &RegistrationErrors) {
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
    if let Some(m) = all.pixel_weighted() {
        let bad3 = m
            .thresholds
            .iter()
            .position(|t| *t == 3.0)
            .map(|k| m.valid_only.bad[k]);
        tracing::info!(
            frames = all.images(),
            epe_valid_only = m.valid_only.epe,
            bad3_valid_only = bad3,
            epe_counted = m.counted.epe,
            density = m.density,
            "running summary (pixel-weighted)"
        );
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
    let publisher = node.publisher::<EvalMetrics>(ours::EVAL_METRICS, qos::reliable(10))?;
    let check_sub = node.subscribe::<RegistrationCheck>(ours::REGISTRATION_CHECK, qos::reliable(10))?;
    let mut checks = inputs::tagged(&check_sub, |c| c);
    let mut registration = RegistrationErrors::default();
    let depth_delay_ns = (params.depth_delay * 1e9).round() as i64;
    let mut inputs = inputs::merge(vec![
        inputs::tagged(&stereo, |m| (0, m)),
        inputs::tagged(&registered, |m| (1, m)),
    ]);
    let mut sync = ApproximateTimeSync::new(2, params.slop, 10);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut all = Aggregate::default();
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
                score(&pair, &protocol, &params, &mut all, &mut throttle, &publisher);
                if params.summary_every > 0 && (all.images() as u64).is_multiple_of(params.summary_every) {
                    log_summary(&all, &registration);
                }
            },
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
        score(&pair, &protocol, &params, &mut all, &mut throttle, &publisher);
    }
    log_summary(&all, &registration);
    tracing::info!(frames = all.images(), "stopped");
    Ok(())
}

/// Scores one (stereo, registered) pair, publishes its metrics and adds it to the running summary.
fn score(
    pair: &[DisparityImage],
    protocol: &Protocol,
    params: &Params,
    all: &mut Aggregate,
    throttle: &mut Throttle,
    publisher: &impl Publish<EvalMetrics>,
) {
    let stamp = pair[0].header.stamp;
    let scored = disparity_values(&pair[0])
        .and_then(|(_, _, est)| Ok((est, disparity_values(&pair[1])?.2)))
        .and_then(|(est, gt)| Ok(evaluate(&est, &gt, protocol)?));
    let scored = match scored {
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
    let m = scored.metrics();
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
        publisher.send(to_message(&m, pair[0].header.clone(), all.images() as u32)),
    );
}

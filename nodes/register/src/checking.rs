//! The registration check's pieces between the node's inputs and its outputs: the ZED messages it
//! waits for (`ZedPart`, synchronised into `ZedMessages`), one check of a registered frame against them
//! (`check`, run off the event loop), and what a finished check publishes, refining the transform with
//! `refine` (`finish`). Messages in, messages out; the node only wires topics to these.

use std::time::Instant;

use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::geometry_msgs::{Transform, TransformStamped};
use plantstereo_msgs::plantstereo::RegistrationCheck;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::job::NewestWins;
use plantstereo_runtime::Throttle;

use crate::align::{AlignParams, Alignment};
use crate::frame::Inputs;
use crate::online::{self, CheckError, Ready, ZedMessages};
use crate::refine::{RefineParams, Refiner, Step};
use crate::Registration;

/// The ZED messages the check compares with, in their sync order.
pub enum ZedPart {
    Left(Image),
    Right(Image),
    Disparity(DisparityImage),
    Source(Image),
    /// Stereo's camera_info of the disparity (its window).
    Info(CameraInfo),
}

impl ZedPart {
    pub fn index(&self) -> usize {
        match self {
            ZedPart::Left(_) => 0,
            ZedPart::Right(_) => 1,
            ZedPart::Disparity(_) => 2,
            ZedPart::Source(_) => 3,
            ZedPart::Info(_) => 4,
        }
    }

    pub fn stamp(&self) -> Time {
        match self {
            ZedPart::Left(i) | ZedPart::Right(i) | ZedPart::Source(i) => i.header.stamp,
            ZedPart::Disparity(d) => d.header.stamp,
            ZedPart::Info(i) => i.header.stamp,
        }
    }

    /// A synchronised set (one of each, in index order) as messages.
    pub fn messages(set: Vec<ZedPart>) -> Option<ZedMessages> {
        let mut parts = set.into_iter();
        match (
            parts.next(),
            parts.next(),
            parts.next(),
            parts.next(),
            parts.next(),
        ) {
            (
                Some(ZedPart::Left(left)),
                Some(ZedPart::Right(right)),
                Some(ZedPart::Disparity(disparity)),
                Some(ZedPart::Source(source)),
                Some(ZedPart::Info(stereo_info)),
            ) => Some(ZedMessages {
                left,
                right,
                disparity,
                source,
                stereo_info,
            }),
            _ => None,
        }
    }
}

/// One finished check: the frame's header (depth stamp, ZED-left frame), its depth frame, what it
/// found, what it was registered with, the points a step is measured on, and its cost; why the depth
/// camera's 2D image was left out, if it was.
pub struct Checked {
    texture_error: Option<String>,
    header: Header,
    depth_frame: String,
    alignment: Result<Alignment, CheckError>,
    registration: Registration,
    probes: Vec<nalgebra::Point3<f64>>,
    seconds: f64,
}

/// Checks a registered frame against the ZED messages of its exposure (and the depth camera's 2D image,
/// when there is one); the work of one check task.
pub fn check((frame, zed, texture): Ready, align_params: &AlignParams) -> Checked {
    let started = Instant::now();
    let texture = texture.map(|t| online::texture_grey(&t, frame.depth.width, frame.depth.height));
    let texture_error = texture
        .as_ref()
        .and_then(|t| t.as_ref().err())
        .map(|e| e.to_string());
    let texture = texture.and_then(Result::ok);
    let alignment = online::check(&frame, &zed, texture.as_deref(), align_params);
    Checked {
        texture_error,
        header: Header::new(frame.stamp, frame.zed_frame.clone()),
        depth_frame: frame.depth_frame.clone(),
        alignment,
        probes: online::motion_probes(&frame),
        registration: frame.registration,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// Hands ready pairs to the check jobs (the newest waits while one runs), saying once that the depth
/// camera's 2D image is used, and, rate-limited, when a pair comes without one although the camera
/// sends them.
pub struct Submitter {
    align_params: AlignParams,
    textured_once: bool,
}

/// What [`Submitter`] says of a pair's 2D image before its check runs.
#[derive(Debug, PartialEq)]
pub enum TextureNote {
    /// The first check with a 2D image (logged as information).
    First(String),
    /// The camera sends 2D images but none came for this pair (a warning).
    Missing(String),
}

impl Submitter {
    pub fn new(align_params: AlignParams) -> Self {
        Submitter {
            align_params,
            textured_once: false,
        }
    }

    /// Submits the check of `ready`; `textures_seen`: the camera has sent 2D images, so a pair without
    /// one is worth saying.
    pub fn submit(
        &mut self,
        checks: &mut NewestWins<Checked>,
        ready: Ready,
        textures_seen: bool,
        throttle: &mut Throttle,
    ) {
        match self.note(ready.0.stamp, ready.2.as_ref(), textures_seen) {
            Some(TextureNote::First(note)) => tracing::info!("{note}"),
            Some(TextureNote::Missing(note)) => throttle.warn("2D image", note),
            None => {}
        }
        let align_params = self.align_params;
        checks.submit(move || check(ready, &align_params))
    }

    /// What to say of the 2D image of a pair whose depth image is stamped `stamp`.
    pub fn note(&mut self, stamp: Time, texture: Option<&Image>, textures_seen: bool) -> Option<TextureNote> {
        match texture {
            Some(image) if !self.textured_once => {
                self.textured_once = true;
                Some(TextureNote::First(format!(
                    "first check with the depth camera's 2D image ({}×{} {}, stamped {}.{:09}; depth stamped {}.{:09})",
                    image.width,
                    image.height,
                    image.encoding,
                    image.header.stamp.sec,
                    image.header.stamp.nanosec,
                    stamp.sec,
                    stamp.nanosec
                )))
            }
            Some(_) => None,
            None if textures_seen => Some(TextureNote::Missing(format!(
                "no 2D image within texture_slop of the depth image stamped {}.{:09}: checked without it",
                stamp.sec, stamp.nanosec
            ))),
            None => None,
        }
    }
}

/// What a finished check publishes: its message, and the refined transform when it moved.
pub struct CheckReport {
    pub message: RegistrationCheck,
    pub refined: Option<TransformStamped>,
}

/// Takes a finished check: with `refine`, hands it to the refiner (started from the transform the
/// frame was registered with) and registers the next frames with the refined transform.
pub fn finish(
    checked: Checked,
    refine: bool,
    refiner: &mut Option<Refiner>,
    state: &mut Inputs,
    throttle: &mut Throttle,
) -> CheckReport {
    let Checked {
        texture_error,
        header,
        depth_frame,
        alignment,
        registration,
        probes,
        seconds,
    } = checked;
    if let Some(e) = texture_error {
        throttle.warn(
            "2D image",
            format!("registration check without the 2D image: {e}"),
        );
    }
    if let Err(CheckError::Evidence(e)) = &alignment {
        throttle.warn("bad ZED messages", format!("registration check: {e}"));
    }
    // Refinement learns from an alignment or its failure; ZED messages that do not fit teach nothing.
    let evidence = match &alignment {
        Ok(a) => Some(Ok(a)),
        Err(CheckError::Align(e)) => Some(Err(e)),
        Err(CheckError::Evidence(_)) => None,
    };
    let step = evidence.filter(|_| refine).map(|evidence| {
        refiner
            .get_or_insert_with(|| Refiner::new(registration.mech_to_zed, RefineParams::default()))
            .update(&registration, &probes, evidence)
    });
    let transform = refiner
        .as_ref()
        .map_or(registration.mech_to_zed, |r| r.transform());
    let mut refined = None;
    match &step {
        Some(Step::Moved(px)) => {
            state.refined = Some(transform);
            tracing::debug!(moved_px = px, "refined the depth camera → ZED-left transform");
            refined = Some(TransformStamped {
                header: header.clone(),
                child_frame_id: depth_frame,
                transform: Transform::from_isometry(&transform),
            });
        }
        Some(Step::Held(hold)) => throttle.warn(
            "refinement held",
            format!("refinement holds its last transform: {hold}"),
        ),
        _ => {}
    }
    CheckReport {
        message: online::check_message(header, &alignment, step.as_ref(), &transform, seconds),
        refined,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(sec: i32) -> Image {
        Image {
            header: Header::new(Time { sec, nanosec: 0 }, "zed_left"),
            ..Default::default()
        }
    }

    #[test]
    fn zed_parts_sync_in_index_order_and_only_a_whole_set_is_messages() {
        let disparity = DisparityImage {
            header: Header::new(Time { sec: 3, nanosec: 0 }, "zed_left"),
            ..Default::default()
        };
        let parts = || {
            vec![
                ZedPart::Left(image(1)),
                ZedPart::Right(image(2)),
                ZedPart::Disparity(disparity.clone()),
                ZedPart::Source(image(4)),
                ZedPart::Info(CameraInfo {
                    header: Header::new(Time { sec: 5, nanosec: 0 }, "zed_left"),
                    width: 7,
                    ..Default::default()
                }),
            ]
        };
        let indices: Vec<usize> = parts().iter().map(ZedPart::index).collect();
        assert_eq!(indices, vec![0, 1, 2, 3, 4]);
        let stamps: Vec<i32> = parts().iter().map(|p| p.stamp().sec).collect();
        assert_eq!(stamps, vec![1, 2, 3, 4, 5]);
        let m = ZedPart::messages(parts()).unwrap();
        assert_eq!(
            (
                m.left.header.stamp.sec,
                m.right.header.stamp.sec,
                m.disparity.header.stamp.sec,
                m.source.header.stamp.sec
            ),
            (1, 2, 3, 4)
        );
        assert_eq!(m.stereo_info.width, 7);
        let mut swapped = parts();
        swapped.swap(0, 1);
        assert!(ZedPart::messages(swapped).is_none());
        let mut short = parts();
        short.pop();
        assert!(ZedPart::messages(short).is_none());
    }

    #[test]
    fn the_first_2d_image_is_noted_once_and_a_missing_one_only_when_the_camera_sends_them() {
        let mut s = Submitter::new(AlignParams::default());
        let depth = Time { sec: 7, nanosec: 5 };
        assert_eq!(s.note(depth, None, false), None, "a camera without 2D images");
        let Some(TextureNote::Missing(m)) = s.note(depth, None, true) else {
            panic!("missing not noted")
        };
        assert!(m.contains("7.000000005"), "{m}");
        let mut texture = image(6);
        (texture.width, texture.height, texture.encoding) = (4, 3, "mono8".into());
        let Some(TextureNote::First(m)) = s.note(depth, Some(&texture), true) else {
            panic!("first not noted")
        };
        assert!(
            m.contains("4×3 mono8, stamped 6.000000000; depth stamped 7.000000005"),
            "{m}"
        );
        assert_eq!(s.note(depth, Some(&texture), true), None, "said once");
        assert!(matches!(s.note(depth, None, true), Some(TextureNote::Missing(_))));
    }
}

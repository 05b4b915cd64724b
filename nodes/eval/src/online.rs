//! One frame of the online evaluation, messages in, scores out: the stereo disparity as published and,
//! when stereo fills (`dense: true`), its raw part — the pixels its source image
//! (`/plantstereo/stereo/confidence`) marks as matched — each against the registered disparity, over the
//! part of the frame both cover (each placed by the camera_info published with it).

use std::collections::VecDeque;

use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::plantstereo::StereoSource;
use plantstereo_msgs::sensor_msgs::Image;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::roi::BySize;

use crate::metrics::{common_part, evaluate, Aggregate, Evaluation, Protocol};
use crate::record::disparity_values;

/// Stereo's source images by stamp, the last [`Sources::KEPT`] (a second at 15 Hz): a disparity is scored
/// raw with the source image of its stamp.
#[derive(Debug, Default)]
pub struct Sources {
    images: VecDeque<Image>,
}

impl Sources {
    const KEPT: usize = 16;

    pub fn keep(&mut self, image: Image) {
        if self.images.len() == Self::KEPT {
            self.images.pop_front();
        }
        self.images.push_back(image);
    }

    pub fn of(&self, stamp: Time) -> Option<&Image> {
        self.images.iter().rev().find(|i| i.header.stamp == stamp)
    }
}

/// One frame's scores: the disparity as published, and its matched pixels alone when a source image of
/// its stamp was at hand.
#[derive(Debug, Clone)]
pub struct Scored {
    pub published: Evaluation,
    pub raw: Option<Evaluation>,
}

/// Scores a (stereo, registered) pair; `known` holds each one's camera_infos (stereo's, registered's).
pub fn score(
    stereo: &DisparityImage,
    registered: &DisparityImage,
    source: Option<&Image>,
    known: &[BySize; 2],
    protocol: &Protocol,
) -> anyhow::Result<Scored> {
    let (ew, eh, est) = disparity_values(stereo)?;
    let (gw, gh, gt) = disparity_values(registered)?;
    // Stereo's matched pixels: NaN where its source says filled.
    let raw = source
        .filter(|s| (s.width, s.height) == (ew, eh) && s.encoding == "mono8" && s.data.len() == est.len())
        .map(|s| {
            est.iter()
                .zip(&s.data)
                .map(|(d, k)| {
                    if *k == StereoSource::Matched as u8 {
                        *d
                    } else {
                        f32::NAN
                    }
                })
                .collect::<Vec<f32>>()
        });
    // Each placed by the camera_info published with it; without any, alike sizes are alike.
    let we = known[0].window_of_image(stereo.header.stamp, ew, eh);
    let wg = known[1].window_of_image(registered.header.stamp, gw, gh);
    let placed = |est: &[f32]| -> anyhow::Result<Evaluation> {
        if (we.is_none() || wg.is_none()) && (ew, eh) == (gw, gh) {
            return Ok(evaluate(est, &gt, protocol)?);
        }
        let (est, gt) = we
            .zip(wg)
            .and_then(|(we, wg)| common_part(est, we, &gt, wg))
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "the stereo disparity is {ew}×{eh}, the registered {gw}×{gh}, and no camera_info \
                     places both in one frame"
                )
            })?;
        Ok(evaluate(&est, &gt, protocol)?)
    };
    Ok(Scored {
        published: placed(&est)?,
        raw: raw.as_deref().map(placed).transpose()?,
    })
}

/// The running summaries: as published, and raw where stereo fills.
#[derive(Debug, Default)]
pub struct Summaries {
    pub published: Aggregate,
    pub raw: Aggregate,
}

impl Summaries {
    pub fn add(&mut self, scored: &Scored) {
        self.published.add(&scored.published);
        if let Some(raw) = &scored.raw {
            self.raw.add(raw);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::image_view::{from_f32, mono8, FloatImage};
    use plantstereo_msgs::roi::Window;
    use plantstereo_msgs::sensor_msgs::CameraInfo;
    use plantstereo_msgs::std_msgs::Header;

    fn disparity(stamp: i32, w: u32, h: u32, values: Vec<f32>) -> DisparityImage {
        let img = FloatImage::from_raw(w, h, values).unwrap();
        DisparityImage {
            image: from_f32(
                Header::new(
                    Time {
                        sec: stamp,
                        nanosec: 0,
                    },
                    "zed",
                ),
                &img,
            ),
            f: 100.0,
            t: 0.1,
            ..Default::default()
        }
    }

    #[test]
    fn the_raw_part_is_what_stereo_matched_and_windows_are_placed_by_stamp() {
        let protocol = Protocol {
            max_disparity: 1000.0,
            thresholds: vec![1.0, 3.0],
        };
        // A 4×2 frame; the truth 10 everywhere; stereo right on 2 matched pixels, 5 px off on 2 fills.
        let truth = disparity(1, 4, 2, vec![10.0; 8]);
        let stereo = disparity(
            1,
            4,
            2,
            vec![10.0, 10.0, 15.0, 15.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
        );
        let matched = StereoSource::Matched as u8;
        let source = mono8(
            stereo.image.header.clone(),
            4,
            2,
            vec![matched, matched, 5, 5, 0, 0, 0, 0],
        );
        let known = [BySize::default(), BySize::default()];
        let s = score(&stereo, &truth, Some(&source), &known, &protocol).unwrap();
        let (published, raw) = (s.published.metrics(), s.raw.unwrap().metrics());
        assert_eq!((published.gt_pixels, raw.gt_pixels), (8, 8));
        assert_eq!((published.density, raw.density), (50.0, 25.0));
        assert_eq!(published.valid_only.bad[1], 50.0, "the fills are 5 px off");
        assert_eq!(raw.valid_only.bad[1], 0.0, "the matched pixels are right");
        assert!(score(&stereo, &truth, None, &known, &protocol)
            .unwrap()
            .raw
            .is_none());
        // Stereo over a 2×2 window at x = 2 of the frame (its camera_info of its stamp), the truth whole:
        // scored where both cover.
        let frame = CameraInfo {
            width: 4,
            height: 2,
            ..Default::default()
        };
        let mut info = Window {
            x: 2,
            y: 0,
            width: 2,
            height: 2,
        }
        .crop_info(&frame)
        .unwrap();
        info.header.stamp = Time { sec: 1, nanosec: 0 };
        let mut known = [BySize::default(), BySize::default()];
        known[0].keep(info);
        known[1].keep(frame);
        let window = disparity(1, 2, 2, vec![10.0, 11.0, 10.0, 11.0]);
        let m = score(&window, &truth, None, &known, &protocol)
            .unwrap()
            .published
            .metrics();
        assert_eq!((m.gt_pixels, m.counted.epe), (4, 0.5));
        let lost = disparity(1, 3, 2, vec![10.0; 6]);
        let err = score(&lost, &truth, None, &known, &protocol)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no camera_info places both"), "{err}");
        let mut sources = Sources::default();
        for sec in 0..20 {
            let mut s = source.clone();
            s.header.stamp = Time { sec, nanosec: 0 };
            sources.keep(s);
        }
        assert!(sources.of(Time { sec: 2, nanosec: 0 }).is_none(), "forgotten");
        assert_eq!(
            sources.of(Time { sec: 19, nanosec: 0 }).unwrap().header.stamp.sec,
            19
        );
    }
}

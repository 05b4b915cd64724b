//! The online registration check from messages (#19): the ZED's views and stereo of one stamp
//! validated into evidence, a registered depth frame paired with the ZED messages of the nearest stamp
//! ([`Pairing`]) and with the depth camera's 2D image ([`Textures`]), one pair checked ([`check`]) and
//! reported as a `RegistrationCheck` message.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Point3};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::geometry_msgs::Transform;
use plantstereo_msgs::image_view::{ImageError, ImageView};
use plantstereo_msgs::plantstereo::{RegistrationCheck, StereoSource};
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;

use crate::align::{align, depth_points, AlignError, AlignParams, Alignment, Evidence, Views};
use crate::frame::Kept;
use crate::refine::Step;

/// The ZED messages of one stamp: the rectified views, stereo's disparity and its per-pixel source
/// (`/plantstereo/stereo/confidence`, the stereo node with `dense: true`).
#[derive(Debug, Clone)]
pub struct ZedMessages {
    pub left: Image,
    pub right: Image,
    pub disparity: DisparityImage,
    pub source: Image,
    /// Stereo's camera_info published with the disparity: the window of ZED-left it covers (roi).
    pub stereo_info: CameraInfo,
}

impl ZedMessages {
    pub fn stamp(&self) -> Time {
        self.disparity.header.stamp
    }
}

/// Why the ZED messages cannot be compared with a registered frame.
#[derive(Debug, thiserror::Error)]
pub enum EvidenceError {
    #[error("{what}: {0}", what = .1)]
    Image(ImageError, &'static str),
    #[error("{what} is {width}×{height}, the registered disparity {want_w}×{want_h}")]
    Size {
        what: &'static str,
        width: u32,
        height: u32,
        want_w: usize,
        want_h: usize,
    },
    #[error("the stereo source image is {width}×{height}, the stereo disparity {want_w}×{want_h}")]
    SourceSize {
        width: u32,
        height: u32,
        want_w: u32,
        want_h: u32,
    },
    #[error(
        "the stereo source image is {0}: expected mono8 (the stereo node's /plantstereo/stereo/confidence)"
    )]
    SourceEncoding(String),
    #[error("the stereo camera_info: {0}")]
    StereoWindow(#[from] plantstereo_msgs::roi::WindowError),
    #[error("the stereo camera_info describes a {width}×{height} window of a {frame_w}×{frame_h} frame, the stereo disparity is {want_w}×{want_h} and the registered disparity {reg_w}×{reg_h}")]
    StereoInfo {
        width: u32,
        height: u32,
        frame_w: u32,
        frame_h: u32,
        want_w: u32,
        want_h: u32,
        reg_w: usize,
        reg_h: usize,
    },
    #[error("the depth camera's 2D image is {width}×{height}, its depth image {want_w}×{want_h}: only a 2D image in the depth image's pixels is compared (a separate 2D camera's is not)")]
    TextureSize {
        width: u32,
        height: u32,
        want_w: usize,
        want_h: usize,
    },
}

/// The depth camera's 2D image (any colour encoding) as grey levels on its depth image's
/// `width`×`height` grid.
pub fn texture_grey(image: &Image, width: usize, height: usize) -> Result<Vec<f32>, EvidenceError> {
    if (image.width as usize, image.height as usize) != (width, height) {
        return Err(EvidenceError::TextureSize {
            width: image.width,
            height: image.height,
            want_w: width,
            want_h: height,
        });
    }
    let what = "the depth camera's 2D image";
    let luma = ImageView::new(image)
        .and_then(|v| v.to_luma8())
        .map_err(|e| EvidenceError::Image(e, what))?;
    Ok(luma.as_raw().iter().map(|v| *v as f32).collect())
}

/// The ZED's evidence on the registered grid: grey views and stereo's matched disparities (NaN where
/// stereo did not match: its fills are no evidence).
pub struct ZedEvidence {
    pub left: Vec<f32>,
    pub right: Vec<f32>,
    pub stereo: Vec<f32>,
}

impl ZedEvidence {
    /// Validates the messages against a `width`×`height` registered grid. Stereo's disparity and
    /// sources cover the window of ZED-left its camera_info's roi says (the whole frame, or with `roi`
    /// a window of it); the ZED's views are whole frames.
    pub fn from_messages(m: &ZedMessages, width: usize, height: usize) -> Result<Self, EvidenceError> {
        let sized = |what: &'static str, image: &Image| {
            if (image.width as usize, image.height as usize) == (width, height) {
                Ok(())
            } else {
                Err(EvidenceError::Size {
                    what,
                    width: image.width,
                    height: image.height,
                    want_w: width,
                    want_h: height,
                })
            }
        };
        let grey = |what: &'static str, image: &Image| -> Result<Vec<f32>, EvidenceError> {
            sized(what, image)?;
            let view = ImageView::new(image).map_err(|e| EvidenceError::Image(e, what))?;
            let luma = view.to_luma8().map_err(|e| EvidenceError::Image(e, what))?;
            Ok(luma.as_raw().iter().map(|v| *v as f32).collect())
        };
        let (left, right) = (
            grey("the left image", &m.left)?,
            grey("the right image", &m.right)?,
        );
        let stereo_size = (m.disparity.image.width, m.disparity.image.height);
        let placed = Window::of_info(&m.stereo_info)?;
        let info = &m.stereo_info;
        let mismatch = || EvidenceError::StereoInfo {
            width: placed.width,
            height: placed.height,
            frame_w: info.width,
            frame_h: info.height,
            want_w: stereo_size.0,
            want_h: stereo_size.1,
            reg_w: width,
            reg_h: height,
        };
        if (info.width as usize, info.height as usize) != (width, height)
            || (placed.width, placed.height) != stereo_size
        {
            return Err(mismatch());
        }
        if (m.source.width, m.source.height) != stereo_size {
            return Err(EvidenceError::SourceSize {
                width: m.source.width,
                height: m.source.height,
                want_w: stereo_size.0,
                want_h: stereo_size.1,
            });
        }
        let values = m
            .disparity
            .values()
            .map_err(|e| EvidenceError::Image(e, "the stereo disparity"))?;
        if m.source.encoding != "mono8" {
            return Err(EvidenceError::SourceEncoding(m.source.encoding.clone()));
        }
        let source = ImageView::new(&m.source)
            .map_err(|e| EvidenceError::Image(e, "the stereo source image"))?
            .to_luma8()
            .map_err(|e| EvidenceError::Image(e, "the stereo source image"))?;
        let matched: Vec<f32> = values
            .as_raw()
            .iter()
            .zip(source.as_raw())
            .map(|(d, s)| {
                if *s == StereoSource::Matched as u8 {
                    *d
                } else {
                    f32::NAN
                }
            })
            .collect();
        let stereo = placed
            .place(&matched, width, height, f32::NAN)
            .ok_or_else(mismatch)?;
        Ok(ZedEvidence { left, right, stereo })
    }
}

/// Why a pair gave no estimate: the ZED messages do not fit the frame, or the alignment found none.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Evidence(#[from] EvidenceError),
    #[error(transparent)]
    Align(#[from] AlignError),
}

/// Checks a registered frame against the ZED messages paired with it and the depth camera's 2D image
/// as grey levels ([`texture_grey`]), when there is one (see [`crate::align`]).
pub fn check(
    frame: &Kept,
    zed: &ZedMessages,
    texture: Option<&[f32]>,
    params: &AlignParams,
) -> Result<Alignment, CheckError> {
    let reg = &frame.registration;
    let zed = ZedEvidence::from_messages(zed, reg.zed.width, reg.zed.height)?;
    Ok(check_evidence(frame, &zed, texture, params)?)
}

/// Checks a registered frame against the ZED's evidence (and the depth camera's 2D image).
pub fn check_evidence(
    frame: &Kept,
    zed: &ZedEvidence,
    texture: Option<&[f32]>,
    params: &AlignParams,
) -> Result<Alignment, AlignError> {
    let evidence = Evidence {
        registered: Some(&frame.disparity),
        stereo: Some(&zed.stereo),
        views: Some(Views {
            left: &zed.left,
            right: &zed.right,
        }),
        texture,
    };
    align(&frame.registration, &frame.depth, evidence, params)
}

/// The points a refinement step's image motion is measured on (every 16th depth pixel each way).
pub fn motion_probes(frame: &Kept) -> Vec<Point3<f64>> {
    depth_points(&frame.registration, &frame.depth, 16)
}

/// Index of the entry of `queue` whose stamp is nearest `stamp`, within `slop_ns`.
pub fn nearest<T>(
    queue: &VecDeque<T>,
    stamp: Time,
    slop_ns: i64,
    stamp_of: impl Fn(&T) -> Time,
) -> Option<usize> {
    queue
        .iter()
        .enumerate()
        .map(|(i, e)| (i, (stamp_of(e).as_nanos() - stamp.as_nanos()).abs()))
        .filter(|(_, gap)| *gap <= slop_ns)
        .min_by_key(|(_, gap)| *gap)
        .map(|(i, _)| i)
}

/// Pairs registered frames with the ZED messages nearest their exposure (the depth stamp minus
/// `depth_delay`: the Mech-Eye interface stamps at publish time, after capture and processing) within
/// `slop`: each is used once; unpaired ones wait (the other side may come later: stereo runs behind the
/// camera). Bounded: beyond `keep` frames the oldest is dropped; ZED messages are kept while a later
/// depth image may still pair with them (stamped within `depth_delay + slop + DEPTH_LATE` of the
/// newest), at least `keep` and at most `MAX_ZED_WAITING` sets.
pub struct Pairing {
    frames: VecDeque<Kept>,
    zed: VecDeque<ZedMessages>,
    slop_ns: i64,
    delay_ns: i64,
    keep: usize,
}

/// The most ZED message sets (each ~10 MB: two views, stereo's disparity and sources) kept waiting:
/// at the dense stereo rates measured (2–3 Hz on one core) they span 2.5–4 s.
pub const MAX_ZED_WAITING: usize = 8;

/// How much later than ZED messages of its stamp a depth image may reach the pairing (s): its
/// registration and the transport of ~9 MB.
pub const DEPTH_LATE: f64 = 1.0;

impl Pairing {
    pub fn new(slop: f64, depth_delay: f64, keep: usize) -> Self {
        Pairing {
            frames: VecDeque::new(),
            zed: VecDeque::new(),
            slop_ns: (slop * 1e9).round() as i64,
            delay_ns: (depth_delay * 1e9).round() as i64,
            keep: keep.clamp(1, MAX_ZED_WAITING),
        }
    }

    /// When the frame's depth was taken, as far as the ZED's stamps go.
    fn exposure(&self, frame: &Kept) -> Time {
        Time::from_nanos(frame.stamp.as_nanos() - self.delay_ns)
    }

    pub fn add_frame(&mut self, frame: Kept) -> Option<(Kept, ZedMessages)> {
        match nearest(&self.zed, self.exposure(&frame), self.slop_ns, ZedMessages::stamp) {
            Some(i) => Some((frame, self.zed.remove(i).expect("index found"))),
            None => {
                self.frames.push_back(frame);
                if self.frames.len() > self.keep {
                    self.frames.pop_front();
                }
                None
            }
        }
    }

    pub fn add_zed(&mut self, zed: ZedMessages) -> Option<(Kept, ZedMessages)> {
        match nearest(&self.frames, zed.stamp(), self.slop_ns, |f| self.exposure(f)) {
            Some(i) => Some((self.frames.remove(i).expect("index found"), zed)),
            None => {
                let newest = zed.stamp().as_nanos();
                self.zed.push_back(zed);
                let window = self.delay_ns + self.slop_ns + (DEPTH_LATE * 1e9) as i64;
                while self.zed.len() > MAX_ZED_WAITING
                    || (self.zed.len() > self.keep
                        && self
                            .zed
                            .front()
                            .is_some_and(|z| newest - z.stamp().as_nanos() > window))
                {
                    self.zed.pop_front();
                }
                None
            }
        }
    }
}

/// A pair ready to check, with the depth camera's 2D image of its stamp when there is one.
pub type Ready = (Kept, ZedMessages, Option<Image>);

/// The depth camera's 2D images for the checks. The Mech-Eye interface publishes a capture's depth
/// before its 2D image, so once the camera has sent 2D images a pair without one waits for it (one
/// pair at a time, until [`Textures::expired`] finds it older than `wait`, or the next pair comes); a
/// camera that sends none never makes a pair wait.
pub struct Textures {
    images: VecDeque<Image>,
    slop_ns: i64,
    wait: std::time::Duration,
    seen: bool,
    parked: Option<(Kept, ZedMessages, std::time::Instant)>,
}

impl Textures {
    /// Images within `slop` (s) of a depth image's stamp are its own.
    pub fn new(slop: f64, wait: std::time::Duration) -> Self {
        Textures {
            images: VecDeque::new(),
            slop_ns: (slop.max(0.0) * 1e9).round() as i64,
            wait,
            seen: false,
            parked: None,
        }
    }

    fn of(&self, stamp: Time) -> Option<Image> {
        nearest(&self.images, stamp, self.slop_ns, |i| i.header.stamp).map(|k| self.images[k].clone())
    }

    /// Whether the camera has sent 2D images (a check without one is then worth a warning).
    pub fn seen(&self) -> bool {
        self.seen
    }

    /// A pair is ready: what to check now (a pair parked before goes on without its image).
    pub fn pair(&mut self, (frame, zed): (Kept, ZedMessages), now: std::time::Instant) -> Vec<Ready> {
        let mut out: Vec<Ready> = self
            .parked
            .take()
            .map(|(f, z, _)| (f, z, None))
            .into_iter()
            .collect();
        match self.of(frame.stamp) {
            Some(image) => out.push((frame, zed, Some(image))),
            None if self.seen => self.parked = Some((frame, zed, now)),
            None => out.push((frame, zed, None)),
        }
        out
    }

    /// A 2D image came: the parked pair, when it is its own.
    pub fn image(&mut self, image: Image) -> Option<Ready> {
        self.seen = true;
        self.images.push_back(image);
        if self.images.len() > 2 {
            self.images.pop_front();
        }
        let stamp = self.parked.as_ref()?.0.stamp;
        let image = self.of(stamp)?;
        self.parked.take().map(|(f, z, _)| (f, z, Some(image)))
    }

    /// The parked pair, once it has waited `wait`: checked without an image.
    pub fn expired(&mut self, now: std::time::Instant) -> Option<Ready> {
        let (_, _, since) = self.parked.as_ref()?;
        (now.duration_since(*since) >= self.wait)
            .then(|| self.parked.take().map(|(f, z, _)| (f, z, None)))
            .flatten()
    }
}

/// What a check did, in words: why it gave no estimate, else what refinement did with it (`None`:
/// refinement off, "measured").
pub fn status<E: std::fmt::Display>(alignment: &Result<Alignment, E>, step: Option<&Step>) -> String {
    match (alignment, step) {
        (Err(why), _) => format!("no estimate: {why}"),
        (Ok(_), None) => "measured".to_string(),
        (Ok(_), Some(step)) => step.to_string(),
    }
}

/// The message reporting one check: `alignment` (or why there is none), what refinement did with it
/// (`None`: refinement off), the transform in use afterwards, and the check's cost.
pub fn check_message(
    header: Header,
    alignment: &Result<Alignment, CheckError>,
    step: Option<&Step>,
    transform: &Isometry3<f64>,
    seconds: f64,
) -> RegistrationCheck {
    let mut message = RegistrationCheck {
        header,
        measured: false,
        error_px: f64::NAN,
        refining: step.is_some(),
        status: status(alignment, step),
        transform: Transform::from_isometry(transform),
        seconds,
        ..Default::default()
    };
    if let Ok(a) = alignment {
        message.measured = true;
        message.error_px = a.error_px;
        message.points = a.points as u32;
        message.inliers = a.inliers as u32;
        message.median_residual = a.median_residual;
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DepthMetres, Pinhole, Registration};
    use plantstereo_msgs::image_view::mono8;

    #[test]
    fn a_pair_waits_for_its_2d_image_once_the_camera_sends_them() {
        use std::time::{Duration, Instant};
        let texture = |stamp_ms: i64| {
            mono8(
                Header::new(Time::from_nanos(stamp_ms * 1_000_000), "c"),
                4,
                4,
                vec![9; 16],
            )
        };
        let t0 = Instant::now();
        let mut textures = Textures::new(0.2, Duration::from_secs(1));
        // No 2D image ever: checked at once, without one.
        let ready = textures.pair((kept(100), zed(100, 0)), t0);
        assert_eq!(ready.len(), 1);
        assert!(ready[0].2.is_none());
        // The camera sends them: an image before its depth pairs at once.
        assert!(textures.image(texture(1000)).is_none());
        let ready = textures.pair((kept(1004), zed(1004, 0)), t0);
        assert_eq!(
            ready[0].2.as_ref().map(|i| i.header.stamp),
            Some(Time::from_nanos(1_000_000_000))
        );
        // A depth whose image comes after it waits, then gets it.
        assert!(textures.pair((kept(2000), zed(2000, 0)), t0).is_empty());
        let (frame, _, image) = textures.image(texture(2030)).expect("the parked pair");
        assert_eq!(
            (frame.stamp, image.unwrap().header.stamp),
            (Time::from_nanos(2_000_000_000), Time::from_nanos(2_030_000_000))
        );
        // An image that never comes: the pair goes on without it after the wait, or when the next pair comes.
        assert!(textures.pair((kept(3000), zed(3000, 0)), t0).is_empty());
        assert!(textures.expired(t0 + Duration::from_millis(500)).is_none());
        let (frame, _, image) = textures
            .expired(t0 + Duration::from_secs(1))
            .expect("waited long enough");
        assert_eq!(
            (frame.stamp, image.is_none()),
            (Time::from_nanos(3_000_000_000), true)
        );
        assert!(textures.pair((kept(4000), zed(4000, 0)), t0).is_empty());
        let ready = textures.pair((kept(5000), zed(5000, 0)), t0);
        assert_eq!(ready.len(), 1, "the earlier pair goes on, the new one waits");
        assert_eq!(
            (ready[0].0.stamp, ready[0].2.is_none()),
            (Time::from_nanos(4_000_000_000), true)
        );
        // Another capture's image (outside the slop) is not the parked pair's.
        assert!(textures.image(texture(5500)).is_none());
    }

    fn kept(stamp_ms: i64) -> Kept {
        let camera = Pinhole {
            fx: 100.0,
            fy: 100.0,
            cx: 2.0,
            cy: 2.0,
            width: 4,
            height: 4,
        };
        Kept {
            stamp: Time::from_nanos(stamp_ms * 1_000_000),
            zed_frame: "left".into(),
            depth_frame: "depth".into(),
            registration: Registration::new(camera, camera, Isometry3::identity(), 100.0, 0.1, 0.03),
            depth: DepthMetres {
                width: 4,
                height: 4,
                data: vec![1.0; 16],
            },
            disparity: vec![10.0; 16],
        }
    }

    fn zed(stamp_ms: i64, source: u8) -> ZedMessages {
        let header = Header::new(Time::from_nanos(stamp_ms * 1_000_000), "left");
        let grey = mono8(header.clone(), 4, 4, (0..16).collect());
        let values: Vec<f32> = (0..16).map(|k| k as f32).collect();
        let meta = plantstereo_msgs::stereo_msgs::DisparityMeta {
            f: 100.0,
            t: 0.1,
            min_disparity: 0.0,
            max_disparity: 16.0,
            delta_d: 0.0625,
        };
        let disparity = DisparityImage::from_map(header.clone(), 4, 4, &values, -1.0, meta);
        let stereo_info = CameraInfo {
            header: header.clone(),
            width: 4,
            height: 4,
            ..Default::default()
        };
        ZedMessages {
            left: grey.clone(),
            right: grey,
            disparity,
            source: mono8(header, 4, 4, vec![source; 16]),
            stereo_info,
        }
    }

    #[test]
    fn frames_pair_with_the_nearest_zed_stamp_within_the_slop_once() {
        let mut pairing = Pairing::new(0.010, 0.0, 2);
        // Stereo runs behind: the frame waits for its ZED messages.
        assert!(pairing.add_frame(kept(1004)).is_none());
        assert!(pairing.add_zed(zed(900, 1)).is_none(), "104 ms apart: no pair");
        let (frame, z) = pairing.add_zed(zed(1000, 1)).expect("4 ms apart");
        assert_eq!(
            (frame.stamp, z.stamp()),
            (Time::from_nanos(1_004_000_000), Time::from_nanos(1_000_000_000))
        );
        // Used once: the next frame near 1000 ms finds nothing but the 900 ms messages, too far.
        assert!(pairing.add_frame(kept(1003)).is_none());
        // The nearest of two within the slop.
        assert!(pairing.add_zed(zed(1995, 1)).is_none());
        assert!(pairing.add_zed(zed(2001, 1)).is_none());
        let (_, z) = pairing.add_frame(kept(2003)).expect("within 10 ms");
        assert_eq!(z.stamp(), Time::from_nanos(2_001_000_000));
        // Bounded: of three waiting frames the oldest is dropped.
        let mut pairing = Pairing::new(0.010, 0.0, 2);
        for t in [3000, 4000, 5000] {
            assert!(pairing.add_frame(kept(t)).is_none());
        }
        assert!(pairing.add_zed(zed(3000, 1)).is_none(), "dropped");
        assert!(pairing.add_zed(zed(4000, 1)).is_some());
    }

    #[test]
    fn a_depth_stamped_at_publish_time_pairs_with_the_zed_frame_of_its_exposure() {
        // The depth camera's stamps lag its exposure by 0.5 s; stereo's sets come at 4 Hz.
        let mut pairing = Pairing::new(0.1, 0.5, 2);
        for t in [1000, 1250, 1500, 1750] {
            assert!(pairing.add_zed(zed(t, 1)).is_none());
        }
        // Exposed at 1000 ms, stamped 1520 ms: the 1000 ms set, though three came after it.
        let (frame, z) = pairing.add_frame(kept(1520)).expect("the set of its exposure");
        assert_eq!(
            (frame.stamp, z.stamp()),
            (Time::from_nanos(1_520_000_000), Time::from_nanos(1_000_000_000))
        );
        // A depth image stamped before its ZED set came (stereo behind) waits for it.
        assert!(pairing.add_frame(kept(2510)).is_none());
        let (_, z) = pairing.add_zed(zed(2000, 1)).expect("exposed at 2010 ms");
        assert_eq!(z.stamp(), Time::from_nanos(2_000_000_000));
        // Sets stamped more than delay + slop + DEPTH_LATE (1.6 s) before the newest are dropped: no
        // later depth image pairs with them.
        assert!(pairing.add_zed(zed(2250, 1)).is_none());
        assert!(pairing.add_zed(zed(3400, 1)).is_none());
        assert!(pairing.add_frame(kept(1750 + 500)).is_none(), "1750 ms is gone");
        assert!(pairing.add_frame(kept(2250 + 500)).is_some(), "2250 ms is kept");
        // ... and at most MAX_ZED_WAITING are kept, however long the delay.
        let mut pairing = Pairing::new(0.01, 60.0, 2);
        for k in 0..(MAX_ZED_WAITING as i64 + 3) {
            assert!(pairing.add_zed(zed(1000 + 100 * k, 1)).is_none());
        }
        assert_eq!(pairing.zed.len(), MAX_ZED_WAITING);
        assert!(
            pairing.add_frame(kept(61_000 + 200)).is_none(),
            "the oldest went first"
        );
        assert!(pairing.add_frame(kept(61_000 + 300)).is_some());
    }

    #[test]
    fn evidence_keeps_matched_disparities_and_names_what_does_not_fit() {
        let e = ZedEvidence::from_messages(&zed(0, 1), 4, 4).unwrap();
        assert_eq!(e.stereo[5], 5.0);
        assert_eq!(e.left[7], 7.0);
        let filled = ZedEvidence::from_messages(&zed(0, StereoSource::Interpolated as u8), 4, 4).unwrap();
        assert!(filled.stereo.iter().all(|d| d.is_nan()), "fills are no evidence");
        let err = ZedEvidence::from_messages(&zed(0, 1), 5, 4)
            .err()
            .unwrap()
            .to_string();
        assert_eq!(err, "the left image is 4×4, the registered disparity 5×4");
        let mut m = zed(0, 1);
        m.source.encoding = "mono16".into();
        m.source.step = 8;
        m.source.data = vec![0; 32];
        let err = ZedEvidence::from_messages(&m, 4, 4).err().unwrap().to_string();
        assert!(err.contains("mono16: expected mono8"), "{err}");
        // Stereo over a window (roi): its values land at the frame pixels its camera_info says.
        let mut frame = zed(0, 1);
        frame.left = mono8(frame.left.header.clone(), 6, 5, (0..30).collect());
        frame.right = frame.left.clone();
        let window = Window {
            x: 1,
            y: 1,
            width: 4,
            height: 4,
        };
        let whole = CameraInfo {
            width: 6,
            height: 5,
            ..Default::default()
        };
        frame.stereo_info = window.crop_info(&whole).unwrap();
        let e = ZedEvidence::from_messages(&frame, 6, 5).unwrap();
        let at = |x: usize, y: usize| e.stereo[y * 6 + x];
        assert_eq!((at(1, 1), at(2, 1), at(1, 2), at(4, 4)), (0.0, 1.0, 4.0, 15.0));
        assert!(at(0, 0).is_nan() && at(5, 4).is_nan() && at(0, 1).is_nan());
        frame.stereo_info = Window { x: 0, ..window }.crop_info(&whole).unwrap();
        let e = ZedEvidence::from_messages(&frame, 6, 5).unwrap();
        assert_eq!(
            e.stereo[6], 0.0,
            "the window its camera_info says, whatever it is"
        );
        frame.stereo_info = Window { width: 3, ..window }.crop_info(&whole).unwrap();
        let err = ZedEvidence::from_messages(&frame, 6, 5)
            .err()
            .unwrap()
            .to_string();
        assert_eq!(
            err,
            "the stereo camera_info describes a 3×4 window of a 6×5 frame, the stereo disparity is 4×4 \
             and the registered disparity 6×5"
        );
        frame.stereo_info = window.crop_info(&whole).unwrap();
        frame.stereo_info.roi.x_offset = 5;
        let err = ZedEvidence::from_messages(&frame, 6, 5)
            .err()
            .unwrap()
            .to_string();
        assert!(err.starts_with("the stereo camera_info: "), "{err}");
        frame.stereo_info = window.crop_info(&whole).unwrap();
        frame.source = mono8(frame.left.header.clone(), 3, 4, vec![1; 12]);
        let err = ZedEvidence::from_messages(&frame, 6, 5)
            .err()
            .unwrap()
            .to_string();
        assert_eq!(err, "the stereo source image is 3×4, the stereo disparity 4×4");
    }

    #[test]
    fn the_message_says_what_the_frame_did() {
        let t = Isometry3::translation(0.1, 0.0, 0.0);
        let failed = Err(CheckError::Align(AlignError::FewPoints {
            found: 3,
            needed: 2000,
        }));
        let none = check_message(Header::default(), &failed, None, &t, 0.1);
        assert!(!none.measured && none.error_px.is_nan());
        assert!(
            none.status.starts_with("no estimate: only 3 depth points"),
            "{}",
            none.status
        );
        assert_eq!(none.transform.translation.x, 0.1);
        let a = Alignment {
            transform: t,
            error_px: 1.25,
            points: 100,
            inliers: 80,
            median_residual: 0.02,
            stereo_offset: None,
            photometric: true,
            iterations: 3,
        };
        let moved = check_message(Header::default(), &Ok(a), Some(&Step::Moved(0.5)), &t, 0.2);
        assert!(moved.measured && moved.refining);
        assert_eq!((moved.error_px, moved.points, moved.inliers), (1.25, 100, 80));
        assert_eq!(moved.status, "moved 0.50 px");
    }
}

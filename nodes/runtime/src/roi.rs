//! The `roi` parameter of the register, stereo and cloud nodes: which window of the ZED-left frame they
//! match and publish. `auto` is the paper's crop made online: where the depth camera's pixels land.
//!
//! Contract: with `auto` the register node decides the window of each frame and publishes it as the
//! `roi` of its camera_info; stereo follows ([`Follow`]). The window is [`footprint_window`], the
//! bounding rectangle of the frame's registered pixels on ZED-left, or, when the frame registered
//! none, [`auto_window`], the bounding rectangle of the depth camera's view frustum between
//! `min_depth` and `max_depth`. Either is padded by [`PAD`] px for the matchers' windows, aligned to
//! [`ALIGN`] px and clipped to the frame. The window holds no disparity margin: a left pixel's match
//! lies up to the largest searched disparity to its left in the right image, and stereo reaches for it
//! there (`plantstereo_stereo::region`), so the matched area is the window's. Every node publishes what
//! it computed over the window as image_proc publishes a crop ([`plantstereo_msgs::roi`]), and reads a
//! crop the same way.

use nalgebra::{Isometry3, Point3};
use plantstereo_msgs::camera_model::Pinhole;
use plantstereo_msgs::roi::Window;
use serde::{Deserialize, Deserializer};

/// Pixels added around the frustum's rectangle: the matchers' aggregation and census windows.
pub const PAD: u32 = 8;
/// Window corners and sizes are multiples of this (SIMD-friendly rows, stable under small pose updates).
pub const ALIGN: u32 = 16;

/// The `roi` parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Roi {
    /// Where the depth camera looks ([`auto_window`]); the whole frame while that is unknown.
    #[default]
    Auto,
    /// The whole frame.
    Full,
    /// A window of the ZED-left frame: `[x, y, width, height]`.
    Window(Window),
}

impl<'de> Deserialize<'de> for Roi {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Name(String),
            Rect(Vec<i64>),
        }
        let expected = "expected auto, full or [x, y, width, height] in ZED-left pixels";
        match Raw::deserialize(d).map_err(|_| serde::de::Error::custom(expected))? {
            Raw::Name(name) if name == "auto" => Ok(Roi::Auto),
            Raw::Name(name) if name == "full" => Ok(Roi::Full),
            Raw::Name(name) => Err(serde::de::Error::custom(format!("'{name}': {expected}"))),
            Raw::Rect(v) => {
                let fields: Option<Vec<u32>> = v.iter().map(|&x| u32::try_from(x).ok()).collect();
                match fields.as_deref() {
                    Some(&[x, y, width, height]) if width > 0 && height > 0 => {
                        Ok(Roi::Window(Window { x, y, width, height }))
                    }
                    _ => Err(serde::de::Error::custom(format!(
                        "{v:?}: {expected} (four values ≥ 0, width and height ≥ 1)"
                    ))),
                }
            }
        }
    }
}

impl Roi {
    /// The window of a `width`×`height` frame this setting picks, given the auto window if known;
    /// an explicit window must fit the frame.
    pub fn window(&self, width: u32, height: u32, auto: Option<Window>) -> Result<Window, String> {
        match self {
            Roi::Auto => Ok(auto.unwrap_or(Window::full(width, height))),
            Roi::Full => Ok(Window::full(width, height)),
            Roi::Window(w) => w
                .check(width, height)
                .map_err(|e| format!("parameter roi: {e} (the ZED-left frame)")),
        }
    }
}

/// A node's `roi` when another node decides `auto`: the register node computes where the depth camera
/// looks (it has the depth camera's camera_info and pose) and publishes it as the `roi` of
/// `/plantstereo/registered/camera_info`; stereo follows it, so both cut their outputs alike.
#[derive(Debug, Clone)]
pub struct Follow {
    roi: Roi,
    /// The followed window and the size of the frame it is a window of.
    followed: Option<((u32, u32), Window)>,
    said_full: bool,
}

impl Follow {
    pub fn new(roi: Roi) -> Self {
        Follow {
            roi,
            followed: None,
            said_full: false,
        }
    }

    /// Takes the window of a camera_info from the node that decides (ignored when malformed).
    pub fn follow(&mut self, info: &plantstereo_msgs::sensor_msgs::CameraInfo) {
        if let Ok(window) = Window::of_info(info) {
            self.followed = Some(((info.width, info.height), window));
        }
    }

    /// The window of a `width`×`height` frame to use now, and once, when `auto` has nothing to follow
    /// yet, a note saying the whole frame is used.
    pub fn window(&mut self, width: u32, height: u32) -> Result<(Window, Option<&'static str>), String> {
        let auto = self
            .followed
            .and_then(|(size, window)| (size == (width, height)).then_some(window));
        let window = self.roi.window(width, height, auto)?;
        let note = (self.roi == Roi::Auto && auto.is_none() && !std::mem::replace(&mut self.said_full, true)).then_some(
            "roi auto: no registered camera_info for this frame size yet (where the depth camera looks is unknown): using the whole frame until one comes",
        );
        Ok((window, note))
    }
}

/// Camera_infos kept by the size of the image they describe (their window's): a disparity cut to a
/// window is read with the camera_info published with it (the same stamp and size) while that is among
/// the recent ones, else with the newest of its size; a whole frame with the driver's.
#[derive(Debug, Clone, Default)]
pub struct BySize {
    /// The newest of each size, newest first.
    infos: Vec<plantstereo_msgs::sensor_msgs::CameraInfo>,
    /// The last [`Self::RECENT`] kept, newest last.
    recent: std::collections::VecDeque<plantstereo_msgs::sensor_msgs::CameraInfo>,
}

impl BySize {
    /// Sizes kept at most (the driver's frame, a window or two while the window changes).
    const KEPT: usize = 4;
    /// Camera_infos kept by stamp: a second of two topics at 15 Hz.
    const RECENT: usize = 32;

    /// Keeps a camera_info, replacing the one of its size (malformed ones are not kept).
    pub fn keep(&mut self, info: plantstereo_msgs::sensor_msgs::CameraInfo) {
        let Ok(window) = Window::of_info(&info) else {
            return;
        };
        let size = (window.width, window.height);
        self.infos
            .retain(|i| Window::of_info(i).is_ok_and(|w| (w.width, w.height) != size));
        self.infos.insert(0, info.clone());
        self.infos.truncate(Self::KEPT);
        if self.recent.len() == Self::RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(info);
    }

    /// The newest camera_info of a `width`×`height` image.
    pub fn of_size(&self, width: u32, height: u32) -> Option<&plantstereo_msgs::sensor_msgs::CameraInfo> {
        self.infos
            .iter()
            .find(|i| Window::of_info(i).is_ok_and(|w| (w.width, w.height) == (width, height)))
    }

    /// The camera_info of a `width`×`height` image stamped `stamp`: the one published with it (same
    /// stamp and size) when kept, else the newest of its size.
    pub fn of_image(
        &self,
        stamp: plantstereo_msgs::builtin_interfaces::Time,
        width: u32,
        height: u32,
    ) -> Option<&plantstereo_msgs::sensor_msgs::CameraInfo> {
        self.published_with(stamp, width, height)
            .or_else(|| self.of_size(width, height))
    }

    /// The camera_info published with a `width`×`height` image stamped `stamp` (same stamp and size),
    /// when it is among the recent ones.
    pub fn published_with(
        &self,
        stamp: plantstereo_msgs::builtin_interfaces::Time,
        width: u32,
        height: u32,
    ) -> Option<&plantstereo_msgs::sensor_msgs::CameraInfo> {
        self.recent.iter().rev().find(|i| {
            i.header.stamp == stamp
                && Window::of_info(i).is_ok_and(|w| (w.width, w.height) == (width, height))
        })
    }

    /// Whether a `width`×`height` image stamped `stamp` is placed without guessing: its own camera_info
    /// is kept, or it is the whole frame of a kept camera_info.
    pub fn places(&self, stamp: plantstereo_msgs::builtin_interfaces::Time, width: u32, height: u32) -> bool {
        self.published_with(stamp, width, height).is_some() || self.whole(width, height).is_some()
    }

    /// Where a `width`×`height` image lies in its frame: the window of the newest camera_info of that
    /// size, or the whole frame when a kept camera_info's frame is that size.
    pub fn window_of(&self, width: u32, height: u32) -> Option<Window> {
        self.of_size(width, height)
            .and_then(|i| Window::of_info(i).ok())
            .or_else(|| self.whole(width, height))
    }

    /// Where a `width`×`height` image stamped `stamp` lies in its frame ([`Self::of_image`]'s window, or
    /// the whole frame when a kept camera_info's frame is that size).
    pub fn window_of_image(
        &self,
        stamp: plantstereo_msgs::builtin_interfaces::Time,
        width: u32,
        height: u32,
    ) -> Option<Window> {
        self.of_image(stamp, width, height)
            .and_then(|i| Window::of_info(i).ok())
            .or_else(|| self.whole(width, height))
    }

    fn whole(&self, width: u32, height: u32) -> Option<Window> {
        self.infos
            .iter()
            .any(|i| (i.width, i.height) == (width, height))
            .then_some(Window::full(width, height))
    }

    pub fn is_empty(&self) -> bool {
        self.infos.is_empty()
    }
}

/// Messages cut to a window that wait for the camera_info published with them (their stamp and size),
/// which travels on its own topic and may come later: a consumer that must not guess a window (a
/// recorder, which writes what it is given) holds them here, in arrival order, and takes each back once
/// [`BySize`] has its camera_info.
///
/// Contract: [`Self::hold`] keeps at most `capacity` messages (the oldest beyond it comes back to the
/// caller, who decides: write it with the newest window of its size, or report it); [`Self::release`]
/// gives back, in arrival order, every held message whose own camera_info has come; [`Self::drain`]
/// gives back the rest (at shutdown). Nothing is dropped silently.
#[derive(Debug)]
pub struct AwaitingWindow<T> {
    held: std::collections::VecDeque<(plantstereo_msgs::builtin_interfaces::Time, u32, u32, T)>,
    capacity: usize,
}

impl<T> AwaitingWindow<T> {
    pub fn new(capacity: usize) -> Self {
        AwaitingWindow {
            held: std::collections::VecDeque::new(),
            capacity: capacity.max(1),
        }
    }

    /// Holds a message until its camera_info comes; the oldest one held when there is no room.
    pub fn hold(
        &mut self,
        stamp: plantstereo_msgs::builtin_interfaces::Time,
        width: u32,
        height: u32,
        message: T,
    ) -> Option<T> {
        self.held.push_back((stamp, width, height, message));
        (self.held.len() > self.capacity)
            .then(|| self.held.pop_front().map(|(_, _, _, m)| m))
            .flatten()
    }

    /// The held messages `windows` now places, in arrival order.
    pub fn release(&mut self, windows: &BySize) -> Vec<T> {
        let mut out = Vec::new();
        let mut kept = std::collections::VecDeque::new();
        for (stamp, w, h, m) in std::mem::take(&mut self.held) {
            if windows.places(stamp, w, h) {
                out.push(m);
            } else {
                kept.push_back((stamp, w, h, m));
            }
        }
        self.held = kept;
        out
    }

    /// Every message still held, in arrival order.
    pub fn drain(&mut self) -> Vec<T> {
        self.held.drain(..).map(|(_, _, _, m)| m).collect()
    }

    pub fn len(&self) -> usize {
        self.held.len()
    }

    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }
}

/// The window of ZED-left where the depth camera looks over its working range (see the module's
/// contract). `left` is the ZED left camera of the frame to cut (its own pixels), `depth_to_left` the
/// depth camera's pose in the ZED-left optical frame. The frustum between two depths is the convex hull
/// of its eight corners, and a pinhole maps it to the convex hull of their images: every pixel the
/// depth camera can see in range lands inside.
pub fn auto_window(
    left: &Pinhole,
    depth: &Pinhole,
    depth_to_left: &Isometry3<f64>,
    (min_depth, max_depth): (f64, f64),
) -> Option<Window> {
    if !(min_depth > 0.0 && max_depth >= min_depth && max_depth.is_finite()) {
        return None;
    }
    let (dw, dh) = (depth.width as f64, depth.height as f64);
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for z in [min_depth, max_depth] {
        for (u, v) in [
            (-0.5, -0.5),
            (dw - 0.5, -0.5),
            (-0.5, dh - 0.5),
            (dw - 0.5, dh - 0.5),
        ] {
            let in_depth = Point3::new((u - depth.cx) * z / depth.fx, (v - depth.cy) * z / depth.fy, z);
            let (x, y, _) = left.project(&(depth_to_left * in_depth))?;
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    padded(lo, hi, left.width as u32, left.height as u32)
}

/// The window of a `width`×`height` frame where a registered disparity (row-major, NaN where empty)
/// has values: where this frame's depth pixels landed, padded and aligned (see the module's contract);
/// `None` when it has none.
pub fn footprint_window(disparity: &[f32], width: u32, height: u32) -> Option<Window> {
    let (w, h) = (width as usize, height as usize);
    if w == 0 || disparity.len() != w * h {
        return None;
    }
    let mut lo = (usize::MAX, usize::MAX);
    let mut hi = (0, 0);
    for (y, row) in disparity.chunks_exact(w).enumerate() {
        let Some(first) = row.iter().position(|d| d.is_finite()) else {
            continue;
        };
        let last = row.iter().rposition(|d| d.is_finite()).unwrap_or(first);
        lo = (lo.0.min(first), lo.1.min(y));
        hi = (hi.0.max(last), y);
    }
    if lo.0 == usize::MAX {
        return None;
    }
    // Pixel x covers [x − ½, x + ½].
    let (first, last) = ((lo.0 as f64, lo.1 as f64), (hi.0 as f64, hi.1 as f64));
    padded(
        (first.0 - 0.5, first.1 - 0.5),
        (last.0 + 0.5, last.1 + 0.5),
        width,
        height,
    )
}

/// The auto window of a frame whose predecessor's was `previous`, when this frame needs `needed`: the
/// previous one while it holds all that is needed and is not much larger (`needed` at least
/// [`STEADY_SHARE`] of its area), so the window, and with it every output's size, stays put while the
/// plants move within it; else `needed`.
pub fn steady(previous: Option<Window>, needed: Window) -> Window {
    match previous {
        Some(p)
            if p.intersection(&needed) == Some(needed)
                && needed.area() as f64 >= STEADY_SHARE * p.area() as f64 =>
        {
            p
        }
        _ => needed,
    }
}

/// The least share of the kept window's area a new frame's window may need before the window shrinks
/// to it ([`steady`]).
pub const STEADY_SHARE: f64 = 0.8;

/// The rectangle from `lo` to `hi` (pixel coordinates, centres at integers) padded by [`PAD`], aligned
/// to [`ALIGN`] and clipped to a `width`×`height` frame; `None` when it misses the frame.
fn padded(lo: (f64, f64), hi: (f64, f64), width: u32, height: u32) -> Option<Window> {
    let pad = PAD as f64;
    // Pixel x's area is [x − ½, x + ½]: the first pixel a rectangle edge e covers is round(e).
    let (x0, y0) = (lo.0 + 0.5 - pad, lo.1 + 0.5 - pad);
    let (x1, y1) = (hi.0 + 0.5 + pad, hi.1 + 0.5 + pad);
    let (w, h) = (width as f64, height as f64);
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite())
        || x1 <= 0.0
        || y1 <= 0.0
        || x0 >= w
        || y0 >= h
    {
        return None;
    }
    let align = ALIGN as f64;
    let down = |x: f64| ((x / align).floor() * align).max(0.0);
    let up = |x: f64, limit: f64| ((x / align).ceil() * align).min(limit);
    let (x0, y0, x1, y1) = (down(x0), down(y0), up(x1, w), up(y1, h));
    (x1 > x0 && y1 > y0).then_some(Window {
        x: x0 as u32,
        y: y0 as u32,
        width: (x1 - x0) as u32,
        height: (y1 - y0) as u32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn pinhole(width: usize, height: usize, f: f64, cx: f64, cy: f64) -> Pinhole {
        Pinhole {
            fx: f,
            fy: f,
            cx,
            cy,
            width,
            height,
        }
    }

    fn zed(width: usize, height: usize, f: f64) -> Pinhole {
        pinhole(width, height, f, width as f64 / 2.0, height as f64 / 2.0)
    }

    fn mech() -> Pinhole {
        pinhole(1920, 1200, 2735.0, 965.0, 622.0)
    }

    fn back_project(c: &Pinhole, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new((u - c.cx) * z / c.fx, (v - c.cy) * z / c.fy, z)
    }

    fn pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.037, -0.055, -0.024),
            UnitQuaternion::from_euler_angles(0.02, -0.14, 0.02),
        )
    }

    #[test]
    fn the_window_holds_every_pixel_the_depth_camera_sees() {
        let left = zed(2208, 1242, 1384.4);
        let (depth, iso) = (mech(), pose());
        let w = auto_window(&left, &depth, &iso, (0.5, 1.0)).unwrap();
        assert_eq!((w.x % ALIGN, w.y % ALIGN), (0, 0));
        assert!(w.x + w.width <= 2208 && w.y + w.height <= 1242);
        // The depth camera's 972×607 px of view at HD2K, widened by the rotation's keystone and moved by
        // parallax over 0.5–1 m: about a third of the frame, no disparity margin.
        assert!(w.area() * 3 < 2208 * 1242, "{w}");
        assert!(w.width < 972 + 200 && w.height < 607 + 220, "{w}");
        // Every depth pixel at every depth in range lands inside.
        for z in [0.5, 0.6, 0.75, 0.9, 1.0] {
            for u in (0..1920).step_by(60).chain([1919]) {
                for v in (0..1200).step_by(60).chain([1199]) {
                    let p = iso * back_project(&depth, u as f64, v as f64, z);
                    let (x, y, _) = left.project(&p).unwrap();
                    let (x, y) = ((x + 0.5).floor(), (y + 0.5).floor());
                    assert!(
                        x >= w.x as f64
                            && x < (w.x + w.width) as f64
                            && y >= w.y as f64
                            && y < (w.y + w.height) as f64,
                        "({u}, {v}) at {z} m → ({x}, {y}), {w}"
                    );
                }
            }
        }
        // Half the resolution: half the window, give or take the alignment.
        let half = auto_window(&zed(1104, 621, 692.2), &depth, &iso, (0.5, 1.0)).unwrap();
        assert!(
            (half.width as f64 - w.width as f64 / 2.0).abs() <= ALIGN as f64 * 1.5,
            "{half} vs {w}"
        );
        // A narrower range: a smaller window inside.
        let near = auto_window(&left, &depth, &iso, (0.7, 0.8)).unwrap();
        assert!(
            near.area() < w.area() && near.intersection(&w) == Some(near),
            "{near} in {w}"
        );
    }

    #[test]
    fn the_footprint_is_where_the_registered_pixels_are() {
        let (width, height) = (200u32, 100u32);
        let mut d = vec![f32::NAN; 200 * 100];
        assert_eq!(footprint_window(&d, width, height), None);
        assert_eq!(footprint_window(&d[1..], width, height), None, "wrong length");
        // Pixels at columns 40..=129 of rows 30..=59: padded by 8, out to 16s.
        for y in 30..60 {
            for x in 40..130 {
                d[y * 200 + x] = 50.0;
            }
        }
        let w = footprint_window(&d, width, height).unwrap();
        assert_eq!((w.x, w.y, w.width, w.height), (32, 16, 112, 64), "{w}");
        // One stray pixel at the frame's corner widens it to there, clipped to the frame.
        d[99 * 200 + 199] = 10.0;
        let w = footprint_window(&d, width, height).unwrap();
        assert_eq!(
            (w.x, w.y, w.x + w.width, w.y + w.height),
            (32, 16, 200, 100),
            "{w}"
        );
        d[0] = f32::INFINITY;
        assert_eq!(footprint_window(&d, width, height), Some(w), "±∞ is no value");
    }

    #[test]
    fn the_window_stays_while_what_is_needed_fits_it() {
        let kept = Window {
            x: 96,
            y: 48,
            width: 512,
            height: 320,
        };
        assert_eq!(steady(None, kept), kept);
        let moved = Window { x: 112, ..kept };
        let inside = Window {
            x: 112,
            width: 480,
            ..kept
        };
        assert_eq!(steady(Some(kept), inside), kept, "inside and 94 % of it: kept");
        assert_eq!(steady(Some(kept), moved), moved, "sticks out: the new one");
        let small = Window {
            width: 384,
            height: 320,
            ..kept
        };
        assert_eq!(steady(Some(kept), small), small, "75 % of it: shrinks");
    }

    #[test]
    fn nothing_in_view_is_none_and_the_frame_clips() {
        let left = zed(1104, 621, 692.2);
        let depth = mech();
        let behind = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
        );
        assert_eq!(auto_window(&left, &depth, &behind, (0.5, 1.0)), None);
        let aside = Isometry3::translation(5.0, 0.0, 0.0);
        assert_eq!(auto_window(&left, &depth, &aside, (0.5, 1.0)), None);
        assert_eq!(auto_window(&left, &depth, &pose(), (0.0, 1.0)), None);
        assert_eq!(auto_window(&left, &depth, &pose(), (1.0, f64::NAN)), None);
        // A depth camera wider than the ZED: the window is the whole frame.
        let wide = pinhole(1920, 1200, 300.0, 960.0, 600.0);
        let all = auto_window(&left, &wide, &Isometry3::identity(), (0.5, 1.0)).unwrap();
        assert_eq!(all, Window::full(1104, 621));
    }

    #[test]
    fn followers_take_the_window_of_the_deciding_node() {
        let window = Window {
            x: 96,
            y: 48,
            width: 512,
            height: 320,
        };
        let full = plantstereo_msgs::sensor_msgs::CameraInfo {
            width: 1104,
            height: 621,
            ..Default::default()
        };
        let mut follow = Follow::new(Roi::Auto);
        // Nothing to follow: the whole frame, said once.
        let (w, note) = follow.window(1104, 621).unwrap();
        assert_eq!(w, Window::full(1104, 621));
        assert!(note.unwrap().contains("using the whole frame"));
        assert_eq!(follow.window(1104, 621).unwrap().1, None);
        follow.follow(&window.crop_info(&full).unwrap());
        assert_eq!(follow.window(1104, 621).unwrap(), (window, None));
        // A window of another frame size does not apply; a malformed camera_info changes nothing.
        assert_eq!(follow.window(2208, 1242).unwrap().0, Window::full(2208, 1242));
        let mut bad = window.crop_info(&full).unwrap();
        bad.roi.x_offset = 1000;
        follow.follow(&bad);
        assert_eq!(follow.window(1104, 621).unwrap().0, window);
        // full and explicit windows ignore what is followed.
        let mut whole = Follow::new(Roi::Full);
        whole.follow(&window.crop_info(&full).unwrap());
        assert_eq!(whole.window(1104, 621).unwrap(), (Window::full(1104, 621), None));
        let mine = Window { x: 0, ..window };
        assert_eq!(Follow::new(Roi::Window(mine)).window(1104, 621).unwrap().0, mine);
        assert!(Follow::new(Roi::Window(mine)).window(300, 200).is_err());
    }

    #[test]
    fn camera_infos_are_found_by_the_size_they_describe() {
        let full = plantstereo_msgs::sensor_msgs::CameraInfo {
            width: 1104,
            height: 621,
            ..Default::default()
        };
        let window = |x, width| Window {
            x,
            y: 16,
            width,
            height: 320,
        };
        let mut infos = BySize::default();
        assert!(infos.is_empty() && infos.of_size(1104, 621).is_none());
        infos.keep(full.clone());
        infos.keep(window(32, 512).crop_info(&full).unwrap());
        assert_eq!(infos.of_size(1104, 621), Some(&full));
        assert_eq!(infos.of_size(512, 320).unwrap().roi.x_offset, 32);
        // The newest of a size wins; other sizes stay; malformed ones are not kept.
        infos.keep(window(48, 512).crop_info(&full).unwrap());
        assert_eq!(infos.of_size(512, 320).unwrap().roi.x_offset, 48);
        assert_eq!(infos.of_size(1104, 621), Some(&full));
        let mut bad = window(48, 512).crop_info(&full).unwrap();
        bad.roi.x_offset = 900;
        infos.keep(bad);
        assert_eq!(infos.of_size(512, 320).unwrap().roi.x_offset, 48);
        for width in [16, 32, 64, 128, 256] {
            infos.keep(window(0, width).crop_info(&full).unwrap());
        }
        assert!(
            infos.of_size(1104, 621).is_none(),
            "at most {} sizes",
            BySize::KEPT
        );
        assert!(infos.of_size(256, 320).is_some());
        // Where an image lies: its window, or the whole frame the kept windows are of.
        assert_eq!(infos.window_of(256, 320), Some(window(0, 256)));
        assert_eq!(infos.window_of(1104, 621), Some(Window::full(1104, 621)));
        assert_eq!(infos.window_of(100, 100), None);
    }

    /// The camera_info of a 1104×621 frame.
    fn frame_info() -> plantstereo_msgs::sensor_msgs::CameraInfo {
        plantstereo_msgs::sensor_msgs::CameraInfo {
            width: 1104,
            height: 621,
            ..Default::default()
        }
    }

    /// The camera_info of its 512×320 window at (x, 16), stamped `sec`.
    fn window_info(
        full: &plantstereo_msgs::sensor_msgs::CameraInfo,
        sec: i32,
        x: u32,
    ) -> plantstereo_msgs::sensor_msgs::CameraInfo {
        let mut i = Window {
            x,
            y: 16,
            width: 512,
            height: 320,
        }
        .crop_info(full)
        .unwrap();
        i.header.stamp = plantstereo_msgs::builtin_interfaces::Time { sec, nanosec: 0 };
        i
    }

    #[test]
    fn an_image_is_read_with_the_camera_info_of_its_stamp() {
        use plantstereo_msgs::builtin_interfaces::Time;
        let full = frame_info();
        let stamped = |sec, x| window_info(&full, sec, x);
        let mut infos = BySize::default();
        infos.keep(full.clone());
        infos.keep(stamped(1, 32));
        infos.keep(stamped(2, 48));
        // Same size, other offsets: each image its own window; an unknown stamp the newest.
        let at = |infos: &BySize, sec| {
            infos
                .window_of_image(Time { sec, nanosec: 0 }, 512, 320)
                .map(|w| w.x)
        };
        assert_eq!(
            (at(&infos, 1), at(&infos, 2), at(&infos, 9)),
            (Some(32), Some(48), Some(48))
        );
        assert_eq!(
            infos.window_of_image(Time::default(), 1104, 621),
            Some(Window::full(1104, 621))
        );
        assert_eq!(infos.window_of_image(Time::default(), 100, 100), None);
        // Only the recent ones are kept by stamp.
        for sec in 10..10 + BySize::RECENT as i32 {
            infos.keep(stamped(sec, 64));
        }
        assert_eq!(at(&infos, 1), Some(64), "forgotten: the newest of its size");
    }

    #[test]
    fn windowed_messages_wait_for_their_own_camera_info_in_order() {
        use plantstereo_msgs::builtin_interfaces::Time;
        let full = frame_info();
        let stamped = |sec, x| window_info(&full, sec, x);
        let t = |sec| Time { sec, nanosec: 0 };
        let mut windows = BySize::default();
        let mut held = AwaitingWindow::new(3);
        // A window of the same size at another stamp does not place it: its own camera_info does.
        windows.keep(stamped(1, 32));
        assert!(!windows.places(t(2), 512, 320));
        assert!(held.hold(t(2), 512, 320, "a").is_none());
        assert!(held.hold(t(3), 512, 320, "b").is_none());
        assert!(held.hold(t(4), 512, 320, "c").is_none());
        assert_eq!(held.release(&windows), Vec::<&str>::new());
        windows.keep(stamped(3, 48));
        assert_eq!(held.release(&windows), ["b"]);
        windows.keep(stamped(2, 40));
        assert_eq!(held.release(&windows), ["a"]);
        // Full: the oldest comes back to the caller; the rest at shutdown, in order.
        assert!(held.hold(t(5), 512, 320, "d").is_none());
        assert!(held.hold(t(6), 512, 320, "e").is_none());
        assert_eq!(held.hold(t(7), 512, 320, "f"), Some("c"));
        assert_eq!(held.len(), 3);
        assert_eq!(held.drain(), ["d", "e", "f"]);
        assert!(held.is_empty());
        // A whole frame of a kept camera_info's frame is placed at once.
        windows.keep(full.clone());
        assert!(windows.places(t(9), 1104, 621));
    }

    #[test]
    fn the_parameter_reads_auto_full_and_windows() {
        let parse = |text: &str| serde_yaml::from_str::<Roi>(text).map_err(|e| e.to_string());
        assert_eq!(parse("auto"), Ok(Roi::Auto));
        assert_eq!(parse("full"), Ok(Roi::Full));
        let w = Window {
            x: 16,
            y: 32,
            width: 640,
            height: 480,
        };
        assert_eq!(parse("[16, 32, 640, 480]"), Ok(Roi::Window(w)));
        for bad in ["crop", "[1, 2, 3]", "[0, 0, 0, 10]", "[-1, 0, 10, 10]", "{x: 1}"] {
            let err = parse(bad).unwrap_err();
            assert!(
                err.contains("expected auto, full or [x, y, width, height]"),
                "{bad}: {err}"
            );
        }
        assert_eq!(Roi::Auto.window(100, 50, None), Ok(Window::full(100, 50)));
        assert_eq!(Roi::Auto.window(1104, 621, Some(w)), Ok(w));
        assert_eq!(Roi::Full.window(100, 50, Some(w)), Ok(Window::full(100, 50)));
        let err = Roi::Window(w).window(600, 400, None).unwrap_err();
        assert!(
            err.starts_with("parameter roi: window [16, 32, 640, 480]"),
            "{err}"
        );
    }
}

//! Big messages of fixed sizes for transport measurements (`topic flood` / `topic sink`), the same as
//! `tests/python/transport_peer.py` sends, and the latency summary both print.

use clap::ValueEnum;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::sensor_msgs::{Image, PointCloud2, PointField};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::{DepthDriver, ZedDriver};
use serde::Serialize;

/// The messages measured: what our nodes publish at the driver's resolutions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// sensor_msgs/Image 1046×606 bgra8 (2.5 MB).
    Image,
    /// sensor_msgs/Image 1920×1200 32FC1, the Mech-Eye depth map (9.2 MB).
    Depth,
    /// stereo_msgs/DisparityImage 1046×606 32FC1 (2.5 MB).
    Disparity,
    /// sensor_msgs/PointCloud2, 625 000 xyz+rgb points (10 MB).
    Cloud10,
    /// sensor_msgs/PointCloud2, 2 000 000 xyz+rgb points (32 MB).
    Cloud32,
}

/// A message `topic flood` stamps just before it publishes it.
pub trait Stamped {
    fn stamp_mut(&mut self) -> &mut Time;
}

impl Stamped for Image {
    fn stamp_mut(&mut self) -> &mut Time {
        &mut self.header.stamp
    }
}

impl Stamped for DisparityImage {
    fn stamp_mut(&mut self) -> &mut Time {
        &mut self.header.stamp
    }
}

impl Stamped for PointCloud2 {
    fn stamp_mut(&mut self) -> &mut Time {
        &mut self.header.stamp
    }
}

/// The ZED frame (the paper's crop) and the Mech-Eye depth map, width × height; 4 bytes a pixel.
const ZED_SIZE: (u32, u32) = (1046, 606);
const DEPTH_SIZE: (u32, u32) = (1920, 1200);
/// Points of the two clouds; 16 bytes a point (xyz + rgb float32).
pub const CLOUD10_POINTS: u32 = 625_000;
pub const CLOUD32_POINTS: u32 = 2_000_000;

impl Kind {
    /// Bytes of the message's payload array.
    pub fn payload_bytes(self) -> usize {
        let pixels = |(w, h): (u32, u32)| (w * h * 4) as usize;
        match self {
            Kind::Image | Kind::Disparity => pixels(ZED_SIZE),
            Kind::Depth => pixels(DEPTH_SIZE),
            Kind::Cloud10 => CLOUD10_POINTS as usize * 16,
            Kind::Cloud32 => CLOUD32_POINTS as usize * 16,
        }
    }

    /// Whether a received payload is one this kind sends (its length and its first bytes).
    pub fn payload_matches(self, data: &[u8]) -> bool {
        data.len() == self.payload_bytes()
            && (0..2).any(|seq| data.iter().take(251).eq(pattern(251, seq).iter()))
    }
}

/// A header in `frame_id`, stamp zero (set when sent).
fn header(frame_id: &str) -> Header {
    Header {
        stamp: Time::default(),
        frame_id: frame_id.into(),
    }
}

/// Image number `seq` (payload bytes `(i + seq) mod 251`) of the image kinds: the ZED's bgra8 frame
/// in its left optical frame, or the Mech-Eye's 32FC1 depth map in its own.
pub fn image(depth_map: bool, seq: usize) -> Image {
    let ((width, height), encoding, frame) = if depth_map {
        (DEPTH_SIZE, "32FC1", DepthDriver::default().depth_frame())
    } else {
        (ZED_SIZE, "bgra8", ZedDriver::default().optical_frames().0)
    };
    Image {
        header: header(frame),
        height,
        width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: width * 4,
        data: pattern((width * height * 4) as usize, seq),
    }
}

/// Disparity number `seq`: 1046×606 32FC1 with the simulator rig's f and baseline.
pub fn disparity(seq: usize) -> DisparityImage {
    let mut image = image(false, seq);
    image.encoding = "32FC1".into();
    DisparityImage {
        header: image.header.clone(),
        image,
        f: 1384.4,
        t: 0.1216,
        min_disparity: 0.0,
        max_disparity: 256.0,
        delta_d: 1.0 / 16.0,
        ..Default::default()
    }
}

/// Cloud number `seq` of `points` xyz+rgb float32 points.
pub fn cloud(points: u32, seq: usize) -> PointCloud2 {
    let fields = ["x", "y", "z", "rgb"]
        .iter()
        .zip(0u32..)
        .map(|(name, i)| PointField {
            name: (*name).into(),
            offset: 4 * i,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    PointCloud2 {
        header: header(ZedDriver::default().optical_frames().0),
        height: 1,
        width: points,
        fields,
        is_bigendian: false,
        point_step: 16,
        row_step: 16 * points,
        data: pattern(16 * points as usize, seq),
        is_dense: true,
    }
}

/// `n` bytes `(i + seq) mod 251`.
pub fn pattern(n: usize, seq: usize) -> Vec<u8> {
    (0..n).map(|i| ((i + seq) % 251) as u8).collect()
}

/// What a receiver prints at the end (one JSON line).
#[derive(Debug, Serialize, PartialEq)]
pub struct Received {
    pub received: usize,
    pub latency_ms: Latency,
    /// Process CPU time (user + system) from the first message to the end.
    pub cpu_s: f64,
    pub wall_s: f64,
    /// Whether the first message's payload had the expected length and bytes.
    pub first_bytes_ok: Option<bool>,
    /// Every message's latency in arrival order (ms).
    pub latencies_ms: Vec<f64>,
}

#[derive(Debug, Serialize, PartialEq)]
pub struct Latency {
    pub median: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

impl Latency {
    /// Median, 99th percentile (nearest rank, as transport_peer.py) and maximum.
    pub fn of(latencies_ms: &[f64]) -> Latency {
        let mut s = latencies_ms.to_vec();
        s.sort_by(f64::total_cmp);
        let at = |q: f64| {
            (!s.is_empty()).then(|| s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)])
        };
        Latency {
            median: at(0.5),
            p99: at(0.99),
            max: s.last().copied(),
        }
    }
}

/// CPU seconds (user + system) this process has used so far.
pub fn process_cpu_seconds() -> f64 {
    // /proc/self/stat fields 14 and 15 (utime, stime) in clock ticks; the comm field may hold spaces, so
    // count from the closing parenthesis.
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return 0.0;
    };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields
        .get(11..13)
        .map(|f| f.iter().filter_map(|v| v.parse::<f64>().ok()).sum())
        .unwrap_or(0.0);
    ticks / USER_HZ
}

/// The unit of /proc's CPU times: USER_HZ, 100 on every Linux architecture (fixed by the kernel's ABI).
const USER_HZ: f64 = 100.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_the_drivers_and_our_outputs() {
        assert_eq!(Kind::Image.payload_bytes(), 2_535_504);
        assert_eq!(Kind::Depth.payload_bytes(), 9_216_000);
        assert_eq!(Kind::Cloud10.payload_bytes(), 10_000_000);
        assert_eq!(Kind::Cloud32.payload_bytes(), 32_000_000);
        assert_eq!(image(false, 0).data.len(), Kind::Image.payload_bytes());
        assert_eq!(image(true, 0).data.len(), Kind::Depth.payload_bytes());
        let c = cloud(CLOUD10_POINTS, 1);
        assert_eq!(c.row_step as usize, c.data.len());
        assert_eq!(c.data.len(), Kind::Cloud10.payload_bytes());
        assert_eq!(c.fields.len(), 4);
        let d = disparity(0);
        assert_eq!(d.image.step * d.image.height, d.image.data.len() as u32);
        assert_eq!(d.image.data.len(), Kind::Disparity.payload_bytes());
    }

    #[test]
    fn payload_check_tells_ours_from_others() {
        let i = image(false, 1);
        assert!(Kind::Image.payload_matches(&i.data));
        assert!(!Kind::Depth.payload_matches(&i.data));
        let mut other = i.data.clone();
        other[3] ^= 1;
        assert!(!Kind::Image.payload_matches(&other));
    }

    #[test]
    fn latency_percentiles() {
        let l = Latency::of(&[5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!((l.median, l.max), (Some(3.0), Some(5.0)));
        assert_eq!(Latency::of(&[]).median, None);
        let many: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(Latency::of(&many).p99, Some(198.0));
    }
}

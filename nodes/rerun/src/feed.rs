//! What the node feeds the scene: every shown topic waits in a newest-only slot (a message still waiting
//! is replaced and counted as dropped), per-topic health (rate, latency behind the ZED image, drops), and
//! the logging job that drains the slots into the recording — plain data, testable without DDS.

use std::collections::{HashMap, VecDeque};
use std::time::Instant;

use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits, RegistrationCheck};
use plantstereo_msgs::sensor_msgs::{Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::roi::BySize;

use crate::convert::Placement;

use crate::scene::{CloudKind, DisparitySource};
use crate::Scene;

/// A message to show.
pub enum Input {
    Left(Image),
    /// A disparity, and where it lies in the ZED-left frame when cut to a window.
    Disparity(DisparitySource, DisparityImage, Option<Placement>),
    /// The stereo node's per-pixel sources (dense mode), placed as its disparity.
    Source(Image, Option<Placement>),
    Cloud(CloudKind, PointCloud2),
    Traits(PlantTraits),
    Metrics(EvalMetrics),
    /// The register node's measured registration error (`check` / `refine`).
    Check(RegistrationCheck),
}

impl Input {
    /// The slot (topic) it waits in; `left` is the ZED-left image topic of the driver release.
    pub fn topic(&self, left: &'static str) -> &'static str {
        match self {
            Input::Left(_) => left,
            Input::Disparity(DisparitySource::Stereo, ..) => ours::STEREO_DISPARITY,
            Input::Disparity(DisparitySource::Registered, ..) => ours::REGISTERED_DISPARITY,
            Input::Source(..) => ours::STEREO_SOURCE,
            Input::Cloud(CloudKind::All, _) => ours::CLOUD,
            Input::Cloud(CloudKind::Plant, _) => ours::CLOUD_PLANT,
            Input::Cloud(CloudKind::Ground, _) => ours::CLOUD_GROUND,
            Input::Traits(_) => ours::TRAITS,
            Input::Metrics(_) => ours::EVAL_METRICS,
            Input::Check(_) => ours::REGISTRATION_CHECK,
        }
    }

    /// With the placement of a windowed disparity or source image, from the camera_infos kept by size
    /// (the ZED's and our windows'); [`Placed::Waits`] when no kept camera_info describes it yet: a
    /// window whose camera_info is still on its way (publishers send it after the image), which
    /// [`Waiting`] holds until it comes.
    pub fn placed(self, windows: &BySize) -> Placed {
        let known = |w: u32, h: u32| windows.is_empty() || windows.window_of(w, h).is_some();
        match self {
            Input::Disparity(source, m, _) => {
                let (w, h) = (m.image.width, m.image.height);
                if !known(w, h) {
                    return Placed::Waits(Input::Disparity(source, m, None));
                }
                let at = Placement::of(windows, m.header.stamp, w, h);
                Placed::Ready(Input::Disparity(source, m, at))
            }
            Input::Source(m, _) => {
                if !known(m.width, m.height) {
                    return Placed::Waits(Input::Source(m, None));
                }
                let at = Placement::of(windows, m.header.stamp, m.width, m.height);
                Placed::Ready(Input::Source(m, at))
            }
            other => Placed::Ready(other),
        }
    }

    fn stamp_ns(&self) -> i64 {
        match self {
            Input::Left(m) => m.header.stamp.as_nanos(),
            Input::Disparity(_, m, _) => m.header.stamp.as_nanos(),
            Input::Source(m, _) => m.header.stamp.as_nanos(),
            Input::Cloud(_, m) => m.header.stamp.as_nanos(),
            Input::Traits(m) => m.header.stamp.as_nanos(),
            Input::Metrics(m) => m.header.stamp.as_nanos(),
            Input::Check(m) => m.header.stamp.as_nanos(),
        }
    }
}

/// What [`Input::placed`] makes of a message.
pub enum Placed {
    /// To show now.
    Ready(Input),
    /// A window waiting for its camera_info.
    Waits(Input),
}

/// Windowed images waiting for their camera_info, the newest of each topic.
#[derive(Default)]
pub struct Waiting {
    inputs: Vec<Input>,
}

impl Waiting {
    /// Holds an image [`Input::placed`] gave back (replacing an older one of its topic).
    pub fn hold(&mut self, input: Input, left: &'static str) {
        let topic = input.topic(left);
        self.inputs.retain(|i| i.topic(left) != topic);
        self.inputs.push(input);
    }

    /// The held images a camera_info now places.
    pub fn release(&mut self, windows: &BySize) -> Vec<Input> {
        let mut placed = Vec::new();
        for input in std::mem::take(&mut self.inputs) {
            match input.placed(windows) {
                Placed::Ready(input) => placed.push(input),
                Placed::Waits(input) => self.inputs.push(input),
            }
        }
        placed
    }
}

/// Per topic: messages received this second, dropped in all, and the latest latency.
#[derive(Default)]
struct Health {
    this_second: u64,
    dropped: u64,
    latency_ms: Option<f64>,
}

/// What one logging job gets: the newest message of each topic, and the health figures due.
pub struct Job {
    inputs: Vec<Input>,
    health: Vec<(String, f64, Option<f64>, u64)>,
}

/// ZED images remembered for latencies (by stamp).
const ARRIVALS: usize = 64;

/// The slots and the health of every topic.
pub struct Feed {
    left_topic: &'static str,
    slots: Vec<Input>,
    health: HashMap<&'static str, Health>,
    /// When each recent ZED image arrived, by stamp: the reference for the other topics' latency.
    left_arrivals: VecDeque<(i64, Instant)>,
    health_due: bool,
}

impl Feed {
    pub fn new(left_topic: &'static str) -> Self {
        Feed {
            left_topic,
            slots: Vec::new(),
            health: HashMap::new(),
            left_arrivals: VecDeque::new(),
            health_due: false,
        }
    }

    /// A message arrived: into its slot (replacing, and counting, one still waiting).
    pub fn receive(&mut self, input: Input, now: Instant) {
        let topic = input.topic(self.left_topic);
        let h = self.health.entry(topic).or_default();
        h.this_second += 1;
        if let Input::Left(_) = input {
            self.left_arrivals.push_back((input.stamp_ns(), now));
            if self.left_arrivals.len() > ARRIVALS {
                self.left_arrivals.pop_front();
            }
        } else if let Some((_, at)) = self.left_arrivals.iter().find(|(s, _)| *s == input.stamp_ns()) {
            h.latency_ms = Some(now.duration_since(*at).as_secs_f64() * 1e3);
        }
        let left = self.left_topic;
        if let Some(k) = self.slots.iter().position(|s| s.topic(left) == topic) {
            self.slots[k] = input;
            h.dropped += 1;
        } else {
            self.slots.push(input);
        }
    }

    /// Once a second: the next job carries every topic's figures.
    pub fn second_passed(&mut self) {
        self.health_due = true;
    }

    /// The work waiting, if any: the slots' messages and the health figures when due.
    pub fn take_job(&mut self) -> Option<Job> {
        if self.slots.is_empty() && !self.health_due {
            return None;
        }
        let mut health = Vec::new();
        if std::mem::take(&mut self.health_due) {
            for (topic, h) in self.health.iter_mut() {
                health.push((topic.to_string(), h.this_second as f64, h.latency_ms, h.dropped));
                h.this_second = 0;
            }
        }
        Some(Job {
            inputs: std::mem::take(&mut self.slots),
            health,
        })
    }

    /// Messages replaced before they were logged, over every topic.
    pub fn dropped(&self) -> u64 {
        self.health.values().map(|h| h.dropped).sum()
    }

    /// The ZED-left image topic the slots are keyed by.
    pub fn left_topic(&self) -> &'static str {
        self.left_topic
    }
}

/// Logs a job into the scene; returns what could not be logged, by topic.
pub fn log_job(scene: &mut Scene, job: Job, left: &'static str) -> Vec<String> {
    let mut errors = Vec::new();
    for input in job.inputs {
        let topic = input.topic(left);
        let result = match &input {
            Input::Left(m) => scene.left_image(m),
            Input::Disparity(source, m, at) => scene.disparity(*source, m, at.as_ref()),
            Input::Source(m, at) => scene.disparity_source(m, at.as_ref()),
            Input::Cloud(kind, m) => scene.cloud(*kind, m).map(|_| ()),
            Input::Traits(m) => scene.traits(m),
            Input::Metrics(m) => scene.metrics(m),
            Input::Check(m) => scene.registration_check(m),
        };
        if let Err(e) = result {
            errors.push(format!("{topic}: {e:#}"));
        }
    }
    for (topic, rate, latency, dropped) in job.health {
        if let Err(e) = scene.health(&topic, rate, latency, dropped) {
            errors.push(format!("health of {topic}: {e:#}"));
        }
    }
    errors
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::builtin_interfaces::Time;

    fn traits(sec: i32) -> Input {
        let mut t = PlantTraits::default();
        t.header.stamp = Time { sec, nanosec: 0 };
        Input::Traits(t)
    }

    #[test]
    fn newest_wins_per_topic_and_health_comes_once_a_second() {
        let mut feed = Feed::new("/zed/left");
        assert!(feed.take_job().is_none(), "nothing waits");
        let now = Instant::now();
        feed.receive(traits(1), now);
        feed.receive(traits(2), now);
        let mut left = Image::default();
        left.header.stamp = Time { sec: 2, nanosec: 0 };
        feed.receive(Input::Left(left), now);
        assert_eq!(feed.dropped(), 1, "the first traits message was replaced");
        let job = feed.take_job().unwrap();
        assert_eq!(job.inputs.len(), 2);
        assert!(matches!(&job.inputs[0], Input::Traits(t) if t.header.stamp.sec == 2));
        assert!(job.health.is_empty(), "health only when a second passed");
        feed.second_passed();
        let job = feed.take_job().unwrap();
        assert!(job.inputs.is_empty());
        let mut figures = job.health;
        figures.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(figures[0], ("/plantstereo/traits".to_string(), 2.0, None, 1));
        assert_eq!(figures[1].0, "/zed/left");
    }

    #[test]
    fn windowed_disparities_are_placed_and_unknown_windows_wait() {
        use plantstereo_msgs::roi::Window;
        use plantstereo_msgs::sensor_msgs::CameraInfo;
        let disparity = |w: u32, h: u32| {
            let mut d = DisparityImage::default();
            (d.image.width, d.image.height) = (w, h);
            Input::Disparity(DisparitySource::Stereo, d, None)
        };
        let mut windows = BySize::default();
        // Nothing kept (an older publisher, no camera_infos): shown as it comes.
        assert!(matches!(
            disparity(64, 32).placed(&windows),
            Placed::Ready(Input::Disparity(_, _, None))
        ));
        let frame = CameraInfo {
            width: 1104,
            height: 621,
            ..Default::default()
        };
        windows.keep(frame.clone());
        assert!(matches!(
            disparity(1104, 621).placed(&windows),
            Placed::Ready(Input::Disparity(_, _, None))
        ));
        // A window whose camera_info is still on its way waits for it (the newest per topic).
        let mut waiting = Waiting::default();
        for _ in 0..2 {
            let Placed::Waits(early) = disparity(64, 32).placed(&windows) else {
                panic!("not described yet")
            };
            waiting.hold(early, "/zed/left");
        }
        assert!(waiting.release(&windows).is_empty());
        let window = Window {
            x: 96,
            y: 48,
            width: 64,
            height: 32,
        };
        windows.keep(window.crop_info(&frame).unwrap());
        let released = waiting.release(&windows);
        assert_eq!(released.len(), 1, "one per topic");
        let Input::Disparity(_, _, Some(at)) = &released[0] else {
            panic!("placed")
        };
        assert_eq!((at.frame, at.window), ((1104, 621), window));
        assert!(waiting.release(&windows).is_empty());
        assert!(matches!(
            traits(1).placed(&windows),
            Placed::Ready(Input::Traits(_))
        ));
    }
}

//! SGM and BM against OpenCV's StereoSGBM / StereoBM on the same simulated 1046×606 pair, window and
//! parameters, with 1 and 2 threads, in one run (OpenCV through tests/python/opencv_stereo.py in
//! the workspace's .venv). Prints time ratios, our peak heap, and accuracy side by side.
//! Run: `cargo bench -p plantstereo_stereo --bench vs_opencv [-- sgm5 sgm8 bm]` (the names pick matchers;
//! none runs all three).

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use plantstereo_sim::{render, Scene, SceneConfig};
use plantstereo_stereo::bm::BmParams;
use plantstereo_stereo::sgm::{Paths, SgmParams};
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::{DisparityMap, Window};

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Runs of each matcher in a round, ours and OpenCV's, and rounds; times are the fastest of all (the
/// least disturbed on a shared VM, where medians moved by ±10 % from run to run).
const REPEATS: usize = 5;
const ROUNDS: usize = 3;

/// One run of the OpenCV harness (`REPEATS` timed runs after a warm-up): its JSON line.
fn opencv(root: &Path, dir: &Path, matcher: Matcher, window: Window, threads: usize) -> serde_json::Value {
    let out = Command::new(root.join(".venv/bin/python"))
        .arg(root.join("tests/python/opencv_stereo.py"))
        .args([dir.join("left.png"), dir.join("right.png"), dir.join("gt.tiff")])
        .args(matcher.opencv_args())
        .args([
            "--threads",
            &threads.to_string(),
            "--repeat",
            &REPEATS.to_string(),
        ])
        .args(["--min-disp", &window.min_disparity.to_string()])
        .args(["--num-disp", &window.num_disparities.to_string()])
        .args(["--invalid-value", "0", "--out"])
        .arg(dir.join("cv.tiff"))
        .output()
        .expect("run tests/python/opencv_stereo.py (scripts/setup-python installs OpenCV)");
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| {
            panic!(
                "no JSON from the OpenCV harness: {}",
                String::from_utf8_lossy(&out.stderr)
            )
        })
}

#[derive(Clone, Copy)]
enum Matcher {
    Sgm(Paths),
    Bm,
}

impl Matcher {
    fn name(self) -> &'static str {
        match self {
            Matcher::Sgm(Paths::Five) => "SGM 5 paths",
            Matcher::Sgm(Paths::Eight) => "SGM 8 paths",
            Matcher::Sgm(_) => "SGM",
            Matcher::Bm => "BM block 15",
        }
    }

    /// The name that picks it on the command line.
    fn key(self) -> &'static str {
        match self {
            Matcher::Sgm(Paths::Eight) => "sgm8",
            Matcher::Sgm(_) => "sgm5",
            Matcher::Bm => "bm",
        }
    }

    fn opencv_args(self) -> &'static [&'static str] {
        match self {
            Matcher::Sgm(Paths::Eight) => &["--method", "sgbm", "--mode", "hh"],
            Matcher::Sgm(_) => &["--method", "sgbm", "--mode", "sgbm"],
            Matcher::Bm => &["--method", "bm"],
        }
    }

    fn run(self, frames: &plantstereo_sim::FrameSet, window: Window) -> DisparityMap {
        match self {
            Matcher::Sgm(paths) => {
                let params = SgmParams {
                    paths,
                    ..Default::default()
                };
                plantstereo_stereo::sgm::compute(&frames.left, &frames.right, window, &params)
            }
            Matcher::Bm => {
                plantstereo_stereo::bm::compute(&frames.left, &frames.right, window, &BmParams::default())
            }
        }
        .expect("valid inputs")
    }
}

/// bad-3 (%), EPE and density (%) over pixels with 0 < d* < 256, valid estimates only.
fn score(map: &DisparityMap, truth: &[f32]) -> (f64, f64, f64) {
    let (mut err, mut bad, mut n) = (0.0, 0usize, 0usize);
    for (d, g) in map.data.iter().zip(truth) {
        if d.is_finite() && *g > 0.0 && *g < 256.0 {
            err += (d - g).abs() as f64;
            bad += ((d - g).abs() > 3.0) as usize;
            n += 1;
        }
    }
    (
        100.0 * bad as f64 / n as f64,
        err / n as f64,
        100.0 * map.density(),
    )
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene =
        Scene::build(&SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop").expect("preset"));
    let frames = render(&scene, 0);
    frames.left.save(dir.join("left.png")).unwrap();
    frames.right.save(dir.join("right.png")).unwrap();
    let truth = &frames.truth.disparity;
    plantstereo_msgs::float_tiff::write(&dir.join("gt.tiff"), 1046, 606, truth).unwrap();
    // The auto window, widened to a multiple of 16 as OpenCV needs.
    let mut auto = window_for(value_range(truth).expect("the scene has disparities"), 8.0, 16);
    auto.num_disparities = auto.num_disparities.div_ceil(16) * 16;
    let full = Window {
        min_disparity: 0,
        num_disparities: 256,
    };
    println!(
        "1046×606 simulated spinach pair; times are the fastest of 3 rounds × 5; accuracy valid-only over 0 < d* < 256"
    );
    println!(
        "{:<12} {:<8} {:>3} {:>8} {:>8} {:>6} {:>8} | {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6}",
        "matcher",
        "window",
        "thr",
        "ours s",
        "cv s",
        "ratio",
        "peak MB",
        "bad-3",
        "EPE",
        "dens",
        "cv b3",
        "cv EPE",
        "cv den"
    );
    // Arguments that are not flags (cargo passes `--bench`) pick matchers by key.
    let picked: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let matchers = [Matcher::Sgm(Paths::Five), Matcher::Sgm(Paths::Eight), Matcher::Bm]
        .into_iter()
        .filter(|m| picked.is_empty() || picked.iter().any(|p| p == m.key()));
    for matcher in matchers {
        for window in [full, auto] {
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (mut ours, mut cv_time, mut peak, mut map) = (f64::INFINITY, f64::INFINITY, 0, None);
                // Rounds of ours then OpenCV's, so that a disturbed stretch of time hits both sides.
                for _ in 0..ROUNDS {
                    for _ in 0..REPEATS {
                        let before = IN_USE.load(Ordering::Relaxed);
                        PEAK.store(before, Ordering::Relaxed);
                        let started = Instant::now();
                        map = Some(pool.install(|| matcher.run(&frames, window)));
                        ours = ours.min(started.elapsed().as_secs_f64());
                        peak = PEAK.load(Ordering::Relaxed) - before;
                    }
                    let json = opencv(&root, &dir, matcher, window, threads);
                    cv_time = cv_time.min(json["time_s_min"].as_f64().unwrap_or(f64::NAN));
                }
                let (bad3, epe, density) = score(map.as_ref().unwrap(), truth);
                // OpenCV's disparities scored as ours (0 = none).
                let (w, h, data) = plantstereo_msgs::float_tiff::read(&dir.join("cv.tiff")).unwrap();
                let cv_map = DisparityMap {
                    width: w,
                    height: h,
                    data: data
                        .into_iter()
                        .map(|d| if d > 0.0 { d } else { f32::NAN })
                        .collect(),
                };
                let (cv_bad3, cv_epe, cv_density) = score(&cv_map, truth);
                println!(
                    "{:<12} {:<8} {:>3} {:>8.3} {:>8.3} {:>6.2} {:>8.1} | {:>5.2}% {:>6.3} {:>5.1}% | {:>5.2}% {:>6.3} {:>5.1}%",
                    matcher.name(),
                    format!(
                        "{}..{}",
                        window.min_disparity,
                        window.min_disparity + window.num_disparities as i32
                    ),
                    threads,
                    ours,
                    cv_time,
                    ours / cv_time,
                    peak as f64 / 1e6,
                    bad3,
                    epe,
                    density,
                    cv_bad3,
                    cv_epe,
                    cv_density,
                );
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

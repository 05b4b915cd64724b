//! What `roi` saves: SGM as the node runs it (its parameters' defaults) on one simulated pair published
//! whole at HD2K (`zed.publish: hd2k_native`, 2208×1242): over the paper's 1046×606 crop of it, as a
//! window of the frame (every pixel of it matched, as the node matches a window: the baseline) and as
//! an image of its own (as the paper matched its crops: the columns left of min + D have a part of the
//! search or none, so fewer pixels are matched); over the auto window as the node matches it
//! (`plantstereo_stereo::region::match_region`, the search's reach to the window's left in view), the
//! window being where the frame's depth pixels land (`plantstereo_runtime::roi::footprint_window`, here of
//! the simulator's truth of which ZED-left pixels have a depth) or, for a frame without depth, the
//! depth camera's frustum over its 0.5–1 m range (`auto_window`); and over the whole frame. The same
//! pair, disparity window and parameters in one run, on one thread and on two; round robin over the regions, the fastest of 9
//! rounds after a warm-up.
//! Run: `cargo bench -p plantstereo_stereo --bench roi`.

use std::time::Instant;

use plantstereo_msgs::roi::Window as Region;
use plantstereo_runtime::roi::{auto_window, footprint_window};
use plantstereo_sim::{render, Scene, SceneConfig};
use plantstereo_stereo::matcher::{Matcher, MatcherConfig};
use plantstereo_stereo::region::match_region;
use plantstereo_stereo::sgm::compute;
use plantstereo_stereo::window::{value_range, window_for};

/// Timed rounds over every region.
const ROUNDS: usize = 9;

fn main() {
    let config = |publish: &str| {
        SceneConfig::from_yaml(&format!("zed: {{publish: {publish}}}"), publish).expect("preset")
    };
    let native = config("hd2k_native");
    let scene = Scene::build(&native);
    let frames = render(&scene, 0);
    let rig = &scene.rig;
    // The paper's crop of this frame: where the same world's paper_crop preset cuts HD2K.
    let [x, y] = Scene::build(&config("paper_crop"))
        .rig
        .crop
        .expect("paper_crop has a crop");
    let paper = Region {
        x,
        y,
        width: 1046,
        height: 606,
    };
    let range = (native.mech.min_range_m, native.mech.max_range_m);
    let (w, h) = (frames.left.width(), frames.left.height());
    let t = &frames.truth;
    let registered = t.registered_disparity();
    let footprint = footprint_window(&registered, w, h).expect("the depth camera sees the scene");
    let frustum = auto_window(
        &rig.left.intrinsics,
        &rig.mech.intrinsics,
        &rig.mech_to_zed,
        range,
    )
    .expect("the depth camera looks into the frame");
    let whole = Region::full(2208, 1242);
    let info = |camera, tx| plantstereo_sim::output::camera_info(camera, "zed", tx, Default::default());
    let (left_info, right_info) = (info(&rig.left, 0.0), info(&rig.right, -rig.focal * rig.baseline));
    // One disparity window for all: the node's auto window over what the depth camera sees.
    let seen: Vec<f32> = (0..t.disparity.len())
        .filter(|&k| t.visible_mech[k])
        .map(|k| t.disparity[k])
        .collect();
    let window = window_for(value_range(&seen).expect("disparities in view"), 8.0, 16);
    let params = MatcherConfig::default_sgm();
    println!(
        "SGM (node defaults) on one simulated HD2K pair, disparities {}..{}; fastest of {ROUNDS} rounds",
        window.min_disparity,
        window.min_disparity + window.num_disparities as i32
    );
    println!(
        "{:<22} {:>22} {:>9} {:>3} {:>8} {:>14}",
        "region", "window", "Mpx", "thr", "s", "× paper crop"
    );
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (paper_l, paper_r) = (paper.cut(&frames.left), paper.cut(&frames.right));
        let infos = (&left_info, &right_info);
        let matcher = Matcher::Sgm(params);
        let regions = [
            ("paper crop, a window", paper),
            ("paper crop, an image", paper),
            ("roi: auto", footprint),
            ("roi: auto, no depth", frustum),
            ("roi: full", whole),
        ];
        let run = |name: &str, region: Region| {
            let start = Instant::now();
            pool.install(|| {
                if name == "paper crop, an image" {
                    compute(&paper_l, &paper_r, window, &params).expect("matches");
                } else {
                    match_region(
                        &matcher,
                        (&frames.left, &frames.right),
                        infos,
                        region,
                        window,
                        false,
                    )
                    .expect("matches");
                }
            });
            start.elapsed().as_secs_f64()
        };
        // Round robin (a slow spell of a shared machine hits every region alike), after a warm-up.
        let mut fastest = [f64::INFINITY; 5];
        for round in 0..=ROUNDS {
            for (k, (name, region)) in regions.iter().enumerate() {
                let seconds = run(name, *region);
                if round > 0 {
                    fastest[k] = fastest[k].min(seconds);
                }
            }
        }
        for ((name, region), seconds) in regions.iter().zip(fastest) {
            println!(
                "{name:<22} {:>22} {:>9.2} {threads:>3} {seconds:>8.3} {:>14.2}",
                format!("{}×{}+{}+{}", region.width, region.height, region.x, region.y),
                region.area() as f64 / 1e6,
                seconds / fastest[0]
            );
        }
    }
}

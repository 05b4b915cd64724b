//! What `roi` saves: SGM as the node runs it (its parameters' defaults) on one simulated pair published
//! whole at HD2K (`zed.publish: hd2k_native`, 2208×1242), over the paper's 1046×606 crop of it, over the
//! auto window (`plantstereo_runtime::roi::auto_window`: where the depth camera looks over its 0.5–1 m
//! range, with the disparity margin) and over the whole frame; the same pair, disparity window and
//! parameters in one run, on one thread and on two. Times are the fastest of 5 runs.
//! Run: `cargo bench -p plantstereo_stereo --bench roi`.

use std::time::Instant;

use image::RgbImage;
use plantstereo_msgs::roi::Window as Region;
use plantstereo_runtime::roi::auto_window;
use plantstereo_sim::{render, Scene, SceneConfig};
use plantstereo_stereo::matcher::MatcherConfig;
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::Borders;

fn cut(image: &RgbImage, r: Region) -> RgbImage {
    image::imageops::crop_imm(image, r.x, r.y, r.width, r.height).to_image()
}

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
    let auto = auto_window(
        &rig.left.intrinsics,
        rig.focal * rig.baseline,
        &rig.mech.intrinsics,
        &rig.mech_to_zed,
        range,
    )
    .expect("the depth camera looks into the frame");
    let whole = Region::full(2208, 1242);
    // One disparity window for all: the node's auto window over what the depth camera sees.
    let t = &frames.truth;
    let seen: Vec<f32> = (0..t.disparity.len())
        .filter(|&k| t.visible_mech[k])
        .map(|k| t.disparity[k])
        .collect();
    let window = window_for(value_range(&seen).expect("disparities in view"), 8.0, 16);
    let params = MatcherConfig::default_sgm();
    println!(
        "SGM (node defaults) on one simulated HD2K pair, disparities {}..{}; fastest of 5",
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
        let mut paper_s = f64::NAN;
        // With OpenCV's borders SGM leaves the columns left of min + D (the window's disparity margin)
        // unmatched; the node's full borders match them too.
        let opencv = SgmParams {
            borders: Borders::OpenCv,
            ..params
        };
        for (name, region, params) in [
            ("paper crop (1046×606)", paper, params),
            ("roi: auto", auto, params),
            ("roi: auto, cv borders", auto, opencv),
            ("roi: full", whole, params),
        ] {
            let (l, r) = (cut(&frames.left, region), cut(&frames.right, region));
            let seconds = (0..5)
                .map(|_| {
                    let start = Instant::now();
                    pool.install(|| compute(&l, &r, window, &params))
                        .expect("matches");
                    start.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min);
            if name.starts_with("paper") {
                paper_s = seconds;
            }
            println!(
                "{name:<22} {:>22} {:>9.2} {threads:>3} {seconds:>8.3} {:>14.2}",
                format!("{}×{}+{}+{}", region.width, region.height, region.x, region.y),
                region.area() as f64 / 1e6,
                seconds / paper_s
            );
        }
    }
}

//! One 1046×606 simulated frame through the cloud pipeline on one core: disparity → points →
//! segmentation → traits, and the PointCloud2 encoding; medians of 9 runs per stage.
//! Run: `cargo bench -p plantstereo_cloud`.

use std::time::Instant;

use plantstereo_cloud::encode::point_cloud2;
use plantstereo_cloud::{plant_traits, points_from_disparity, segment, StereoGeometry};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_sim::{render, Scene, SceneConfig};

fn median_ms(mut run: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..9)
        .map(|_| {
            let started = Instant::now();
            run();
            started.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[4]
}

fn main() {
    let scene =
        Scene::build(&SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop").expect("preset"));
    let frames = render(&scene, 0);
    let l = &scene.rig.left.intrinsics;
    let geometry = StereoGeometry {
        fx: l.fx,
        fy: l.fy,
        cx: l.cx,
        cy: l.cy,
        baseline: scene.rig.baseline,
    };
    let d = &frames.truth.disparity;
    let (w, h) = (frames.truth.width, frames.truth.height);
    let params = Default::default();
    let cloud = points_from_disparity(d, w, h, &frames.left, &geometry, &params).unwrap();
    let (plane, labels) = segment(&cloud, &Default::default());
    let points = median_ms(|| {
        points_from_disparity(d, w, h, &frames.left, &geometry, &params).unwrap();
    });
    let seg = median_ms(|| {
        segment(&cloud, &Default::default());
    });
    let traits = median_ms(|| {
        plant_traits(&cloud, &labels, plane.as_ref(), &Default::default());
    });
    let encode = median_ms(|| {
        point_cloud2(&cloud, |_| true, false, Header::default());
    });
    println!(
        "{w}×{h} simulated spinach frame, {} points, one core",
        cloud.len()
    );
    println!("points {points:.1} ms | segmentation {seg:.1} ms | traits {traits:.1} ms | total {:.1} ms (goal ≤ 20) | PointCloud2 encoding {encode:.1} ms", points + seg + traits);
}

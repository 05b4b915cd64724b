//! Render benchmark: time to build a scene and to render one frame set (ZED pair with 2×2 supersampling,
//! 1920×1200 Mech-Mind depth with projector shadows, ground truth) on one core. Goal: ≤ 1 s per frame set.
//! Run: `cargo bench -p plantstereo_sim`.

use std::time::Instant;

use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};

fn main() {
    const REPEAT: u32 = 3;
    println!("{:<10} {:>12} {:>16}", "plant", "build (s)", "frame set (s)");
    for plant in PlantKind::ALL {
        let mut config = SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop").expect("preset");
        config.scene.plant = plant;
        let started = Instant::now();
        let scene = Scene::build(&config);
        let build = started.elapsed().as_secs_f64();
        let mut times: Vec<f64> = (0..REPEAT)
            .map(|i| {
                let started = Instant::now();
                std::hint::black_box(render(&scene, i));
                started.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{:<10} {:>12.3} {:>16.3}",
            plant.name(),
            build,
            times[REPEAT as usize / 2]
        );
    }
}

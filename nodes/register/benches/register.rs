//! Registration benchmark on one core: a simulated 1920×1200 Mech-Mind depth image onto the 1046×606
//! ZED-left grid, `mesh` vs `nearest` (goal for mesh: ≤ 15 ms). Run: `cargo bench -p plantstereo_register`.

use std::time::Instant;

#[path = "../tests/support/mod.rs"]
mod support;

use plantstereo_register::Mode;
use plantstereo_sim::{render, Scene, SceneConfig};

fn main() {
    let scene = Scene::build(&SceneConfig::default());
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    let time = |mode: Mode| {
        let mut ms: Vec<f64> = (0..15)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(reg.register(&depth, mode).unwrap());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        ms[ms.len() / 2]
    };
    let (mesh, nearest) = (time(Mode::Mesh), time(Mode::Nearest));
    println!("1920×1200 depth → 1046×606 disparity, one core, median of 15:");
    println!("  mesh    {mesh:>7.2} ms");
    println!("  nearest {nearest:>7.2} ms");
    println!("  mesh / nearest = {:.2}", mesh / nearest);
}

//! Registration benchmark on one core: a simulated 1920×1200 Mech-Mind depth image onto the 1046×606
//! ZED-left grid, `mesh` and `nearest` beside the straightforward way (`support::straightforward`: each
//! point through the isometry in f64, every triangle rasterised over its bounding box) in one run, with
//! how far the outputs differ. Goals: mesh ≤ 15 ms, nearest ≤ 8 ms. Run:
//! `cargo bench -p plantstereo_register --bench register`.

use std::time::Instant;

#[path = "../tests/support/mod.rs"]
#[allow(dead_code)] // the tests use the rest
mod support;

use plantstereo_register::Mode;
use plantstereo_sim::{render, Scene, SceneConfig};

/// The median of `runs` timings of `f`, in ms.
fn median_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut ms: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    ms[ms.len() / 2]
}

fn main() {
    let scene = Scene::build(&SceneConfig::default());
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    println!("1920×1200 depth → 1046×606 disparity, one core, medians (ours of 15, straightforward of 3):");
    println!(
        "{:<8} {:>8} {:>16} {:>7} | outputs compared",
        "mode", "ours ms", "straightforward", "ratio"
    );
    for (name, mode) in [("mesh", Mode::Mesh), ("nearest", Mode::Nearest)] {
        let ours = median_ms(15, || reg.register(&depth, mode).unwrap());
        let plain = median_ms(3, || support::straightforward(&reg, &depth, mode));
        let a = reg.register(&depth, mode).unwrap().disparity;
        let b = support::straightforward(&reg, &depth, mode);
        // Pixels filled by one and not the other, and by both with disparities over 0.01 px apart (at
        // depth edges a z-fight between f32 and f64 can let the other surface win).
        let (mut one_side, mut apart, mut close) = (0usize, 0usize, 0f32);
        for (p, q) in a.iter().zip(&b) {
            if p.is_finite() != q.is_finite() {
                one_side += 1;
            } else if p.is_finite() && (p - q).abs() > 0.01 {
                apart += 1;
            } else if p.is_finite() {
                close = close.max((p - q).abs());
            }
        }
        println!(
            "{name:<8} {ours:>8.2} {plain:>16.2} {:>7.2} | {one_side} filled by one only, {apart} > 0.01 px apart, the rest within {close:.5} px (of {})",
            ours / plain,
            a.len()
        );
    }
}

//! Registration benchmark on one core: a simulated 1920×1200 Mech-Mind depth image onto the 1046×606
//! ZED-left grid, `mesh` and `nearest` beside the straightforward way (`support::straightforward`: each
//! point through the isometry in f64, every triangle rasterised over its bounding box) in one run, with
//! how far the outputs differ (fastest of each side, and our median). Goals: mesh ≤ 15 ms, nearest ≤ 8 ms.
//! Run:
//! `cargo bench -p plantstereo_register --bench register`.

use std::time::Instant;

#[path = "../tests/support/mod.rs"]
#[allow(dead_code)] // the tests use the rest
mod support;

use plantstereo_register::Mode;
use plantstereo_sim::{render, Scene, SceneConfig};

/// `f`'s time, in ms.
fn time_ms<T>(f: &mut impl FnMut() -> T) -> f64 {
    let t = Instant::now();
    std::hint::black_box(f());
    t.elapsed().as_secs_f64() * 1e3
}

/// The fastest and the median of a side's timings, in ms.
fn fastest_and_median(mut ms: Vec<f64>) -> (f64, f64) {
    ms.sort_by(f64::total_cmp);
    (ms[0], ms[ms.len() / 2])
}

/// Rounds of both sides in turn, so that a disturbed stretch of the VM (timings move ±30 % here from
/// one run to the next) hits both.
const ROUNDS: usize = 5;
/// Our runs a round (the straightforward way runs once a round: it takes ~20× longer).
const OURS_A_ROUND: usize = 5;

fn main() {
    let scene =
        Scene::build(&SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop").expect("preset"));
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    println!(
        "1920×1200 depth → 1046×606 disparity, one core, {ROUNDS} rounds of ({OURS_A_ROUND} ours, 1 straightforward):"
    );
    println!(
        "{:<8} {:>12} {:>10} {:>22} {:>7} | outputs compared",
        "mode", "ours fastest", "median", "straightforward fastest", "ratio"
    );
    for (name, mode) in [("mesh", Mode::Mesh), ("nearest", Mode::Nearest)] {
        let (mut ours, mut plain) = (Vec::new(), Vec::new());
        for _ in 0..ROUNDS {
            for _ in 0..OURS_A_ROUND {
                ours.push(time_ms(&mut || reg.register(&depth, mode).unwrap()));
            }
            plain.push(time_ms(&mut || support::straightforward(&reg, &depth, mode)));
        }
        let ((ours, ours_median), (plain, _)) = (fastest_and_median(ours), fastest_and_median(plain));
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
            "{name:<8} {ours:>12.2} {ours_median:>10.2} {plain:>22.2} {:>7.2} | {one_side} filled by one only, {apart} > 0.01 px apart, the rest within {close:.5} px (of {})",
            ours / plain,
            a.len()
        );
    }
}

//! Three registrations of one simulated 1920×1200 depth image (the benchmark's), for instruction counts
//! that repeat exactly on a noisy machine: `valgrind --tool=callgrind
//! --toggle-collect='*Registration*register*' target/release/examples/register_once [mesh|nearest]`.

#[path = "../tests/support/mod.rs"]
#[allow(dead_code)] // the tests use the rest
mod support;

use plantstereo_register::Mode;
use plantstereo_sim::{render, Scene, SceneConfig};

fn main() {
    let scene =
        Scene::build(&SceneConfig::from_yaml("zed: {publish: paper_crop}", "paper_crop").expect("preset"));
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    let mode = match std::env::args().nth(1).as_deref() {
        Some("nearest") => Mode::Nearest,
        Some("mesh") | None => Mode::Mesh,
        Some(other) => {
            eprintln!("register_once: mode {other:?}: expected mesh or nearest");
            std::process::exit(2);
        }
    };
    for _ in 0..3 {
        std::hint::black_box(reg.register(&depth, mode).unwrap());
    }
}

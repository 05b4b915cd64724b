//! Registration against the simulator's exact truth: valid-only EPE and density over the ZED-left pixels
//! the Mech-Mind also sees, for every plant preset, in `mesh` and `nearest` modes.

#[allow(dead_code)] // each test uses some of it
mod support;

use plantstereo_register::Mode;
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};

/// (EPE px, density) of `mode` on frame 0 of a scene with `plant`.
fn score(plant: PlantKind, mode: Mode) -> (f64, f64) {
    let mut config = SceneConfig::default();
    config.scene.plant = plant;
    let scene = Scene::build(&config);
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    let out = reg.register(&depth, mode).unwrap();
    let t = &frames.truth;
    let (mut err, mut hit, mut seen) = (0.0f64, 0usize, 0usize);
    for k in 0..t.disparity.len() {
        if !t.visible_mech[k] {
            continue;
        }
        seen += 1;
        let d = out.disparity[k];
        if d.is_finite() {
            err += (d - t.disparity[k]).abs() as f64;
            hit += 1;
        }
    }
    (err / hit as f64, hit as f64 / seen as f64)
}

#[test]
fn mesh_registration_is_dense_and_subpixel_exact() {
    for plant in PlantKind::ALL {
        let (epe, density) = score(plant, Mode::Mesh);
        let (nearest_epe, nearest_density) = score(plant, Mode::Nearest);
        eprintln!(
            "{:<8} mesh: EPE {epe:.4} px, density {:.1} %   nearest: EPE {nearest_epe:.4} px, density {:.1} %",
            plant.name(),
            density * 100.0,
            nearest_density * 100.0
        );
        assert!(epe <= 0.1, "{plant:?}: mesh EPE {epe}");
        assert!(density >= 0.95, "{plant:?}: mesh density {density}");
        // The Mech-Mind samples ~3.7× denser than ZED-left pixels, so nearest leaves few holes here, but it
        // rounds positions to whole pixels: the mesh's sub-pixel interpolation is more accurate.
        assert!(
            epe < nearest_epe,
            "{plant:?}: mesh {epe} vs nearest {nearest_epe}"
        );
    }
}

#[test]
fn the_fast_rasteriser_fills_what_the_straightforward_one_does() {
    // Ours (f32, rows streamed, quads without a pixel centre skipped) against every point in f64 and
    // every triangle over its bounding box, on a tomato frame: the same pixels filled, and all but a few
    // depth-edge pixels (where f32 and f64 z-fight between two surfaces) within 0.001 px.
    let mut config = SceneConfig::default();
    config.scene.plant = PlantKind::Tomato;
    let scene = Scene::build(&config);
    let frames = render(&scene, 0);
    let (reg, depth) = support::registration_and_depth(&scene, &frames);
    for mode in [Mode::Mesh, Mode::Nearest] {
        let ours = reg.register(&depth, mode).unwrap().disparity;
        let plain = support::straightforward(&reg, &depth, mode);
        let filled = ours.iter().filter(|d| d.is_finite()).count();
        let one_side = ours
            .iter()
            .zip(&plain)
            .filter(|(p, q)| p.is_finite() != q.is_finite())
            .count();
        let apart = ours
            .iter()
            .zip(&plain)
            .filter(|(p, q)| p.is_finite() && q.is_finite() && (*p - *q).abs() > 1e-3)
            .count();
        eprintln!("{mode:?}: {filled} filled, {one_side} by one only, {apart} more than 0.001 px apart");
        // The depth camera sees a fifth of the whole half-HD2K frame.
        assert!(filled > ours.len() / 6, "{mode:?} filled {filled}");
        assert!(
            one_side <= filled / 10_000,
            "{mode:?}: {one_side} pixels filled by one only"
        );
        assert!(apart <= filled / 5_000, "{mode:?}: {apart} pixels apart");
    }
}

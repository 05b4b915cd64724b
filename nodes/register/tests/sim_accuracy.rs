//! Registration against the simulator's exact truth: valid-only EPE and density over the ZED-left pixels
//! the Mech-Mind also sees, for every plant preset, in `mesh` and `nearest` modes.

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

//! Shared by the accuracy test and the benchmark: a registration and a depth image for a simulated scene.

use plantstereo_register::{DepthMetres, Registration};
use plantstereo_sim::{FrameSet, Scene};

/// The registration of the scene's rig (its true transform) and the frame's Mech-Mind depth in metres.
pub fn registration_and_depth(scene: &Scene, frames: &FrameSet) -> (Registration, DepthMetres) {
    let rig = &scene.rig;
    let reg = Registration::new(
        rig.mech.intrinsics,
        rig.left.intrinsics,
        rig.mech_to_zed,
        rig.focal,
        rig.baseline,
        0.03,
    );
    let depth = DepthMetres {
        width: rig.mech.intrinsics.width,
        height: rig.mech.intrinsics.height,
        data: frames
            .mech_depth_mm
            .iter()
            .map(|mm| if *mm > 0.0 { mm * 1e-3 } else { f32::NAN })
            .collect(),
    };
    (reg, depth)
}

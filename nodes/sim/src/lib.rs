//! Synthetic plant scenes with exact ground truth for the ZED pair and the Mech-Mind camera, after the
//! PlantStereo rig: scene files, meshes, rasterisation, rendering, and the outputs (messages, bags, datasets).

pub mod config;
pub mod mesh;
pub mod noise;
pub mod output;
pub mod plants;
pub mod produce;
pub mod raster;
pub mod render;
pub mod rng;
pub mod scene;

pub use config::{PlantKind, SceneConfig, ZedPublish};
pub use render::{render, FrameSet, GroundTruth};
pub use scene::Scene;

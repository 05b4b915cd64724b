//! Evaluation: the PlantStereo metrics, offline over datasets in the PlantStereo layout and over
//! simulated scenes (exact truth: visibility, labels, surfaces), online between the stereo and
//! registered disparities, and the recorder that builds such datasets from live data.

pub mod dataset;
pub mod metrics;
pub mod online;
pub mod params;
pub mod record;
pub mod report;
pub mod run;
pub mod scene;

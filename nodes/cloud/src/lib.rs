//! Plant point clouds from a disparity map: 3-D points in the left optical frame, the plant/ground split
//! (RANSAC ground plane + excess green), per-frame traits, and their PointCloud2 and PLY encodings.

pub mod encode;
pub mod filter;
pub mod frame;
pub mod params;
pub mod points;
pub mod segment;
pub mod traits;

pub use points::{points_from_disparity, Cloud, CloudError, CloudParams, StereoGeometry};
pub use segment::{segment, Label, Plane, SegmentParams};
pub use traits::{plant_traits, TraitParams, Traits};

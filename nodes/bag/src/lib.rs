//! rosbag2 bags in MCAP storage, interchangeable with `ros2 bag`, rosbags and Foxglove: a writer, a
//! reader, and metadata.yaml handling (including rebuilding it from the MCAP files).

pub mod info;
pub mod metadata;
pub mod reader;
pub mod writer;

pub use metadata::BagInfo;
pub use reader::{BagMessage, BagReader};
pub use writer::{BagWriter, Compression, WriterOptions};

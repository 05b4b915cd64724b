//! rosbag2 bags in MCAP storage, interchangeable with `ros2 bag`, rosbags and Foxglove: a writer, a
//! reader (which doubles as the replay harness for tests), metadata.yaml handling and reindexing.

pub mod info;
mod mcap_file;
pub mod metadata;
pub mod play;
pub mod qos;
pub mod reader;
pub mod record;
pub mod reindex;
pub mod writer;

pub use mcap_file::ChannelInfo;
pub use metadata::BagInfo;
pub use reader::{BagMessage, BagReader, FileScan};
pub use writer::{BagWriter, Compression, WriterOptions};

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

/// The RIHS01 type description hash (REP 2011) of a type we define, as rosbag2 (Jazzy+) writes it into
/// the metadata's `type_description_hash` and the MCAP channel's `topic_type_hash`; empty for a type we
/// do not know (rosbag2's value when the publisher announced none).
pub fn type_description_hash(type_name: &str) -> String {
    plantstereo_msgs::definition(type_name)
        .and_then(|def| plantstereo_msgs::type_hash::type_hash(def).ok())
        .unwrap_or_default()
}

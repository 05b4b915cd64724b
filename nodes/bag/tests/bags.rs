//! Reading real rosbag2 recordings, writing bags and reading them back, and damaged bags.

use std::path::{Path, PathBuf};

use plantstereo_bag::{BagReader, BagWriter, Compression, WriterOptions};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::cdr::{decode_any, encode_any};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use serde::{Deserialize, Serialize};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/rosbag2")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plantstereo-bag-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `std_msgs/msg/String`.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct StringMsg {
    data: String,
}

/// `rcl_interfaces/msg/Log`.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Log {
    stamp: Time,
    level: u8,
    name: String,
    msg: String,
    file: String,
    function: String,
    line: u32,
}

/// `test_msgs/msg/BasicTypes`.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct BasicTypes {
    bool_value: bool,
    byte_value: u8,
    char_value: u8,
    float32_value: f32,
    float64_value: f64,
    int8_value: i8,
    uint8_value: u8,
    int16_value: i16,
    uint16_value: u16,
    int32_value: i32,
    uint32_value: u32,
    int64_value: i64,
    uint64_value: u64,
}

/// `test_msgs/msg/Constants`: no fields, so CDR carries rosidl's one placeholder byte.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Constants {
    structure_needs_at_least_one_member: u8,
}

/// `test_msgs/msg/Arrays`: fixed arrays of every primitive, strings and nested messages (alignment stress).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Arrays {
    bool_values: [bool; 3],
    byte_values: [u8; 3],
    char_values: [u8; 3],
    float32_values: [f32; 3],
    float64_values: [f64; 3],
    int8_values: [i8; 3],
    uint8_values: [u8; 3],
    int16_values: [i16; 3],
    uint16_values: [u16; 3],
    int32_values: [i32; 3],
    uint32_values: [u32; 3],
    int64_values: [i64; 3],
    uint64_values: [u64; 3],
    string_values: [String; 3],
    basic_types_values: [BasicTypes; 3],
    constants_values: [Constants; 3],
    defaults_values: [BasicTypes; 3],
    bool_values_default: [bool; 3],
    byte_values_default: [u8; 3],
    char_values_default: [u8; 3],
    float32_values_default: [f32; 3],
    float64_values_default: [f64; 3],
    int8_values_default: [i8; 3],
    uint8_values_default: [u8; 3],
    int16_values_default: [i16; 3],
    uint16_values_default: [u16; 3],
    int32_values_default: [i32; 3],
    uint32_values_default: [u32; 3],
    int64_values_default: [i64; 3],
    uint64_values_default: [u64; 3],
    string_values_default: [String; 3],
    alignment_check: i32,
}

/// Decodes `raw` as `T` and re-encodes it: the bytes must be those rosbag2 recorded, except alignment
/// padding, which Fast-CDR leaves uninitialised (we write zeros there): at most 3 bytes may differ, each
/// one we wrote as 0, and re-decoding our bytes gives the same value.
fn reencodes<T: Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(
    raw: &[u8],
    type_name: &'static str,
) {
    let value: T = decode_any(raw, type_name).unwrap();
    let again = encode_any(&value, type_name).unwrap();
    assert!(
        raw.len() - again.len() <= 3,
        "{type_name}: {} trailing bytes",
        raw.len() - again.len()
    );
    let differing: Vec<usize> = (0..again.len()).filter(|&i| raw[i] != again[i]).collect();
    for &i in &differing {
        assert_eq!(again[i], 0, "{type_name}: byte {i} differs and is not padding");
    }
    assert!(
        differing.len() <= 3,
        "{type_name}: {} bytes differ",
        differing.len()
    );
    assert_eq!(decode_any::<T>(&again, type_name).unwrap(), value);
}

#[test]
fn talker_bag_messages_decode_and_reencode_identically() {
    let bag = BagReader::open(&fixture("talker")).unwrap();
    let messages = bag.messages().unwrap();
    assert_eq!(messages.len() as u64, bag.info.as_ref().unwrap().message_count);
    let strings: Vec<_> = messages.iter().filter(|m| m.topic == "/topic").collect();
    let logs: Vec<_> = messages.iter().filter(|m| m.topic == "/rosout").collect();
    assert_eq!((strings.len(), logs.len()), (10, 10));
    for m in &strings {
        assert_eq!(m.type_name, "std_msgs/msg/String");
        reencodes::<StringMsg>(&m.data, "std_msgs/msg/String");
    }
    let first: StringMsg = decode_any(&strings[0].data, "std_msgs/msg/String").unwrap();
    assert_eq!(first.data, "Hello, world! 0");
    for m in &logs {
        reencodes::<Log>(&m.data, "rcl_interfaces/msg/Log");
    }
    assert!(messages.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
}

#[test]
fn cdr_test_bag_basic_types_and_arrays_reencode_identically() {
    let bag = BagReader::open(&fixture("cdr_test")).unwrap();
    let messages = bag.messages().unwrap();
    assert_eq!(messages.len(), 7);
    let basic: Vec<_> = messages
        .iter()
        .filter(|m| m.type_name == "test_msgs/msg/BasicTypes")
        .collect();
    assert_eq!(basic.len(), 3);
    for m in basic {
        reencodes::<BasicTypes>(&m.data, "test_msgs/msg/BasicTypes");
    }
    let arrays: Vec<_> = messages
        .iter()
        .filter(|m| m.type_name == "test_msgs/msg/Arrays")
        .collect();
    assert_eq!(arrays.len(), 4);
    for m in &arrays {
        reencodes::<Arrays>(&m.data, "test_msgs/msg/Arrays");
    }
    let first: Arrays = decode_any(&arrays[0].data, "test_msgs/msg/Arrays").unwrap();
    assert_eq!(first.string_values_default, ["", "max value", "min value"]);
    assert_eq!(first.uint64_values_default, [0, 1, u64::MAX]);
}

fn sample_image(seq: u32) -> Image {
    Image {
        header: Header::new(
            Time {
                sec: 1_700_000_000,
                nanosec: seq * 66_666_666,
            },
            "zed_left",
        ),
        height: 4,
        width: 5,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 15,
        data: (0..60).map(|i| (i as u32 * 3 + seq) as u8).collect(),
    }
}

fn write_sample_bag(dir: &Path, compression: Compression, frames: u32) {
    let options = WriterOptions {
        compression,
        chunk_size: 4096,
        ..Default::default()
    };
    write_bag_with(dir, &options, frames);
}

fn write_bag_with(dir: &Path, options: &WriterOptions, frames: u32) {
    let mut writer = BagWriter::create(dir, options).unwrap();
    for seq in 0..frames {
        let t = 1_700_000_000_000_000_000 + seq as u64 * 66_666_666;
        writer
            .write("/zed/zed_node/left/image_rect_color", t, &sample_image(seq))
            .unwrap();
        if seq % 5 == 0 {
            writer
                .write("/zed/zed_node/left/camera_info", t, &CameraInfo::default())
                .unwrap();
        }
    }
    let info = writer.finish().unwrap();
    assert_eq!(info.message_count, (frames + frames.div_ceil(5)) as u64);
}

#[test]
fn written_bags_read_back_with_counts_times_and_bytes() {
    for compression in [Compression::None, Compression::Zstd] {
        let dir = scratch(&format!("{compression:?}"));
        write_sample_bag(&dir, compression, 30);
        let bag = BagReader::open(&dir).unwrap();
        let info = bag.info.as_ref().unwrap();
        assert_eq!(info.version, 5);
        assert_eq!(info.duration.nanoseconds, 29 * 66_666_666);
        let counts: Vec<(String, u64)> = info
            .topics_with_message_count
            .iter()
            .map(|t| (t.topic_metadata.name.clone(), t.message_count))
            .collect();
        assert_eq!(
            counts,
            [
                ("/zed/zed_node/left/camera_info".to_string(), 6),
                ("/zed/zed_node/left/image_rect_color".to_string(), 30)
            ]
        );
        let images: Vec<Image> = bag
            .messages()
            .unwrap()
            .iter()
            .filter(|m| m.topic.ends_with("image_rect_color"))
            .map(|m| m.decode().unwrap())
            .collect();
        assert_eq!(images.len(), 30);
        assert_eq!(images[7], sample_image(7));
        let err = bag.messages().unwrap()[0].decode::<CameraInfo>().unwrap_err();
        assert!(
            err.to_string().contains("not a sensor_msgs/msg/CameraInfo"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn truncated_bag_without_metadata_keeps_complete_messages() {
    let dir = scratch("truncated");
    write_sample_bag(&dir, Compression::Zstd, 200);
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let file = std::fs::read_dir(&dir).unwrap().next().unwrap().unwrap().path();
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let bag = BagReader::open(&dir).unwrap();
    assert!(bag.info.is_none());
    let messages = bag.messages().unwrap();
    assert!(
        messages.len() > 60 && messages.len() < 240,
        "{} messages survive",
        messages.len()
    );
    for (i, m) in messages
        .iter()
        .filter(|m| m.topic.ends_with("image_rect_color"))
        .enumerate()
    {
        assert_eq!(m.decode::<Image>().unwrap(), sample_image(i as u32));
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_bags_are_named() {
    let missing = BagReader::open(Path::new("/nonexistent/bag")).unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/bag"));
    let dir = scratch("garbage");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("x_0.mcap"), b"not an mcap file at all").unwrap();
    let err = BagReader::open(&dir).unwrap().messages().unwrap_err();
    assert!(format!("{err:#}").contains("x_0.mcap"), "{err:#}");
    std::fs::write(
        dir.join("metadata.yaml"),
        BagReader::open(&fixture("talker"))
            .unwrap()
            .info
            .unwrap()
            .to_yaml()
            .replace("storage_identifier: mcap", "storage_identifier: sqlite3"),
    )
    .unwrap();
    let err = BagReader::open(&dir).unwrap_err();
    assert!(
        err.to_string().contains("storage 'sqlite3' is not supported"),
        "{err}"
    );
    let Err(err) = BagWriter::create(&dir, &WriterOptions::default()) else {
        panic!("overwrote a bag")
    };
    assert!(err.to_string().contains("already exists"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn size_based_splitting_keeps_every_message_in_order() {
    let dir = scratch("split");
    let options = WriterOptions {
        chunk_size: 1024,
        max_file_size: Some(2000),
        ..Default::default()
    };
    write_bag_with(&dir, &options, 120);
    let bag = BagReader::open(&dir).unwrap();
    let info = bag.info.clone().unwrap();
    assert!(
        info.relative_file_paths.len() > 3,
        "{:?}",
        info.relative_file_paths
    );
    assert_eq!(info.files.iter().map(|f| f.message_count).sum::<u64>(), 144);
    assert_eq!(
        info.relative_file_paths[1],
        "split_1.mcap".replace("split", dir.file_name().unwrap().to_str().unwrap())
    );
    let images = bag
        .decoded::<Image>("/zed/zed_node/left/image_rect_color")
        .unwrap();
    assert_eq!(images.len(), 120);
    for (i, (_, img)) in images.iter().enumerate() {
        assert_eq!(img, &sample_image(i as u32));
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn reindex_rebuilds_metadata_and_repairs_a_cut_file() {
    let dir = scratch("reindex");
    write_sample_bag(&dir, Compression::Zstd, 200);
    let original = BagReader::open(&dir).unwrap().info.unwrap();
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let report = plantstereo_bag::reindex::reindex(&dir).unwrap();
    assert!(report.repaired.is_empty());
    assert_eq!(report.info.message_count, original.message_count);
    // The same topics; the rebuilt metadata also has each type's hash from its MCAP channel
    // (`topic_type_hash`), which the version 5 metadata.yaml written first has no key for.
    let without_hash = |topics: &[plantstereo_bag::metadata::TopicWithCount]| {
        topics
            .iter()
            .map(|t| {
                let mut t = t.clone();
                t.topic_metadata.type_description_hash.clear();
                t
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(
        without_hash(&report.info.topics_with_message_count),
        without_hash(&original.topics_with_message_count)
    );
    for t in &report.info.topics_with_message_count {
        let md = &t.topic_metadata;
        assert_eq!(
            md.type_description_hash,
            plantstereo_bag::type_description_hash(&md.type_name)
        );
        assert!(md.type_description_hash.starts_with("RIHS01_"), "{md:?}");
    }
    assert_eq!(report.info.duration, original.duration);

    let file = dir.join(&original.relative_file_paths[0]);
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let survivors = BagReader::open(&dir).unwrap().messages().unwrap().len() as u64;
    let report = plantstereo_bag::reindex::reindex(&dir).unwrap();
    assert_eq!(report.repaired.len(), 1);
    assert_eq!(report.info.message_count, survivors);
    let again = BagReader::open(&dir).unwrap();
    let scans = again.visit(|_, _| Ok(true)).unwrap();
    assert!(!scans[0].truncated, "the repaired file has its footer again");
    assert_eq!(scans[0].messages, survivors);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unsupported_encapsulation_is_an_error_naming_file_and_topic() {
    let dir = scratch("bigendian");
    let mut writer = BagWriter::create(&dir, &WriterOptions::default()).unwrap();
    writer
        .add_topic("/be", <Header as plantstereo_msgs::RosMessage>::DEF, "")
        .unwrap();
    writer
        .write_raw(
            "/be",
            1,
            1,
            &[0x00, 0x00, 0x00, 0x00, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0],
        )
        .unwrap();
    writer.finish().unwrap();
    let err = BagReader::open(&dir).unwrap().messages().unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("_0.mcap") && text.contains("/be") && text.contains("big-endian"),
        "{text}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn corrupt_chunk_is_an_error_naming_the_file() {
    let dir = scratch("corrupt");
    write_sample_bag(&dir, Compression::Zstd, 200);
    let file = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let mut bytes = std::fs::read(&file).unwrap();
    let middle = bytes.len() / 3;
    for b in &mut bytes[middle..middle + 64] {
        *b ^= 0x5a;
    }
    std::fs::write(&file, &bytes).unwrap();
    let err = BagReader::open(&dir).unwrap().messages().unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("_0.mcap") && text.contains("damaged after"),
        "{text}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

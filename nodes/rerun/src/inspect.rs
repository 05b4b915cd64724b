//! Reads an `.rrd` back: per entity, the rows logged, the instances per row (points, scalars), the
//! scalar values and the image sizes — what tests and operators check a recording against.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use serde::Serialize;

/// What one entity holds, over the whole recording (static and temporal rows together).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct EntitySummary {
    pub rows: usize,
    /// Components logged (archetype:field), each with its row count.
    pub components: BTreeMap<String, usize>,
    /// Points per row (Points3D).
    pub points: Vec<usize>,
    /// Every scalar value, in order (Scalars).
    pub scalars: Vec<f64>,
    /// [width, height] per row (Image, DepthImage, and the encoded ones, read from their headers).
    pub image_sizes: Vec<[u32; 2]>,
    /// Bytes of image data held (raw buffers and encoded blobs, before the file's own compression).
    pub image_bytes: usize,
}

/// Width and height of an encoded image (JPEG, PNG), from its header.
fn encoded_size(bytes: &[u8]) -> anyhow::Result<[u32; 2]> {
    let (w, h) = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()?
        .into_dimensions()?;
    Ok([w, h])
}

/// The encoded images (blobs) logged to one entity, in order: what tests decode to compare with
/// the messages.
pub fn blobs(path: &Path, entity: &str) -> anyhow::Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for_each_chunk(path, |chunk| {
        if chunk.entity_path().to_string() == entity {
            for descriptor in chunk.component_descriptors() {
                if descriptor.component.to_string().ends_with("Image:blob") {
                    for blobs in chunk.iter_component::<rerun::components::Blob>(descriptor.component) {
                        out.extend(blobs.iter().map(|b| b.0.to_vec()));
                    }
                }
            }
        }
        Ok(())
    })?;
    Ok(out)
}

/// Calls `visit` with each chunk of the recording store of a file, in order, one at a time (memory
/// stays flat however large the file).
fn for_each_chunk(path: &Path, mut visit: impl FnMut(Chunk) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let decoder = DecoderApp::decode_eager(std::io::BufReader::new(file))
        .with_context(|| format!("{}: not an .rrd recording", path.display()))?;
    for msg in decoder {
        let msg = msg.with_context(|| format!("{}: damaged recording", path.display()))?;
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            continue;
        };
        if store.kind() == rerun::StoreKind::Recording {
            visit(Chunk::from_arrow_msg(arrow)?)?;
        }
    }
    Ok(())
}

/// The entities of a recording file, by path. Blueprint stores are left out.
pub fn summarize(path: &Path) -> anyhow::Result<BTreeMap<String, EntitySummary>> {
    let mut out: BTreeMap<String, EntitySummary> = BTreeMap::new();
    for_each_chunk(path, |chunk| {
        let entry = out.entry(chunk.entity_path().to_string()).or_default();
        entry.rows += chunk.num_rows();
        for descriptor in chunk.component_descriptors() {
            let component = descriptor.component;
            let name = component.to_string();
            let rows = chunk.iter_component_offsets(component).count();
            *entry.components.entry(name.clone()).or_default() += rows;
            if name == "Points3D:positions" {
                entry
                    .points
                    .extend(chunk.iter_component_offsets(component).map(|span| span.len));
            } else if name == "Scalars:scalars" {
                for values in chunk.iter_slices::<f64>(component) {
                    entry.scalars.extend_from_slice(values);
                }
            } else if name.ends_with("Image:format") {
                for formats in chunk.iter_component::<rerun::components::ImageFormat>(component) {
                    entry
                        .image_sizes
                        .extend(formats.iter().map(|f| [f.width, f.height]));
                }
            } else if name.ends_with("Image:buffer") {
                for buffers in chunk.iter_component::<rerun::components::ImageBuffer>(component) {
                    entry.image_bytes += buffers.iter().map(|b| b.0.len()).sum::<usize>();
                }
            } else if name.ends_with("Image:blob") {
                for blobs in chunk.iter_component::<rerun::components::Blob>(component) {
                    for blob in blobs.iter() {
                        entry.image_bytes += blob.0.len();
                        entry.image_sizes.push(encoded_size(&blob.0).with_context(|| {
                            format!(
                                "{}: {}: an image blob that does not decode",
                                path.display(),
                                chunk.entity_path()
                            )
                        })?);
                    }
                }
            }
        }
        Ok(())
    })?;
    anyhow::ensure!(
        !out.is_empty(),
        "{}: the recording holds no entities",
        path.display()
    );
    Ok(out)
}

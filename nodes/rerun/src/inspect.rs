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
    /// [width, height] per row (Image, DepthImage).
    pub image_sizes: Vec<[u32; 2]>,
}

/// The entities of a recording file, by path. Blueprint stores are left out.
pub fn summarize(path: &Path) -> anyhow::Result<BTreeMap<String, EntitySummary>> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let decoder = DecoderApp::decode_eager(std::io::BufReader::new(file))
        .with_context(|| format!("{}: not an .rrd recording", path.display()))?;
    let mut out: BTreeMap<String, EntitySummary> = BTreeMap::new();
    for msg in decoder {
        let msg = msg.with_context(|| format!("{}: damaged recording", path.display()))?;
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow)?;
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
            }
        }
    }
    anyhow::ensure!(
        !out.is_empty(),
        "{}: the recording holds no entities",
        path.display()
    );
    Ok(out)
}

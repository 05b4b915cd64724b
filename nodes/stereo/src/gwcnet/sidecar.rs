//! The JSON sidecar `export_gwcnet` writes beside the ONNX file: what the network expects (names,
//! normalisation, padding, maxdisp), checked at load and applied to every pair.

use std::path::Path;

use serde::Deserialize;

use super::{GwcNetError, Inputs, ModelSignature};

/// The sidecar, version 1.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub format: String,
    pub version: u32,
    /// Exported architecture, e.g. gwcnet-gc.
    pub model: String,
    /// Disparities the network covers: 0 ..= maxdisp − 1 (a multiple of 4).
    pub maxdisp: usize,
    /// Input names: left, then right.
    pub inputs: Vec<String>,
    pub output: String,
    pub layout: String,
    /// rgb or bgr.
    pub channels: String,
    /// Multiplier from 8-bit values, then (v·scale − mean) / std per channel (all in float32, as the
    /// exporter computes it).
    pub scale: f32,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// Height and width are zero-padded (top and right) to multiples of this.
    pub pad_multiple: usize,
    pub pad: String,
    pub pad_value: f32,
    pub opset: u32,
}

const FORMAT: &str = "plantstereo-gwcnet";

impl Sidecar {
    pub fn load(path: &Path) -> Result<Sidecar, GwcNetError> {
        let error = |message: String| GwcNetError::Sidecar {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| {
            error(format!(
                "cannot read it ({e}); export_gwcnet writes it beside the .onnx file"
            ))
        })?;
        let sidecar: Sidecar = serde_json::from_str(&text).map_err(|e| error(e.to_string()))?;
        sidecar.validate().map_err(error)?;
        Ok(sidecar)
    }

    fn validate(&self) -> Result<(), String> {
        if self.format != FORMAT || self.version != 1 {
            return Err(format!(
                "format {} version {}: expected {FORMAT} version 1",
                self.format, self.version
            ));
        }
        if self.maxdisp < 4 || !self.maxdisp.is_multiple_of(4) {
            return Err(format!(
                "maxdisp {} must be a positive multiple of 4 (the cost volume is built at 1/4 size)",
                self.maxdisp
            ));
        }
        if self.pad_multiple == 0 || !self.pad_multiple.is_multiple_of(16) {
            return Err(format!(
                "pad_multiple {} must be a multiple of 16 (features at 1/4, hourglasses down another 4×)",
                self.pad_multiple
            ));
        }
        if self.inputs.len() != 2 {
            return Err(format!(
                "inputs lists {} names, expected 2 (left, right)",
                self.inputs.len()
            ));
        }
        if self.layout != "NCHW" || self.pad != "top_right" {
            return Err(format!(
                "layout {} with pad {}: expected NCHW and top_right",
                self.layout, self.pad
            ));
        }
        if self.channels != "rgb" && self.channels != "bgr" {
            return Err(format!("channels {}: expected rgb or bgr", self.channels));
        }
        for (name, values) in [("mean", &self.mean), ("std", &self.std)] {
            if values.len() != 3 {
                return Err(format!(
                    "{name} has {} values, expected 3 (one per channel)",
                    values.len()
                ));
            }
        }
        if self.std.iter().any(|s| !s.is_normal()) || !self.scale.is_normal() {
            return Err("std and scale must be non-zero finite numbers".into());
        }
        Ok(())
    }

    /// The loaded model agrees with the sidecar: its input count and names, output, exporter metadata and
    /// any fixed input sizes.
    pub(crate) fn check(&self, model: &ModelSignature) -> Result<(), String> {
        if model.inputs.len() != 2 {
            return Err(format!(
                "the model has {} inputs ({}), the sidecar expects 2 ({})",
                model.inputs.len(),
                model.inputs.join(", "),
                self.inputs.join(", ")
            ));
        }
        if model.inputs != self.inputs {
            return Err(format!(
                "the model's inputs are {}, the sidecar says {}",
                model.inputs.join(", "),
                self.inputs.join(", ")
            ));
        }
        if model.outputs.first() != Some(&self.output) {
            return Err(format!(
                "the model's first output is {}, the sidecar says {}",
                model.outputs.first().map_or("missing", String::as_str),
                self.output
            ));
        }
        for (key, expected) in [
            ("plantstereo.maxdisp", self.maxdisp),
            ("plantstereo.pad_multiple", self.pad_multiple),
        ] {
            if let Some((_, value)) = model.metadata.iter().find(|(k, _)| k == key) {
                if value.parse::<usize>() != Ok(expected) {
                    return Err(format!(
                        "the model was exported with {key} = {value}, the sidecar says {expected}"
                    ));
                }
            }
        }
        for (name, size) in model.inputs.iter().zip(&model.fixed_sizes) {
            if let Some((h, w)) = size {
                if !h.is_multiple_of(self.pad_multiple) || !w.is_multiple_of(self.pad_multiple) {
                    return Err(format!(
                        "input {name} has a fixed size {w}×{h}, not a multiple of pad_multiple {}",
                        self.pad_multiple
                    ));
                }
            }
        }
        Ok(())
    }

    /// Normalised, padded network inputs for a pair of equal size.
    pub fn inputs(&self, left: &image::RgbImage, right: &image::RgbImage) -> Result<Inputs, GwcNetError> {
        let (w, h) = (left.width() as usize, left.height() as usize);
        let round_up = |v: usize| v.div_ceil(self.pad_multiple) * self.pad_multiple;
        let (height, width) = (round_up(h), round_up(w));
        if width <= self.maxdisp {
            return Err(GwcNetError::Input(format!(
                "{w}×{h} pads to width {width}, which must exceed maxdisp {}",
                self.maxdisp
            )));
        }
        let top = height - h;
        let plane = height * width;
        let order: [usize; 3] = if self.channels == "bgr" {
            [2, 1, 0]
        } else {
            [0, 1, 2]
        };
        // Per channel, the normalised value of each 8-bit level.
        let levels: Vec<[f32; 256]> = order
            .iter()
            .enumerate()
            .map(|(c, _)| std::array::from_fn(|v| (v as f32 * self.scale - self.mean[c]) / self.std[c]))
            .collect();
        let convert = |img: &image::RgbImage| {
            let mut out = vec![self.pad_value; 3 * plane];
            for (c, &source) in order.iter().enumerate() {
                let channel = &mut out[c * plane..(c + 1) * plane];
                for (y, row) in img.rows().enumerate() {
                    let dst = &mut channel[(y + top) * width..(y + top) * width + w];
                    for (d, p) in dst.iter_mut().zip(row) {
                        *d = levels[c][p.0[source] as usize];
                    }
                }
            }
            out
        };
        Ok(Inputs {
            left: convert(left),
            right: convert(right),
            height,
            width,
            top,
        })
    }
}

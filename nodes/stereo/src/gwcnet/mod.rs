//! GwcNet from an exported ONNX model: the sidecar's contract (normalisation, padding, maxdisp), pre- and
//! post-processing with the disparity offset, and the runtimes (tract; ONNX Runtime with feature `ort`).

mod sidecar;
mod tract_engine;

#[cfg(feature = "ort")]
mod ort_engine;

use std::path::{Path, PathBuf};

pub use sidecar::Sidecar;

use crate::DisparityMap;

/// Why a model cannot be loaded or a pair cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GwcNetError {
    #[error("GwcNet sidecar {path}: {message}")]
    Sidecar { path: PathBuf, message: String },
    #[error("GwcNet model {path}: {message}")]
    Model { path: PathBuf, message: String },
    #[error("GwcNet runtime {runtime}: {message}")]
    Runtime { runtime: &'static str, message: String },
    #[error("GwcNet input: {0}")]
    Input(String),
}

/// Where inference runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Runtime {
    /// tract, pure Rust, CPU.
    Tract,
    /// ONNX Runtime (feature `ort`, library from `ORT_DYLIB_PATH`) with one execution provider.
    Ort(Device),
}

/// ONNX Runtime execution providers; each is registered with error-on-failure, so a missing GPU is an
/// error at load, never a silent CPU fallback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    Cpu,
    Cuda,
    TensorRt,
}

impl Runtime {
    /// From the `runtime` (tract | ort) and `device` (cpu | cuda | tensorrt) settings.
    pub fn parse(runtime: &str, device: &str) -> Result<Runtime, String> {
        let device = match device {
            "cpu" => Device::Cpu,
            "cuda" => Device::Cuda,
            "tensorrt" => Device::TensorRt,
            other => return Err(format!("device '{other}': expected cpu, cuda or tensorrt")),
        };
        match (runtime, device) {
            ("tract", Device::Cpu) => Ok(Runtime::Tract),
            ("tract", _) => {
                Err("runtime tract runs on the CPU only: use runtime ort for cuda or tensorrt".into())
            }
            ("ort", device) => Ok(Runtime::Ort(device)),
            (other, _) => Err(format!("runtime '{other}': expected tract or ort")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Runtime::Tract => "tract",
            Runtime::Ort(Device::Cpu) => "ort (cpu)",
            Runtime::Ort(Device::Cuda) => "ort (cuda)",
            Runtime::Ort(Device::TensorRt) => "ort (tensorrt)",
        }
    }
}

/// Input and output names, counts and fixed sizes of a loaded model, checked against the sidecar.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ModelSignature {
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    /// Fixed height and width of each input, where the model has them.
    pub fixed_sizes: Vec<Option<(usize, usize)>>,
    /// `plantstereo.*` metadata written by the exporter.
    pub metadata: Vec<(String, String)>,
}

enum Engine {
    Tract(tract_engine::TractEngine),
    #[cfg(feature = "ort")]
    Ort(ort_engine::OrtEngine),
}

/// A loaded GwcNet: one pair at a time.
pub struct GwcNet {
    sidecar: Sidecar,
    engine: Engine,
    runtime: Runtime,
}

impl std::fmt::Debug for GwcNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GwcNet")
            .field("runtime", &self.runtime)
            .field("maxdisp", &self.sidecar.maxdisp)
            .finish()
    }
}

/// Network inputs: two 1×3×H×W planes, zero-padded on top and right.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    pub left: Vec<f32>,
    pub right: Vec<f32>,
    pub height: usize,
    pub width: usize,
    /// Rows added on top.
    pub top: usize,
}

impl GwcNet {
    /// Loads `model` (.onnx) with its sidecar (same name, .json) on `runtime` with `threads` (0: every
    /// core); checks the model against the sidecar.
    pub fn load(model: &Path, runtime: Runtime, threads: usize) -> Result<GwcNet, GwcNetError> {
        let sidecar = Sidecar::load(&model.with_extension("json"))?;
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let (engine, signature) = match runtime {
            Runtime::Tract => {
                let engine = tract_engine::TractEngine::load(model, threads)?;
                let signature = engine.signature().clone();
                (Engine::Tract(engine), signature)
            }
            #[cfg(feature = "ort")]
            Runtime::Ort(device) => {
                let engine = ort_engine::OrtEngine::load(model, device, threads)?;
                let signature = engine.signature().clone();
                (Engine::Ort(engine), signature)
            }
            #[cfg(not(feature = "ort"))]
            Runtime::Ort(_) => {
                return Err(GwcNetError::Runtime {
                    runtime: runtime.name(),
                    message: "this build has no ONNX Runtime: rebuild with `--features ort`".into(),
                })
            }
        };
        sidecar.check(&signature).map_err(|message| GwcNetError::Model {
            path: model.to_path_buf(),
            message,
        })?;
        Ok(GwcNet {
            sidecar,
            engine,
            runtime,
        })
    }

    pub fn sidecar(&self) -> &Sidecar {
        &self.sidecar
    }

    pub fn runtime(&self) -> Runtime {
        self.runtime
    }

    /// Disparity of the pair, searched over `offset ..= offset + maxdisp − 1`: the right view is shifted
    /// `offset` px before inference and the offset added back; NaN where the match would leave the right
    /// image (which includes the left border x < offset).
    pub fn compute(
        &mut self,
        left: &image::RgbImage,
        right: &image::RgbImage,
        offset: u32,
    ) -> Result<DisparityMap, GwcNetError> {
        let raw = self.network_disparity(left, &shift_right(right, offset))?;
        Ok(with_offset(raw, offset))
    }

    /// The network's own output for the pair, cropped back to the image (no offset, no invalidation).
    pub fn network_disparity(
        &mut self,
        left: &image::RgbImage,
        right: &image::RgbImage,
    ) -> Result<DisparityMap, GwcNetError> {
        if left.dimensions() != right.dimensions() {
            return Err(GwcNetError::Input(format!(
                "left image is {}×{} but right is {}×{}",
                left.width(),
                left.height(),
                right.width(),
                right.height()
            )));
        }
        let inputs = self.sidecar.inputs(left, right)?;
        let output = match &mut self.engine {
            Engine::Tract(e) => e.run(&inputs),
            #[cfg(feature = "ort")]
            Engine::Ort(e) => e.run(&inputs),
        }
        .map_err(|message| GwcNetError::Runtime {
            runtime: self.runtime.name(),
            message,
        })?;
        let (w, h) = (left.width() as usize, left.height() as usize);
        if output.len() != inputs.height * inputs.width {
            return Err(GwcNetError::Runtime {
                runtime: self.runtime.name(),
                message: format!(
                    "output has {} values, expected {}×{} for the padded input",
                    output.len(),
                    inputs.height,
                    inputs.width
                ),
            });
        }
        let mut data = Vec::with_capacity(w * h);
        for row in output.chunks_exact(inputs.width).skip(inputs.top).take(h) {
            data.extend_from_slice(&row[..w]);
        }
        Ok(DisparityMap {
            width: w,
            height: h,
            data,
        })
    }
}

/// The right view moved `offset` px to the right (right'(x) = right(x − offset)); the uncovered left
/// columns are black and come out invalid.
pub fn shift_right(right: &image::RgbImage, offset: u32) -> image::RgbImage {
    if offset == 0 {
        return right.clone();
    }
    let (w, h) = right.dimensions();
    image::RgbImage::from_fn(w, h, |x, y| {
        if x >= offset {
            *right.get_pixel(x - offset, y)
        } else {
            image::Rgb([0, 0, 0])
        }
    })
}

/// Network disparity + `offset`, NaN where x − d < 0 (no right pixel to match) or not finite.
pub fn with_offset(mut map: DisparityMap, offset: u32) -> DisparityMap {
    let width = map.width;
    for (k, d) in map.data.iter_mut().enumerate() {
        let x = k % width;
        let total = *d + offset as f32;
        *d = if d.is_finite() && total <= x as f32 && x as u32 >= offset {
            total
        } else {
            f32::NAN
        };
    }
    map
}

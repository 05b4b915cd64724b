//! GwcNet on ONNX Runtime (feature `ort`): the library is loaded at run time from `ORT_DYLIB_PATH`,
//! one environment per process, and the chosen execution provider must register or loading fails.

use std::path::Path;
use std::sync::OnceLock;

use ort::ep;
use ort::session::Session;
use ort::value::TensorRef;

use super::{Device, GwcNetError, Inputs, ModelSignature};

pub(crate) struct OrtEngine {
    session: Session,
    signature: ModelSignature,
}

/// The process's ONNX Runtime environment (ONNX Runtime allows one), or why it could not start.
fn environment() -> Result<&'static ort::environment::Environment, String> {
    static ENVIRONMENT: OnceLock<Result<ort::environment::Environment, String>> = OnceLock::new();
    ENVIRONMENT
        .get_or_init(|| {
            let library = std::env::var_os("ORT_DYLIB_PATH").ok_or_else(|| {
                "ORT_DYLIB_PATH is not set: point it at libonnxruntime.so (for example the one in the \
                 onnxruntime wheel, onnxruntime/capi/libonnxruntime.so.*)"
                    .to_string()
            })?;
            let builder = ort::init_from(&library).map_err(|e| {
                format!(
                    "cannot load ONNX Runtime from {}: {e}",
                    Path::new(&library).display()
                )
            })?;
            builder
                .with_name("plantstereo")
                .build()
                .map_err(|e| format!("cannot start ONNX Runtime: {e}"))
        })
        .as_ref()
        .map_err(Clone::clone)
}

impl OrtEngine {
    pub fn load(path: &Path, device: Device, threads: usize) -> Result<OrtEngine, GwcNetError> {
        let runtime = super::Runtime::Ort(device).name();
        let fail = |message: String| GwcNetError::Runtime { runtime, message };
        let env = environment().map_err(fail)?;
        let provider = match device {
            Device::Cpu => ep::CPU::default().build(),
            Device::Cuda => ep::CUDA::default().build(),
            Device::TensorRt => ep::TensorRT::default().build(),
        }
        .error_on_failure();
        let mut builder = Session::builder(env)
            .and_then(|b| b.with_intra_threads(threads).map_err(ort::Error::from))
            .and_then(|b| b.with_execution_providers([provider]).map_err(ort::Error::from))
            .map_err(|e| fail(format!("cannot register the {device:?} execution provider: {e}")))?;
        let session = builder.commit_from_file(path).map_err(|e| GwcNetError::Model {
            path: path.to_path_buf(),
            message: format!("ONNX Runtime cannot load it: {e}"),
        })?;
        let signature = signature(&session);
        Ok(OrtEngine { session, signature })
    }

    pub fn signature(&self) -> &ModelSignature {
        &self.signature
    }

    pub fn run(&mut self, inputs: &Inputs) -> Result<Vec<f32>, String> {
        let shape = [1usize, 3, inputs.height, inputs.width];
        let left = TensorRef::from_array_view((shape, inputs.left.as_slice())).map_err(|e| e.to_string())?;
        let right =
            TensorRef::from_array_view((shape, inputs.right.as_slice())).map_err(|e| e.to_string())?;
        let names = (self.signature.inputs[0].clone(), self.signature.inputs[1].clone());
        let outputs = self
            .session
            .run(ort::inputs![names.0 => left, names.1 => right])
            .map_err(|e| format!("inference failed: {e}"))?;
        let (_, values) = outputs[0]
            .try_extract_tensor::<f32>()
            .map_err(|e| format!("output is not float32: {e}"))?;
        Ok(values.to_vec())
    }
}

fn signature(session: &Session) -> ModelSignature {
    let fixed_sizes = session
        .inputs()
        .iter()
        .map(|input| {
            let dims = input.dtype().tensor_shape()?;
            let (h, w) = (*dims.get(2)?, *dims.get(3)?);
            (h > 0 && w > 0).then_some((h as usize, w as usize))
        })
        .collect();
    let metadata = session
        .metadata()
        .ok()
        .map(|m| {
            [
                "plantstereo.maxdisp",
                "plantstereo.pad_multiple",
                "plantstereo.model",
            ]
            .into_iter()
            .filter_map(|k| m.custom(k).map(|v| (k.to_string(), v)))
            .collect()
        })
        .unwrap_or_default();
    ModelSignature {
        inputs: session.inputs().iter().map(|i| i.name().to_string()).collect(),
        outputs: session.outputs().iter().map(|o| o.name().to_string()).collect(),
        fixed_sizes,
        metadata,
    }
}

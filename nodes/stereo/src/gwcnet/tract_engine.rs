//! GwcNet on tract (pure Rust, CPU): the ONNX graph is parsed once and optimised for each input size
//! it meets (a camera keeps one size, so that happens once).

use std::path::Path;
use std::sync::Arc;

use tract_linalg::multithread::{multithread_tract_scope, Executor};
use tract_onnx::prelude::*;

use super::{GwcNetError, Inputs, ModelSignature};

type Plan = Arc<TypedRunnableModel>;

pub(crate) struct TractEngine {
    model: InferenceModel,
    signature: ModelSignature,
    executor: Executor,
    /// The plan for the last input size (height, width).
    plan: Option<((usize, usize), Plan)>,
}

impl TractEngine {
    pub fn load(path: &Path, threads: usize) -> Result<TractEngine, GwcNetError> {
        let model = tract_onnx::onnx()
            .model_for_path(path)
            .map_err(|e| GwcNetError::Model {
                path: path.to_path_buf(),
                message: format!("tract cannot read it: {e:#}"),
            })?;
        let signature = signature(&model).map_err(|e| GwcNetError::Model {
            path: path.to_path_buf(),
            message: format!("{e:#}"),
        })?;
        let executor = if threads > 1 {
            Executor::multithread_with_name(threads, "gwcnet-tract")
        } else {
            Executor::SingleThread
        };
        Ok(TractEngine {
            model,
            signature,
            executor,
            plan: None,
        })
    }

    pub fn signature(&self) -> &ModelSignature {
        &self.signature
    }

    fn plan_for(&mut self, height: usize, width: usize) -> Result<Plan, String> {
        if let Some((size, plan)) = &self.plan {
            if *size == (height, width) {
                return Ok(plan.clone());
            }
        }
        let fact = f32::fact([1, 3, height, width]);
        let plan = self
            .model
            .clone()
            .with_input_fact(0, fact.clone().into())
            .and_then(|m| m.with_input_fact(1, fact.into()))
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(|e| format!("cannot prepare the model for {width}×{height} inputs: {e:#}"))?;
        self.plan = Some(((height, width), plan.clone()));
        Ok(plan)
    }

    pub fn run(&mut self, inputs: &Inputs) -> Result<Vec<f32>, String> {
        let plan = self.plan_for(inputs.height, inputs.width)?;
        let shape = [1, 3, inputs.height, inputs.width];
        let tensor = |data: &[f32]| Tensor::from_shape(&shape, data).map(TValue::from);
        let (left, right) = (
            tensor(&inputs.left).map_err(|e| e.to_string())?,
            tensor(&inputs.right).map_err(|e| e.to_string())?,
        );
        let outputs = multithread_tract_scope(self.executor.clone(), || plan.run(tvec![left, right]))
            .map_err(|e| format!("inference failed: {e:#}"))?;
        let output = outputs.first().ok_or("the model returned no output")?;
        let values = output
            .try_as_plain_ram()
            .and_then(|v| v.as_slice::<f32>().map(<[f32]>::to_vec))
            .map_err(|e| format!("output is not float32: {e:#}"))?;
        Ok(values)
    }
}

fn signature(model: &InferenceModel) -> TractResult<ModelSignature> {
    let name = |outlet: &OutletId| model.node(outlet.node).name.clone();
    let inputs = model.input_outlets()?.iter().map(name).collect();
    let outputs = model
        .output_outlets()?
        .iter()
        .map(|o| model.outlet_label(*o).map_or_else(|| name(o), str::to_string))
        .collect();
    let mut fixed_sizes = Vec::new();
    for i in 0..model.input_outlets()?.len() {
        let shape = model.input_fact(i)?.shape.as_concrete_finite()?;
        fixed_sizes.push(shape.filter(|s| s.len() == 4).map(|s| (s[2], s[3])));
    }
    let metadata = model
        .properties
        .iter()
        .filter_map(|(k, v)| {
            let key = k.strip_prefix("onnx.metadata_props.")?;
            let value = v.try_as_plain_ram().ok()?.to_scalar::<String>().ok()?.clone();
            Some((key.to_string(), value))
        })
        .collect();
    Ok(ModelSignature {
        inputs,
        outputs,
        fixed_sizes,
        metadata,
    })
}

//! [`FlowModel`]: one ONNX graph of the GyroFlow+ contract, loaded, checked and optimised once
//! by tract, then run on many frame pairs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use gyrofuse_core::{FieldMode, FieldSettings};
use tract_linalg::multithread::Executor;
use tract_onnx::pb;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::runtime::RunOptions;

use crate::error::RuntimeError;
use crate::homography::fit_homography;
use crate::resize::{flow_to_planar, planar_to_interleaved, resize_planar, rgb8_to_planar};

/// The graph's inputs, in the order [`FlowModel`] feeds them.
pub const INPUTS: [&str; 3] = ["frame_a", "frame_b", "gyro_field"];
/// The graph's outputs, in the order [`FlowModel`] reads them.
pub const OUTPUTS: [&str; 3] = ["flow", "fusion_map", "homography_field"];
/// The optional output `[1, 2, H, W]` px: the network's flow before its motion search (graphs
/// exported since it exists have it; [`FlowOutput::network_flow`]).
pub const NETWORK_FLOW: &str = "network_flow";
/// Grid step of the homography fit, px (as `gyrofuse_py.training.predict.run_pair`).
pub const FIT_STEP: usize = 8;

/// How a model runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Threads of tract's matrix products (and element-wise ops): 1 runs on the calling thread;
    /// more start a private rayon pool of that size for this model; 0 takes
    /// `std::thread::available_parallelism`.
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self { threads: 1 }
    }
}

/// The weights' number format, from `gyrofuse.precision`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// float32 weights.
    F32,
    /// int8 (quantised) weights; inputs and outputs stay float32.
    Int8,
}

/// What the metadata of a loaded model says.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// Network input width, px.
    pub input_width: usize,
    /// Network input height, px.
    pub input_height: usize,
    /// The gyro field mode the network was trained with (`gyrofuse.gyro_mode`).
    pub gyro_mode: FieldMode,
    /// `gyrofuse.precision`.
    pub precision: Precision,
    /// `gyrofuse.network`: the network's configuration as JSON.
    pub network: String,
    /// Whether the graph has the [`NETWORK_FLOW`] output.
    pub has_network_flow: bool,
    /// Threads the model runs on.
    pub threads: usize,
}

/// A borrowed interleaved RGB8 frame.
#[derive(Clone, Copy, Debug)]
pub struct RgbView<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
}

impl<'a> RgbView<'a> {
    /// A tightly packed `width × height` RGB8 frame (`data.len() == 3·width·height`).
    pub fn new(data: &'a [u8], width: usize, height: usize) -> Result<Self, RuntimeError> {
        Self::with_stride(data, width, height, 3 * width)
    }

    /// A `width × height` RGB8 frame whose rows start `stride` bytes apart.
    pub fn with_stride(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, RuntimeError> {
        if width == 0 || height == 0 {
            return Err(RuntimeError::FrameSize(format!("a frame of {width}×{height} pixels")));
        }
        if stride < 3 * width {
            return Err(RuntimeError::FrameSize(format!(
                "a row stride of {stride} bytes is shorter than {width} RGB pixels"
            )));
        }
        let needed = stride * (height - 1) + 3 * width;
        if data.len() < needed {
            return Err(RuntimeError::FrameSize(format!(
                "a {width}×{height} RGB8 frame with stride {stride} needs {needed} bytes, not {}",
                data.len()
            )));
        }
        Ok(Self { data, width, height, stride })
    }

    /// Width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> usize {
        self.height
    }
}

/// Where the time of one [`FlowModel::run`] went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Resizing frames and gyro field to the network's size.
    pub preprocess: Duration,
    /// tract.
    pub network: Duration,
    /// Resizing the outputs to the frame size and fitting the homography.
    pub postprocess: Duration,
}

/// The network's outputs at the frame size.
#[derive(Clone, Debug)]
pub struct FlowOutput {
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
    /// The fused forward flow a → b, interleaved `height × width × 2`, px: the frame-size gyro
    /// field plus the network's residual `flow − gyro_field` resized to the frame size.
    pub flow: Vec<f32>,
    /// The network's own flow before the graph's motion search, built like `flow` (equal to it
    /// when the graph has no search); `None` for a graph without the [`NETWORK_FLOW`] output.
    pub network_flow: Option<Vec<f32>>,
    /// The SGF fusion map (weight of the image-based flow), `height × width`, in [0, 1].
    pub fusion_map: Vec<f32>,
    /// The homography decoder's dense field, built like `flow`.
    pub homography_field: Vec<f32>,
    /// The 3×3 homography (row-major, `h33 = 1`) fitted to `homography_field` on every 8th
    /// pixel; NaN when the field is degenerate.
    pub homography: [f64; 9],
    /// Where the time went.
    pub timings: Timings,
}

/// A GyroFlow+ ONNX model, optimised for its fixed input size.
pub struct FlowModel {
    plan: Arc<TypedRunnableModel>,
    info: ModelInfo,
}

impl std::fmt::Debug for FlowModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlowModel").field("info", &self.info).finish_non_exhaustive()
    }
}

impl FlowModel {
    /// Loads an `.onnx` file (see [`FlowModel::from_bytes`]).
    pub fn from_path(path: impl AsRef<Path>, options: &Options) -> Result<Self, RuntimeError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| RuntimeError::Io(path.to_path_buf(), e))?;
        Self::from_bytes(&bytes, options)
    }

    /// Loads a model from its ONNX bytes (an app's asset): checks the metadata and the inputs
    /// and outputs against the contract, fixes the input shapes, optimises and plans it.
    pub fn from_bytes(bytes: &[u8], options: &Options) -> Result<Self, RuntimeError> {
        let proto = decode(bytes)?;
        let mut info = read_metadata(&proto)?;
        let (w, h) = (info.input_width, info.input_height);
        let graph = proto.graph.as_ref().ok_or_else(|| RuntimeError::NotOnnx("no graph".into()))?;
        let inputs: Vec<(&str, Vec<usize>)> = vec![
            (INPUTS[0], vec![1, 3, h, w]),
            (INPUTS[1], vec![1, 3, h, w]),
            (INPUTS[2], vec![1, 2, h, w]),
        ];
        let mut outputs: Vec<(&str, Vec<usize>)> = vec![
            (OUTPUTS[0], vec![1, 2, h, w]),
            (OUTPUTS[1], vec![1, 1, h, w]),
            (OUTPUTS[2], vec![1, 2, h, w]),
        ];
        info.has_network_flow = graph.output.iter().any(|v| v.name == NETWORK_FLOW);
        if info.has_network_flow {
            outputs.push((NETWORK_FLOW, vec![1, 2, h, w]));
        }
        for (name, shape) in &inputs {
            let vi = graph
                .input
                .iter()
                .find(|v| v.name == *name)
                .ok_or_else(|| RuntimeError::MissingInput(name.to_string()))?;
            check_declared(vi, shape)?;
        }
        for (name, shape) in &outputs {
            let vi = graph
                .output
                .iter()
                .find(|v| v.name == *name)
                .ok_or_else(|| RuntimeError::MissingOutput(name.to_string()))?;
            check_declared(vi, shape)?;
        }

        let onnx = tract_onnx::onnx();
        let model = onnx.model_for_proto_model(&proto).map_err(|e| load_error(&e))?;
        let unimplemented: Vec<String> = model
            .nodes()
            .iter()
            .filter_map(|n| {
                n.op.name()
                    .strip_prefix("Unimplemented(")
                    .map(|s| s.trim_end_matches(')').to_string())
            })
            .collect();
        if !unimplemented.is_empty() {
            let mut ops = unimplemented;
            ops.sort();
            ops.dedup();
            return Err(RuntimeError::UnsupportedOp(ops));
        }
        let mut model = model.with_input_names(INPUTS).map_err(|e| load_error(&e))?;
        model
            .select_outputs_by_name(outputs.iter().map(|(name, _)| *name))
            .map_err(|e| load_error(&e))?;
        for (i, (_, shape)) in inputs.iter().enumerate() {
            model
                .set_input_fact(i, InferenceFact::dt_shape(f32::datum_type(), shape.clone()))
                .map_err(|e| load_error(&e))?;
        }
        let typed = model.into_optimized().map_err(|e| load_error(&e))?;
        for (i, (name, shape)) in outputs.iter().enumerate() {
            let fact = typed.output_fact(i).map_err(|e| load_error(&e))?;
            if fact.datum_type != f32::datum_type() {
                return Err(RuntimeError::NotFloat(name.to_string()));
            }
            if fact.shape.as_concrete() != Some(shape.as_slice()) {
                return Err(RuntimeError::ShapeMismatch {
                    name: name.to_string(),
                    expected: shape.clone(),
                    found: format!("{:?}", fact.shape),
                });
            }
        }
        let threads = match options.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        };
        let executor = if threads == 1 {
            Executor::SingleThread
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("gyrofuse-tract-{i}"))
                .build()
                .map_err(|e| RuntimeError::Threads(e.to_string()))?;
            Executor::MultiThread(Arc::new(pool))
        };
        let run_options = RunOptions { executor: Some(executor), ..RunOptions::default() };
        let plan = typed.into_runnable_with_options(&run_options).map_err(|e| load_error(&e))?;
        info.threads = threads;
        Ok(Self { plan, info })
    }

    /// The optimised plan tract runs ([`crate::node_times`] times its nodes).
    pub(crate) fn plan(&self) -> &Arc<TypedRunnableModel> {
        &self.plan
    }

    /// What the model's metadata says, and its thread count.
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// The gyro field settings the network was trained with: the core's defaults with the
    /// model's `gyro_mode`.
    pub fn field_settings(&self) -> FieldSettings {
        FieldSettings { mode: self.info.gyro_mode, ..FieldSettings::default() }
    }

    /// Runs the network on frames a and b (same size) with `gyro_field`, the core's forward gyro
    /// field a → b at the frame size (interleaved `height × width × 2`, px), and returns the
    /// outputs at the frame size.
    pub fn run(
        &self,
        frame_a: RgbView<'_>,
        frame_b: RgbView<'_>,
        gyro_field: &[f32],
    ) -> Result<FlowOutput, RuntimeError> {
        let (fw, fh) = (frame_a.width, frame_a.height);
        if (frame_b.width, frame_b.height) != (fw, fh) {
            return Err(RuntimeError::FrameSize(format!(
                "frame a is {fw}×{fh} but frame b is {}×{}",
                frame_b.width, frame_b.height
            )));
        }
        if gyro_field.len() != 2 * fw * fh {
            return Err(RuntimeError::FrameSize(format!(
                "the gyro field has {} values, not 2×{fw}×{fh}",
                gyro_field.len()
            )));
        }
        let (w, h) = (self.info.input_width, self.info.input_height);
        let t0 = Instant::now();
        let a = rgb8_to_planar(frame_a.data, (fw, fh), frame_a.stride, (w, h));
        let b = rgb8_to_planar(frame_b.data, (fw, fh), frame_b.stride, (w, h));
        let g = flow_to_planar(gyro_field, (fw, fh), (w, h));
        let tensor = |shape: [usize; 4], data: &[f32]| {
            Tensor::from_shape(&shape, data)
                .map(IntoTValue::into_tvalue)
                .map_err(|e| RuntimeError::Run(format!("{e:#}")))
        };
        let inputs =
            tvec![tensor([1, 3, h, w], &a)?, tensor([1, 3, h, w], &b)?, tensor([1, 2, h, w], &g)?];
        let t1 = Instant::now();
        let outputs = self.plan.run(inputs).map_err(|e| RuntimeError::Run(format!("{e:#}")))?;
        let t2 = Instant::now();
        let slice = |i: usize| -> Result<Vec<f32>, RuntimeError> {
            let view =
                outputs[i].try_as_plain_ram().map_err(|e| RuntimeError::Run(format!("{e:#}")))?;
            Ok(view.as_slice::<f32>().map_err(|e| RuntimeError::Run(format!("{e:#}")))?.to_vec())
        };
        let (flow, fusion, hfield) = (slice(0)?, slice(1)?, slice(2)?);
        let flow = to_frame_flow(&flow, &g, gyro_field, (w, h), (fw, fh));
        let homography_field = to_frame_flow(&hfield, &g, gyro_field, (w, h), (fw, fh));
        let network_flow = if self.info.has_network_flow {
            Some(to_frame_flow(&slice(3)?, &g, gyro_field, (w, h), (fw, fh)))
        } else {
            None
        };
        let fusion_map = resize_planar(&fusion, 1, (w, h), (fw, fh), &[1.0]);
        let homography =
            fit_homography(&homography_field, fw, fh, FIT_STEP).unwrap_or([f64::NAN; 9]);
        let t3 = Instant::now();
        Ok(FlowOutput {
            width: fw,
            height: fh,
            flow,
            network_flow,
            fusion_map,
            homography_field,
            homography,
            timings: Timings { preprocess: t1 - t0, network: t2 - t1, postprocess: t3 - t2 },
        })
    }
}

/// `gyro + resize(net − gyro_net)` at the frame size, interleaved (`data.to_frame_flow`).
fn to_frame_flow(
    net: &[f32],
    gyro_net: &[f32],
    gyro_frame: &[f32],
    (w, h): (usize, usize),
    (fw, fh): (usize, usize),
) -> Vec<f32> {
    let residual: Vec<f32> = net.iter().zip(gyro_net).map(|(n, g)| n - g).collect();
    let scale = [fw as f32 / w as f32, fh as f32 / h as f32];
    let resized = if (w, h) == (fw, fh) {
        residual
    } else {
        resize_planar(&residual, 2, (w, h), (fw, fh), &scale)
    };
    let mut out = planar_to_interleaved(&resized, 2);
    out.iter_mut().zip(gyro_frame).for_each(|(o, g)| *o += g);
    out
}

fn decode(bytes: &[u8]) -> Result<pb::ModelProto, RuntimeError> {
    let proto = tract_onnx::onnx()
        .proto_model_for_read(&mut &bytes[..])
        .map_err(|e| RuntimeError::NotOnnx(format!("{e:#}")))?;
    if proto.ir_version <= 0 || proto.graph.is_none() {
        return Err(RuntimeError::NotOnnx("no ir_version or no graph".into()));
    }
    Ok(proto)
}

fn load_error(e: &TractError) -> RuntimeError {
    let text = format!("{e:#}");
    if text.contains("Unimplemented(") || text.contains("can not be made a TypedOp") {
        RuntimeError::UnsupportedOp(vec![text])
    } else {
        RuntimeError::Load(text)
    }
}

/// The declared element type and shape of an input or output against the contract; symbolic
/// dimensions are accepted (the loader fixes them).
fn check_declared(vi: &pb::ValueInfoProto, expected: &[usize]) -> Result<(), RuntimeError> {
    use pb::tensor_shape_proto::dimension::Value;
    let Some(pb::type_proto::Value::TensorType(t)) =
        vi.r#type.as_ref().and_then(|t| t.value.as_ref())
    else {
        return Err(RuntimeError::NotFloat(vi.name.clone()));
    };
    if t.elem_type != pb::tensor_proto::DataType::Float as i32 {
        return Err(RuntimeError::NotFloat(vi.name.clone()));
    }
    let Some(shape) = &t.shape else { return Ok(()) };
    let dims: Vec<Option<i64>> = shape
        .dim
        .iter()
        .map(|d| match &d.value {
            Some(Value::DimValue(v)) => Some(*v),
            _ => None,
        })
        .collect();
    let fits = dims.len() == expected.len()
        && dims.iter().zip(expected).all(|(d, e)| d.is_none_or(|d| usize::try_from(d) == Ok(*e)));
    if fits {
        return Ok(());
    }
    let found: Vec<String> =
        dims.iter().map(|d| d.map_or("?".to_string(), |v| v.to_string())).collect();
    Err(RuntimeError::ShapeMismatch {
        name: vi.name.clone(),
        expected: expected.to_vec(),
        found: format!("[{}]", found.join(", ")),
    })
}

fn read_metadata(proto: &pb::ModelProto) -> Result<ModelInfo, RuntimeError> {
    let meta: HashMap<&str, &str> =
        proto.metadata_props.iter().map(|p| (p.key.as_str(), p.value.as_str())).collect();
    let get = |key: &'static str| meta.get(key).copied().ok_or(RuntimeError::MissingMetadata(key));
    let exact = |key: &'static str, want: &'static str| -> Result<(), RuntimeError> {
        let value = get(key)?;
        if value == want {
            Ok(())
        } else {
            Err(RuntimeError::BadMetadata { key, value: value.into(), expected: want })
        }
    };
    let size = |key: &'static str| -> Result<usize, RuntimeError> {
        let value = get(key)?;
        value.trim().parse::<usize>().ok().filter(|v| (1..=16384).contains(v)).ok_or_else(|| {
            RuntimeError::BadMetadata {
                key,
                value: value.into(),
                expected: "a size of 1 to 16384 px",
            }
        })
    };
    let input_width = size("gyrofuse.input_width")?;
    let input_height = size("gyrofuse.input_height")?;
    exact("gyrofuse.color", "rgb")?;
    exact("gyrofuse.scale", "1/255")?;
    exact("gyrofuse.resize", "bilinear-half-pixel")?;
    exact("gyrofuse.flow_output", "gyro-plus-residual")?;
    let gyro_mode = match get("gyrofuse.gyro_mode")? {
        "slerp" => FieldMode::Slerp,
        "banded" => FieldMode::Banded,
        "per-row" => FieldMode::PerRow,
        other => {
            return Err(RuntimeError::BadMetadata {
                key: "gyrofuse.gyro_mode",
                value: other.into(),
                expected: "slerp, banded or per-row",
            });
        }
    };
    let precision = match get("gyrofuse.precision")? {
        "f32" => Precision::F32,
        "int8" => Precision::Int8,
        other => {
            return Err(RuntimeError::BadMetadata {
                key: "gyrofuse.precision",
                value: other.into(),
                expected: "f32 or int8",
            });
        }
    };
    let network = get("gyrofuse.network")?.to_string();
    Ok(ModelInfo {
        input_width,
        input_height,
        gyro_mode,
        precision,
        network,
        has_network_flow: false,
        threads: 1,
    })
}

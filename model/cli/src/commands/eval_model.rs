//! `gyrofuse eval --model`: a GyroFlow+ graph run in-process by gyrofuse-runtime (tract) on
//! every sample of a pair benchmark, each of its outputs scored as a method of its own — the
//! final flow, the network's own flow before the graph's motion search, and the homography
//! decoder's dense field — so that a benchmark folder is scored without one process per pair.

use std::path::{Path, PathBuf};

use gyrofuse_eval::methods::{Outcome, Prediction, gyro_field};
use gyrofuse_io::image::read_rgb8;
use gyrofuse_runtime::{FlowModel, Precision, RgbView};

use crate::error::CliError;
use crate::pair::{load_model, model_error};

/// An output of the graph that the report scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// `flow`: the graph's final flow.
    Flow,
    /// `network_flow`: the flow before the graph's motion search.
    NetworkFlow,
    /// `homography_field`: the homography decoder's dense field.
    HomographyField,
}

impl Output {
    /// The suffix of the method's name.
    fn suffix(self) -> &'static str {
        match self {
            Self::Flow => "flow",
            Self::NetworkFlow => "network flow",
            Self::HomographyField => "homography field",
        }
    }
}

/// One `--model`: the loaded graph and the outputs it is scored by.
pub struct ModelMethods {
    path: PathBuf,
    name: String,
    model: FlowModel,
    outputs: Vec<Output>,
}

impl ModelMethods {
    /// Loads `path` to run on the calling worker's thread (the workers run samples in
    /// parallel); the report names its methods after the file's stem. A graph exported before
    /// `network_flow` existed is scored by its other two outputs, with a note on stderr.
    pub fn load(path: &Path) -> Result<Self, CliError> {
        let model = load_model(path, 1)?;
        let name = path
            .file_stem()
            .map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned());
        let mut outputs = vec![Output::Flow];
        if model.info().has_network_flow {
            outputs.push(Output::NetworkFlow);
        } else {
            eprintln!(
                "{}: no network_flow output (exported before it existed): its network flow is not scored",
                path.display()
            );
        }
        outputs.push(Output::HomographyField);
        Ok(Self { path: path.to_path_buf(), name, model, outputs })
    }

    /// The report's names of the scored outputs, in [`Self::predict`]'s order.
    pub fn names(&self) -> Vec<String> {
        self.outputs.iter().map(|o| format!("{} {}", self.name, o.suffix())).collect()
    }

    /// What the report says of the methods.
    pub fn details(&self) -> String {
        let info = self.model.info();
        let precision = match info.precision {
            Precision::F32 => "f32",
            Precision::Int8 => "int8",
        };
        format!(
            "{} ({precision}, {}×{} input) run by gyrofuse-runtime (tract) on the core's {:?} gyro field",
            self.path.display(),
            info.input_width,
            info.input_height,
            info.gyro_mode
        )
    }

    /// The network on the sample folder `dir` (`img1.png`, `img2.png`, `recording.txt`) of
    /// `width × height`: one outcome per scored output. A sample without its frames or its
    /// recording is missing for every output; a malformed one is an error.
    pub fn predict(
        &self,
        dir: &Path,
        width: usize,
        height: usize,
    ) -> Result<Vec<Outcome>, CliError> {
        let recording = dir.join("recording.txt");
        let frames = [dir.join("img1.png"), dir.join("img2.png")];
        if let Some(absent) = std::iter::once(&recording).chain(&frames).find(|p| !p.exists()) {
            let why = format!("{}: missing", absent.display());
            return Ok(self.outputs.iter().map(|_| Outcome::Missing(why.clone())).collect());
        }
        let (wa, ha, a) = read_rgb8(&frames[0])?;
        let (wb, hb, b) = read_rgb8(&frames[1])?;
        if (wa, ha, wb, hb) != (width, height, width, height) {
            return Err(CliError::Malformed {
                path: dir.to_path_buf(),
                what: format!(
                    "frames of {wa}×{ha} and {wb}×{hb}, but the ground truth is {width}×{height}"
                ),
            });
        }
        let gyro = gyro_field(&recording, self.model.field_settings(), width, height)?;
        let view = |rgb| RgbView::new(rgb, width, height).map_err(|e| model_error(&self.path, e));
        let out =
            self.model.run(view(&a)?, view(&b)?, &gyro).map_err(|e| model_error(&self.path, e))?;
        Ok(self
            .outputs
            .iter()
            .map(|o| {
                let field = match o {
                    Output::Flow => Some(out.flow.clone()),
                    Output::NetworkFlow => out.network_flow.clone(),
                    Output::HomographyField => Some(out.homography_field.clone()),
                };
                let what = || format!("{} of {}", o.suffix(), self.path.display());
                match field {
                    Some(field) => Outcome::checked(Prediction::Flow(field), what),
                    None => Outcome::Missing(format!("no {}", what())),
                }
            })
            .collect())
    }
}

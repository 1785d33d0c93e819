//! gyrofuse-eval: scores methods on a benchmark folder with the paper's metrics (optical-flow
//! AEPE and PCK-1px / PCK-5px, homography PME and PCK-1px on matched points, camera-motion
//! field error), per category and averaged as in the paper's tables, and on the real recording
//! (no ground truth) by a photometric score of frame a warped onto frame b.
//!
//! [`dataset`] reads the folder format, [`methods`] produces each method's prediction (identity,
//! the core's gyro fields, external predictions), [`sequence`] reads sequence benchmarks and
//! syncs their recordings, [`metrics`] scores one sample, [`real`] the
//! photometric mode, [`report`] writes JSON and Markdown and compares reports; [`align`] and
//! [`photometric`] make the alignment pictures and their PSNR. The `gyrofuse eval` command
//! (gyrofuse-cli) drives them. The definitions are in `docs/eval.md`.

#![forbid(unsafe_code)]

pub mod align;
pub mod dataset;
mod error;
pub mod methods;
pub mod metrics;
pub mod photometric;
pub mod real;
pub mod report;
pub mod sequence;

pub use error::EvalError;

//! `gyrofuse eval`: scores methods on a benchmark folder with the paper's metrics (optical-flow
//! AEPE and PCK-1px / PCK-5px, homography PME and PCK-1px on matched points, camera-motion
//! field error), per category and averaged as in the paper's tables, and on the real recording
//! (no ground truth) by a photometric score of frame a warped onto frame b.
//!
//! [`dataset`] reads the folder format, [`methods`] produces each method's prediction (identity,
//! the core's gyro fields, external predictions), [`metrics`] scores one sample, [`real`] the
//! photometric mode, [`report`] writes JSON and Markdown and compares reports, [`command`] is
//! the subcommand. The definitions are in `docs/eval.md`.

pub mod command;
pub mod dataset;
pub mod methods;
pub mod metrics;
pub mod real;
pub mod report;

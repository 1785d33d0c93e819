//! The subcommands, one module each: its arguments and its `run`.

pub mod align;
pub mod bench_network;
pub mod convert;
pub mod demo;
pub mod eval;
pub mod eval_model;
pub mod field;
pub mod flow;
pub mod gyro_fields;
pub mod homographies;
pub mod sync;
pub mod synth;

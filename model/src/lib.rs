//! gyrofuse-model: the host side of gyrofuse. Readers of recorded logs, camera profiles, file
//! formats (`.npy`, `.flo`, PNG) and the replay driver behind the `gyrofuse` command-line tool.
//! The gyro field itself is computed by `gyrofuse-core`, never re-implemented here.

pub mod align;
#[cfg(feature = "runtime")]
pub mod align_cmd;
#[cfg(feature = "runtime")]
pub mod bench_network_cmd;
pub mod cli;
pub mod demo;
pub mod eval;
pub mod flo;
#[cfg(feature = "runtime")]
pub mod flow_cmd;
pub mod flow_png;
pub mod gyro_fields;
pub mod logs;
pub mod npy;
pub mod photometric;
pub mod profile;
pub mod replay;
#[cfg(feature = "runtime")]
pub mod runtime;
pub mod synth;

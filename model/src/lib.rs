//! gyrofuse-model: the host side of gyrofuse. Readers of recorded logs, camera profiles, file
//! formats (`.npy`, `.flo`, PNG) and the replay driver behind the `gyrofuse` command-line tool.
//! The gyro field itself is computed by `gyrofuse-core`, never re-implemented here.

pub mod cli;
pub mod demo;
pub mod eval;
pub mod flo;
pub mod flow_png;
pub mod gyro_fields;
pub mod logs;
pub mod npy;
pub mod photometric;
pub mod profile;
pub mod replay;
pub mod synth;

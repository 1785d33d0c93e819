//! gyrofuse-io: the files of gyrofuse on a host. Readers of recorded logs in every supported
//! format ([`logs`]), camera profiles ([`profile`]), a log with its camera and the gyrofuse
//! recording written back ([`input`]), the replay of a log into the core ([`replay`]), the sync of a log from its frames ([`sync`]), `.npy`
//! ([`npy`]), `.flo` ([`flo`]), PNG and JPEG ([`image`]) and flow pictures ([`flow_colour`]).
//! The parsing of log lines and the gyro field are `gyrofuse-core`'s, never re-implemented here.

#![forbid(unsafe_code)]

pub mod file;
pub mod flo;
pub mod flow_colour;
pub mod image;
pub mod input;
pub mod logs;
pub mod npy;
pub mod profile;
pub mod replay;
pub mod sync;

pub use file::{FileError, read_file, write_file};

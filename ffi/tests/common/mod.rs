//! What the ffi integration tests share: the Mi CC9 Pro camera of the real recording as a C
//! config (the constants of model/cameras/xiaomi-mi-cc9-pro.toml).

use gyrofuse::capi::gyrofuse_config_default;
use gyrofuse::config::gyrofuse_config;

/// 800×600, intrinsics at the stream size, back camera at 90°, 33.312 ms readout.
pub fn mi_cc9_config() -> gyrofuse_config {
    gyrofuse_config {
        stream_width: 800,
        stream_height: 600,
        intrinsics_at_stream_size: 1,
        stream_intrinsics: [573.8534, 575.0448, 406.0101, 309.0112, -0.6974],
        sensor_orientation: 90,
        readout_ns: 33_312_000,
        ..gyrofuse_config_default()
    }
}

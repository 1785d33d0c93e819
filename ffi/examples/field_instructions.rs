//! One workload for an instruction count of the C API's overhead: the same engine state, then
//! `N` dense fields of one frame pair (800×600, the Mi CC9 camera, 1 kHz synthetic gyro)
//! either through `gyrofuse_engine_field` (`capi`) or through `gyrofuse_core::Engine::write_field`
//! (`core`), or neither (`setup`). Run each under `valgrind --tool=callgrind` and compare the
//! totals: (capi − setup) / (core − setup) is the C API's cost relative to the core, free of the
//! timing noise of a shared machine (docs/benchmarks.md).
//!
//! ```sh
//! cargo build --release -p gyrofuse-ffi --example field_instructions
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/field_instructions capi 20
//! ```
#![allow(unsafe_code)] // Reason: it calls the `extern "C"` functions, which are unsafe.

#[path = "../tests/common/mod.rs"]
mod common;

use std::f64::consts::TAU;

use gyrofuse::capi::*;
use gyrofuse::gyrofuse_result::GYROFUSE_OK;
use gyrofuse_core::{FieldDirection, Frame, GyroSample};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "capi".into());
    let n: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(20);
    let config = common::mi_cc9_config();
    let mut c = std::ptr::null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut c) }, GYROFUSE_OK);
    let checked = config.check().expect("valid config");
    let mut core: Box<gyrofuse_core::Engine> = Box::new(
        gyrofuse_core::Engine::new(checked.camera, checked.settings, checked.history).unwrap(),
    );
    for ms in 0..=1000i64 {
        let t = ms as f64 * 1e-3;
        let r = [
            0.3 * (TAU * 1.3 * t).sin(),
            0.3 * (TAU * 0.7 * t + 1.0).sin(),
            0.3 * (TAU * 0.9 * t).cos(),
        ]
        .map(|v| v as f32);
        let ns = ms * 1_000_000;
        // SAFETY: one sample, valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_push_gyro(c, &ns, r.as_ptr(), 1) }, GYROFUSE_OK);
        core.push_gyro(GyroSample::new(ns, r.map(f64::from))).unwrap();
    }
    let a = Frame {
        number: 1,
        timestamp_ns: 400_000_000,
        exposure_ns: 5_000_000,
        rolling_shutter_skew_ns: 33_312_000,
    };
    let b = Frame { number: 2, timestamp_ns: 433_333_333, ..a };
    for f in [a, b] {
        // SAFETY: a live engine.
        let code = unsafe {
            gyrofuse_engine_push_frame(
                c,
                f.number as i64,
                f.timestamp_ns,
                f.exposure_ns,
                f.rolling_shutter_skew_ns,
            )
        };
        assert_eq!(code, GYROFUSE_OK);
    }
    let mut out = vec![0.0f32; 2 * 800 * 600];
    for _ in 0..n {
        match mode.as_str() {
            // SAFETY: a live engine, `out` holds `out.len()` floats.
            "capi" => assert_eq!(
                unsafe {
                    gyrofuse_engine_field(
                        c,
                        1,
                        2,
                        0,
                        0,
                        out.as_mut_ptr(),
                        out.len(),
                        800,
                        600,
                        1600,
                    )
                },
                GYROFUSE_OK
            ),
            "core" => core
                .write_field(&a, &b, 0, FieldDirection::Forward, &mut out, 800, 600, 1600)
                .unwrap(),
            _ => {}
        }
        std::hint::black_box(&out);
    }
    // SAFETY: from gyrofuse_engine_new, freed once.
    unsafe { gyrofuse_engine_free(c) };
}

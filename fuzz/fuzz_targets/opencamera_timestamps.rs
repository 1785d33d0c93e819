#![no_main]
//! See `gyrofuse_fuzz::fuzz_opencamera_timestamps`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_opencamera_timestamps(data));

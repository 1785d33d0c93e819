#![no_main]
//! See `gyrofuse_fuzz::fuzz_capi`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_capi(data));

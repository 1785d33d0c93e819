#![no_main]
//! See `gyrofuse_fuzz::fuzz_sync`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_sync(data));

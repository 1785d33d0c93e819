#![no_main]
//! See `gyrofuse_fuzz::fuzz_hal_dump`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_hal_dump(data));

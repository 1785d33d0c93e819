#![no_main]
//! See `gyrofuse_fuzz::fuzz_framestamp_txt`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_framestamp_txt(data));

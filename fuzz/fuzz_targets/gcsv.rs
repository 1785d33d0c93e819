#![no_main]
//! See `gyrofuse_fuzz::fuzz_gcsv`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_gcsv(data));

#![no_main]
//! See `gyrofuse_fuzz::fuzz_ingest`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| gyrofuse_fuzz::fuzz_ingest(data));

#![no_main]
//! The `query` target: see `arbor_fuzz::query`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| arbor_fuzz::query(data));

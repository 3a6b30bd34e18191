#![no_main]
//! The `builders` target: see `arbor_fuzz::builders`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| arbor_fuzz::builders(data));

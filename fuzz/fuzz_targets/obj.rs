#![no_main]
//! The `obj` target: see `arbor_fuzz::obj`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| arbor_fuzz::obj(data));

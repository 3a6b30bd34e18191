#![no_main]
//! The `scene_file` target: see `arbor_fuzz::scene_file`.

libfuzzer_sys::fuzz_target!(|data: &[u8]| arbor_fuzz::scene_file(data));

//! Fuzz target `image`: see `basepose_core::fuzzing::image`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| basepose_core::fuzzing::image(data));

//! Fuzz target `urdf`: see `basepose_core::fuzzing::urdf`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| basepose_core::fuzzing::urdf(data));

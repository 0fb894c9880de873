//! Fuzz target `multiview`: see `basepose_core::fuzzing::multiview`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| basepose_core::fuzzing::multiview(data));

//! Fuzz target `config`: see `basepose_core::fuzzing::config`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| basepose_core::fuzzing::config(data));

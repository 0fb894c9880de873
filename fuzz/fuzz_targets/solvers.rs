//! Fuzz target `solvers`: see `basepose_core::fuzzing::solvers`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| basepose_core::fuzzing::solvers(data));

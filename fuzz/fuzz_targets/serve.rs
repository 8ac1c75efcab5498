//! Fuzz target `serve`: runs `integration_tests::boundaries::serve` on every input (see its docs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| integration_tests::boundaries::serve(data));

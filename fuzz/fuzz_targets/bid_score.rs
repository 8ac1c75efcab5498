//! Fuzz target `bid_score`: runs `integration_tests::boundaries::bid_score` on every input (see its docs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| integration_tests::boundaries::bid_score(data));

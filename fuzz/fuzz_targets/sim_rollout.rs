//! Fuzz target `sim_rollout`: runs `integration_tests::boundaries::sim_rollout` on every input (see its docs).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| integration_tests::boundaries::sim_rollout(data));

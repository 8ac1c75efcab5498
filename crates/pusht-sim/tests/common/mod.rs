//! Shared helpers of the integration tests: reference data paths and JSON loading.

#![allow(dead_code)]

use serde_json::Value;

/// `tests/data/NAME`: the committed gym-pusht reference data (see `tests/data/README.md`).
pub fn reference_path(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Parses a JSON file, with a message naming it if it is missing.
pub fn load(path: &str) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("reference data {path} is needed by this test: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The golden gym-pusht rollouts (6 × 300 steps).
pub fn golden() -> Vec<Value> {
    load(&reference_path("golden_rollouts.json"))["rollouts"]
        .as_array()
        .unwrap()
        .clone()
}

/// The committed gym-pusht rollouts of wall, corner and overlap cases
/// (`scripts/pusht_reference_rollouts.py`).
pub fn reference_rollouts() -> Vec<Value> {
    load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference_rollouts.json"
    ))["rollouts"]
        .as_array()
        .unwrap()
        .clone()
}

/// The committed gym-pusht wall squeezes (`scripts/pusht_wall_squeezes.py`).
pub fn wall_squeezes() -> Vec<Value> {
    load(&reference_path("wall_squeezes.json"))["rollouts"]
        .as_array()
        .unwrap()
        .clone()
}

pub fn f64s<const N: usize>(v: &Value) -> [f64; N] {
    let xs: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
    xs.try_into()
        .unwrap_or_else(|x: Vec<f64>| panic!("expected {N} numbers, got {}", x.len()))
}

pub fn actions(r: &Value) -> Vec<[f64; 2]> {
    serde_json::from_value(r["actions"].clone()).unwrap()
}

/// The recorded steps of a rollout of either file.
pub fn steps(r: &Value) -> &Vec<Value> {
    r["result"]["steps"]
        .as_array()
        .or(r["steps"].as_array())
        .unwrap()
}

/// Smallest absolute difference of two angles (radians).
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

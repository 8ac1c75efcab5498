//! End-to-end test of `cargo xtask bid score`: the built binary with good and bad JSON on stdin.

use std::io::Write;
use std::process::{Command, Stdio};

/// Runs `xtask bid score` with `stdin`; returns (exit success, stdout, stderr).
fn run(stdin: &str) -> (bool, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["bid", "score"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn xtask");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn chunk(x: f64) -> serde_json::Value {
    serde_json::json!([[x, 100.0], [x + 1.0, 100.0], [x + 2.0, 100.0]])
}

/// A valid tv-bid request: N = 3, M = 3, PH = 3, AH = 1.
fn request() -> serde_json::Value {
    serde_json::json!({
        "selector": "tv-bid",
        "candidates": [chunk(100.0), chunk(120.0), chunk(400.0)],
        "weak": [chunk(400.0), chunk(410.0), chunk(390.0)],
        "prior": [[121.0, 100.0], [122.0, 100.0]],
        "previous_samples": [[chunk(99.0), chunk(300.0), chunk(399.0)]],
        "ah": 1,
        "params": {"s": 2.0, "bins": 8, "knn": "half"}
    })
}

#[test]
fn valid_request_prints_the_documented_schema() {
    let (ok, out, err) = run(&request().to_string());
    assert!(ok, "stderr: {err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        ["backward", "chosen", "combined", "forward", "sigma", "tvd"]
    );
    assert!(v["chosen"].as_u64().unwrap() < 3);
    let tvd = v["tvd"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&tvd));
    assert!((v["sigma"].as_f64().unwrap() - (2.0 * tvd).tanh()).abs() < 1e-12);
    for k in ["backward", "forward", "combined"] {
        assert_eq!(v[k].as_array().unwrap().len(), 3, "{k}");
    }
    // The output is one line.
    assert_eq!(out.trim_end().lines().count(), 1);
}

#[test]
fn every_selector_name_is_accepted_and_first_decisions_have_null_fields() {
    for name in [
        "random",
        "coherence",
        "contrast",
        "bid",
        "tv-bid",
        "sw-bid",
        "bid-reference",
    ] {
        let mut r = request();
        r["selector"] = name.into();
        let (ok, out, err) = run(&r.to_string());
        assert!(ok, "{name}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(
            v["tvd"].is_null(),
            !name.ends_with("tv-bid") && name != "sw-bid",
            "{name}"
        );
    }
    // Minimal request: no weak, no prior, no params.
    let (ok, out, err) =
        run(r#"{"selector":"bid","candidates":[[[0,0]],[[1,0]],[[10,0]]],"ah":1}"#);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["backward"].is_null() && v["tvd"].is_null());
    assert_eq!(v["sigma"].as_f64(), Some(1.0));
}

#[test]
fn bad_input_fails_with_a_message_naming_the_field() {
    let cases: Vec<(serde_json::Value, &str)> = {
        let mut v = Vec::new();
        let mut r = request();
        r["candidates"][1] = serde_json::json!([[1.0, 2.0]]);
        v.push((r, "candidates[1]: has 1 steps, candidates[0] has 3"));
        let mut r = request();
        r["candidates"] = serde_json::json!([]);
        v.push((r, "candidates: the candidate set is empty"));
        let mut r = request();
        r["weak"] = serde_json::json!([[[1.0, 2.0]]]);
        v.push((r, "weak: chunks have PH = 1 but candidates have PH = 3"));
        let mut r = request();
        r["prior"] = serde_json::json!([[1.0, 2.0]]);
        v.push((r, "prior: has 1 steps, expected PH - AH = 2"));
        let mut r = request();
        r["ah"] = 4.into();
        v.push((r, "ah (action horizon) must be in 1..=3"));
        let mut r = request();
        r["previous_samples"][0][2] = serde_json::json!([[1.0, 2.0], [1.0, 2.0]]);
        v.push((r, "previous_samples[0][2]: has 2 steps"));
        let mut r = request();
        r["candidates"][0][1] = serde_json::json!([1.0, 2.0, 3.0]);
        v.push((r, "candidates[0][1]: has 3 values, expected 2"));
        let mut r = request();
        r["candidates"][0][1][0] = serde_json::json!(1e300);
        v.push((r, "candidates[0][1]: coordinate is not finite"));
        let mut r = request();
        r["selector"] = "tvbid".into();
        v.push((
            r,
            "valid names: random, coherence, contrast, bid, tv-bid, sw-bid, bid-reference",
        ));
        let mut r = request();
        r["params"]["gama"] = 0.5.into();
        v.push((r, "unknown field `gama`"));
        let mut r = request();
        r["params"]["decay"] = 2.0.into();
        v.push((r, "decay"));
        let mut r = request();
        r["params"]["bins"] = (-3).into();
        v.push((r, "expected params.bins: an integer >= 1"));
        let mut r = request();
        r["ah"] = "1".into();
        v.push((r, "expected ah: an integer"));
        let mut r = request();
        r["params"]["knn"] = "most".into();
        v.push((r, "knn"));
        let mut r = request();
        r["selector"] = "bid-reference".into();
        r["weak"] = serde_json::json!([chunk(1.0)]);
        v.push((r, "needs as many weak samples as candidates"));
        v
    };
    for (req, expected) in cases {
        let (ok, out, err) = run(&req.to_string());
        assert!(!ok, "should fail: {req}");
        assert!(out.is_empty(), "no partial output: {out}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(
            err.contains(expected),
            "{err:?} should contain {expected:?}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let (ok, _, err) = run("{not json");
    assert!(
        !ok && err.contains("parsing bid score request JSON"),
        "{err}"
    );
    let (ok, _, err) = run(r#"{"selector":"bid","candidates":[[[0,0]]]}"#);
    assert!(!ok && err.contains("missing field `ah`"), "{err}");
}

#[test]
fn help_documents_the_schema() {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["bid", "score", "--help"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "previous_samples",
        "OLDEST FIRST",
        "\"combined\"",
        "normalize_weights",
        "bid-reference",
    ] {
        assert!(help.contains(needle), "--help lacks {needle}");
    }
}

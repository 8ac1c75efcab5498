//! The renderer against gym-pusht's own frames: 13 states rendered by gym-pusht 0.1.8 (pygame 2.6.1,
//! opencv-python 4.14) as 96 × 96 `pixels` observations and, for 4 of them, 680 × 680 `render()`
//! frames with the action cross (`tests/data/render_reference`, written by
//! `scripts/gym_pusht_frames.py`; provenance in its `frames.json`). The cases cover resets, pushing
//! contacts (antialiased marks), wall and corner squeezes (outlines past the canvas edge), the agent
//! over a wall and a cross clipped at the frame's edge. Every frame must match pixel for pixel.
#![cfg(feature = "render")]

use pusht_sim::Pose;
use pusht_sim::render::{Renderer, Scene};
use serde_json::Value;
use std::path::Path;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/render_reference")
        .join(name)
}

/// An RGB PNG as (width, height, bytes).
fn png(name: &str) -> (usize, usize, Vec<u8>) {
    let img = image::open(data(name)).expect("reference PNG").to_rgb8();
    (img.width() as usize, img.height() as usize, img.into_raw())
}

/// Frame `k` of a horizontal atlas of `w`-wide frames.
fn tile(atlas: &(usize, usize, Vec<u8>), w: usize, k: usize) -> Vec<u8> {
    let (aw, h, px) = atlas;
    (0..*h)
        .flat_map(|r| &px[(r * aw + k * w) * 3..(r * aw + (k + 1) * w) * 3])
        .copied()
        .collect()
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// (mean |difference| of 255, pixels differing) of two frames.
fn diff(a: &[u8], b: &[u8]) -> (f64, usize) {
    let sum: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    let px = a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count();
    (sum as f64 / a.len() as f64, px)
}

#[test]
fn frames_match_gym_pusht_pixel_for_pixel() {
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(data("frames.json")).unwrap()).unwrap();
    let cases = meta["cases"].as_array().unwrap();
    let obs = png("obs96.png");
    let frames = png("render680.png");
    assert_eq!((obs.0, obs.1), (96 * cases.len(), 96));
    let mut r96 = Renderer::new(96, 96).unwrap();
    let mut r680 = Renderer::new(680, 680).unwrap();
    let (mut buf96, mut buf680) = (vec![0; r96.frame_len()], vec![0; r680.frame_len()]);
    let (mut n_render, mut bad) = (0, Vec::new());
    for (k, c) in cases.iter().enumerate() {
        let (a, b) = (nums(&c["agent"]), nums(&c["block"]));
        let scene = Scene {
            agent: [a[0], a[1]],
            block: Pose::new(b[0], b[1], b[2]),
            action: None,
        };
        r96.render_into(&scene, &mut buf96).unwrap();
        let (mean, px) = diff(&buf96, &tile(&obs, 96, k));
        if px > 0 {
            bad.push(format!(
                "{} (96): {px} pixels differ, mean {mean:.3}",
                c["name"]
            ));
        }
        if c["render"].as_bool().unwrap() {
            // No cross before the first step (gym-pusht's `_last_action` is None).
            let action = (!c["action"].is_null()).then(|| {
                let a = nums(&c["action"]);
                [a[0], a[1]]
            });
            let scene = Scene { action, ..scene };
            r680.render_into(&scene, &mut buf680).unwrap();
            let (mean, px) = diff(&buf680, &tile(&frames, 680, n_render));
            if px > 0 {
                bad.push(format!(
                    "{} (680): {px} pixels differ, mean {mean:.3}",
                    c["name"]
                ));
            }
            n_render += 1;
        }
    }
    assert_eq!(frames.0, 680 * n_render);
    assert!(
        bad.is_empty(),
        "frames differ from gym-pusht's:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_test_can_fail() {
    // A state 1 px off gives different frames: the comparison is sharp.
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(data("frames.json")).unwrap()).unwrap();
    let c = &meta["cases"][0];
    let (a, b) = (nums(&c["agent"]), nums(&c["block"]));
    let scene = Scene {
        agent: [a[0], a[1]],
        block: Pose::new(b[0] + 1.0, b[1], b[2]),
        action: None,
    };
    let mut r = Renderer::new(96, 96).unwrap();
    let f = r.render(&scene).unwrap();
    assert!(diff(&f.rgb, &tile(&png("obs96.png"), 96, 0)).1 > 0);
}

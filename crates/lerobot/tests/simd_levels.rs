//! The SIMD contract: a whole decision (backbone, GPT, heads, sampling) gives the same bits under
//! every SIMD level this CPU offers. One test in its own binary: the level is pinned process-wide.

mod common;

use common::{bits, frames, policy, small};
use lerobot_vqbet::config::Layout;
use lerobot_vqbet::{Samples, Window};
use rand::SeedableRng;
use vqbet::simd::{Level, available, set_level};

fn decision() -> Vec<u32> {
    let (f, s) = frames();
    let w: Vec<&[u8]> = f.iter().map(|x| x.as_slice()).collect();
    // A GroupNorm backbone (the hub checkpoint's) through a whole decision...
    let mut p = policy(&small(Layout::Y2024), 4);
    let mut samples = Samples::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    p.sample(
        Window {
            frames: &w,
            states: &s,
        },
        20,
        0.5,
        &mut rng,
        &mut samples,
    )
    .unwrap();
    let mut out = bits(&samples.chunks);
    out.extend(bits(&samples.latents));
    // ... and a folded-BatchNorm one on one frame.
    let mut cfg = small(Layout::Y2024);
    cfg.use_group_norm = false;
    let p = policy(&cfg, 4);
    out.extend(bits(&p.model().frame_token(w[0], None).unwrap()));
    out
}

#[test]
fn every_simd_level_gives_the_same_bits() {
    let levels = available();
    assert_eq!(levels[0], Level::Scalar);
    eprintln!(
        "SIMD levels on this CPU: {:?}",
        levels.iter().map(|l| l.name()).collect::<Vec<_>>()
    );
    let mut reference = None;
    for level in levels {
        set_level(Some(level)).unwrap();
        let got = decision();
        match &reference {
            None => reference = Some(got),
            Some(r) => assert!(r == &got, "{} differs from scalar", level.name()),
        }
    }
    set_level(None).unwrap();
}

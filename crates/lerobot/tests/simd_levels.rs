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
    let mut out = Vec::new();
    // GroupNorm (the hub checkpoint) and folded BatchNorm backbones.
    for group in [true, false] {
        let mut cfg = small(Layout::Y2024);
        cfg.use_group_norm = group;
        let mut p = policy(&cfg, 4);
        let trace = p.model().trace(&w, &s).unwrap();
        out.extend(bits(&trace.frames[4].backbone));
        out.extend(bits(&trace.gpt));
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
        out.extend(bits(&samples.chunks));
    }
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

//! The SIMD contract: the row kernel and a whole batched policy decision (GPT with GELU, LayerNorm and
//! attention, heads, code sampling) give the same bits under every SIMD level this CPU offers (pulp's
//! scalar path, x86-v3 = AVX2 + FMA, x86-v4 = AVX-512). One test in its own binary: the level is pinned
//! process-wide.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vqbet::rowkernel::{linear_rows, linear_rows_reference};
use vqbet::simd::{Level, available, set_level};

/// The row kernel's outputs for awkward shapes (row counts around the register block, odd widths).
fn kernel_outputs() -> Vec<Vec<u32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = Vec::new();
    for (rows, din, dout) in [(1, 20, 128), (7, 128, 130), (13, 33, 17), (32, 128, 512)] {
        let x: Vec<f32> = (0..rows * din).map(|_| rng.random::<f32>() - 0.5).collect();
        let w: Vec<f32> = (0..din * dout).map(|_| rng.random::<f32>() - 0.5).collect();
        let b: Vec<f32> = (0..dout).map(|_| rng.random::<f32>()).collect();
        let mut y = vec![0.0; rows * dout];
        linear_rows(&x, &w, Some(&b), &mut y, rows, din, dout);
        let mut want = vec![0.0; rows * dout];
        linear_rows_reference(&x, &w, Some(&b), &mut want, rows, din, dout);
        assert_eq!(
            y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "{rows}x{din}x{dout} differs from the scalar definition"
        );
        out.push(y.iter().map(|v| v.to_bits()).collect());
    }
    out
}

/// Chunks and latents of batched decisions of a random `cpu` policy on 6 windows, N = 20.
fn decision_outputs() -> Vec<u32> {
    let cfg = vqbet::Params::cpu().check().unwrap();
    let mut policy = vqbet::bench::random_policy(&cfg, 3);
    let windows = vqbet::bench::obs_windows(6);
    let mut samples = vqbet::Samples::default();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut bits = Vec::new();
    for temperature in [0.5, 1.0] {
        policy
            .sample(&windows, 20, temperature, &mut rng, &mut samples)
            .unwrap();
        for b in 0..windows.len() {
            bits.extend(samples.chunks_of(b).iter().flatten().map(|v| v.to_bits()));
        }
        bits.extend(samples.latents.iter().map(|v| v.to_bits()));
    }
    bits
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
    for &level in &levels {
        set_level(Some(level)).unwrap();
        assert_eq!(vqbet::simd::current(), level);
        let got = (kernel_outputs(), decision_outputs());
        match &reference {
            None => reference = Some(got),
            Some(r) => assert!(*r == got, "{} differs from scalar", level.name()),
        }
    }
    set_level(None).unwrap();
    // A level the CPU lacks is refused, not silently replaced.
    if !levels.contains(&Level::X86V4) {
        assert!(set_level(Some(Level::X86V4)).is_err());
    }
}

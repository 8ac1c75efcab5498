//! Property tests of the smoothing baselines: ACT temporal ensembling against a direct transcription of
//! ACT's `all_time_actions` loop, and the EMA sampler against the official formula; constants stay
//! constant, β = 0 gives the new chunk, outputs are convex combinations of their inputs.

use bid::{Ema, EmaParams, EnsembleParams, TemporalEnsemble};
use proptest::prelude::*;

fn cfg() -> ProptestConfig {
    ProptestConfig::with_cases(500)
}

fn chunks(
    ph: usize,
    count: impl Into<prop::collection::SizeRange>,
) -> impl Strategy<Value = Vec<Vec<[f32; 2]>>> {
    prop::collection::vec(
        prop::collection::vec([0.0f32..512.0, 0.0f32..512.0], ph),
        count,
    )
}

/// ACT `eval_bc` transcribed: row t' of `all_time` holds the chunk predicted at t' (columns t'..t'+PH);
/// at step t the populated rows of column t, oldest first, are averaged with exp(−m·i) / Σ.
fn act_reference(chunks: &[Vec<[f32; 2]>], m: f64) -> Vec<[f64; 2]> {
    let (t_max, ph) = (chunks.len(), chunks[0].len());
    let mut all_time = vec![vec![None; t_max + ph]; t_max];
    let mut out = Vec::new();
    for t in 0..t_max {
        for (k, a) in chunks[t].iter().enumerate() {
            all_time[t][t + k] = Some(*a);
        }
        let col: Vec<[f32; 2]> = (0..t_max).filter_map(|r| all_time[r][t]).collect();
        let w: Vec<f64> = (0..col.len()).map(|i| (-m * i as f64).exp()).collect();
        let s: f64 = w.iter().sum();
        let mut acc = [0.0; 2];
        for (a, wi) in col.iter().zip(&w) {
            acc[0] += wi / s * f64::from(a[0]);
            acc[1] += wi / s * f64::from(a[1]);
        }
        out.push(acc);
    }
    out
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn ensemble_matches_act(
        (ph, cs) in (1usize..8).prop_flat_map(|ph| (Just(ph), chunks(ph, 1..25usize))),
        m in 0.0f64..3.0,
    ) {
        let mut e = TemporalEnsemble::new(&EnsembleParams { m }.check().unwrap(), ph).unwrap();
        let want = act_reference(&cs, m);
        for (t, c) in cs.iter().enumerate() {
            let a = e.push(c).unwrap();
            prop_assert_eq!(e.len(), (t + 1).min(ph));
            for d in 0..2 {
                prop_assert!((f64::from(a[d]) - want[t][d]).abs() < 1e-3, "t {} d {}: {} vs {}", t, d, a[d], want[t][d]);
            }
        }
        // After reset the first action is the new chunk's first step.
        e.reset();
        prop_assert_eq!(e.push(&cs[0]).unwrap(), cs[0][0]);
    }

    #[test]
    fn ensemble_keeps_constants_and_consistent_plans(
        ph in 1usize..8, m in 0.0f64..3.0, x in 0.0f32..512.0, y in 0.0f32..512.0,
        v in -10.0f32..10.0, steps in 1usize..30,
    ) {
        let p = EnsembleParams { m }.check().unwrap();
        let mut constant = TemporalEnsemble::new(&p, ph).unwrap();
        let mut line = TemporalEnsemble::new(&p, ph).unwrap();
        for t in 0..steps {
            let a = constant.push(&vec![[x, y]; ph]).unwrap();
            prop_assert!((a[0] - x).abs() < 1e-3 && (a[1] - y).abs() < 1e-3);
            // Every chunk predicts the same trajectory x(τ) = x + v·τ: the ensemble executes it.
            let c: Vec<[f32; 2]> = (0..ph).map(|k| [x + v * (t + k) as f32, y]).collect();
            let a = line.push(&c).unwrap();
            prop_assert!((a[0] - (x + v * t as f32)).abs() < 1e-2, "t {}: {}", t, a[0]);
        }
    }

    #[test]
    fn ema_matches_the_official_formula(
        (ph, ah) in (1usize..8).prop_flat_map(|ph| (Just(ph), 1..=ph)),
        cs in chunks(7, 2..6),
        beta in 0.0f64..=1.0,
    ) {
        let cs: Vec<Vec<[f32; 2]>> = cs.into_iter().map(|c| c[..ph].to_vec()).collect();
        let mut own = Ema::new(&EmaParams { beta }.check().unwrap(), ph).unwrap();
        let mut given = own.clone();
        let mut prev: Option<Vec<[f32; 2]>> = None;
        for c in &cs {
            // pred = β·[prior, new[CH..]] + (1 − β)·new, prior = previous plan[AH..] (official single.py).
            let prior: Option<Vec<[f32; 2]>> = prev.as_ref().map(|p| p[ah..].to_vec());
            let want: Vec<[f64; 2]> = (0..ph)
                .map(|t| match prior.as_ref().and_then(|p| p.get(t)) {
                    Some(p) => [
                        beta * f64::from(p[0]) + (1.0 - beta) * f64::from(c[t][0]),
                        beta * f64::from(p[1]) + (1.0 - beta) * f64::from(c[t][1]),
                    ],
                    None => [f64::from(c[t][0]), f64::from(c[t][1])],
                })
                .collect();
            let a = own.blend_own(c, ah).unwrap().to_vec();
            let b = given.blend(c, prior.as_deref(), ah).unwrap().to_vec();
            prop_assert_eq!(&a, &b);
            for t in 0..ph {
                for d in 0..2 {
                    prop_assert!((f64::from(a[t][d]) - want[t][d]).abs() < 1e-3);
                    // Convex combination of the prior and the new step.
                    let lo = prior.as_ref().and_then(|p| p.get(t)).map_or(c[t][d], |p| p[d].min(c[t][d]));
                    let hi = prior.as_ref().and_then(|p| p.get(t)).map_or(c[t][d], |p| p[d].max(c[t][d]));
                    prop_assert!(a[t][d] >= lo - 1e-3 && a[t][d] <= hi + 1e-3);
                }
            }
            prev = Some(a);
        }
    }

    #[test]
    fn ema_beta_zero_is_the_new_chunk_and_constants_stay(
        ph in 1usize..8, cs in chunks(7, 1..6), x in 0.0f32..512.0, y in 0.0f32..512.0, beta in 0.0f64..=1.0,
    ) {
        let mut zero = Ema::new(&EmaParams { beta: 0.0 }.check().unwrap(), ph).unwrap();
        let mut constant = Ema::new(&EmaParams { beta }.check().unwrap(), ph).unwrap();
        for c in &cs {
            prop_assert_eq!(zero.blend_own(&c[..ph], 1).unwrap(), &c[..ph]);
            let k = vec![[x, y]; ph];
            let out = constant.blend_own(&k, 1).unwrap();
            prop_assert!(out.iter().all(|a| (a[0] - x).abs() < 1e-3 && (a[1] - y).abs() < 1e-3));
        }
    }
}

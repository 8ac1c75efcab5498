//! `BidReference` against hand computations from docs/reference/bid-official.md §3–5 (the official
//! bid_lerobot Oct-2024 `bidirectional_sampler`): first step (no filter, index pairing), AH = 1 and
//! AH = 3 (filter of candidates and weak samples by normalised L_B, rank pairing), duplicate samples
//! (ties).
//!
//! All chunks lie on the x axis (y = 0), so per-step distances are |Δx| and every value below can be
//! checked by hand; the comments give the arithmetic.

use bid::{BidReference, Error, Input, Losses, Params, Selector, ValidParams};
use tvd::Chunks;

/// Chunks from per-step x positions.
fn chunks(xs: &[&[f32]]) -> Vec<[f32; 2]> {
    xs.iter()
        .flat_map(|c| c.iter().map(|&x| [x, 0.0]))
        .collect()
}

fn run(
    cands: &[&[f32]],
    weak: &[&[f32]],
    prior: Option<&[f32]>,
    ah: usize,
) -> (bid::Decision, Losses) {
    let ph = cands[0].len();
    let (c, w) = (chunks(cands), chunks(weak));
    let prior: Option<Vec<[f32; 2]>> = prior.map(|p| p.iter().map(|&x| [x, 0.0]).collect());
    let mut sel = BidReference::new(&ValidParams::default(), ah).unwrap();
    let mut losses = Losses::new();
    let d = sel
        .decide(
            &Input::new(
                Chunks::new(&c, cands.len(), ph).unwrap(),
                Chunks::new(&w, weak.len(), ph).unwrap(),
                prior.as_deref(),
            ),
            &mut losses,
        )
        .unwrap();
    (d, losses)
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x.is_infinite() && x == y) || (x - y).abs() <= 1e-5 * (1.0 + y.abs()))
}

#[test]
fn first_step_uses_all_candidates_and_pairs_candidate_i_with_weak_i() {
    // PH = 1, no prior: n = N = 4, k = 2. Candidates at x = 0, 1, 2, 10; weak at x = 0, 10, 10, 10.
    // pos(i) = nearest other candidate (k − 1 = 1): 1, 1, 1, 8.
    // neg(r) = mean of the 2 nearest candidates to weak r: w=0 → (0 + 1)/2 = 0.5; w=10 → (0 + 8)/2 = 4.
    // score = pos(i) − neg(i): 0.5, −3, −3, 4 → first minimum is candidate 1.
    // (The paper's pairing, candidate i against the weak set, would give −4, −4, −4, 8 → candidate 0.)
    let (d, l) = run(
        &[&[0.0], &[1.0], &[2.0], &[10.0]],
        &[&[0.0], &[10.0], &[10.0], &[10.0]],
        None,
        1,
    );
    assert_eq!(d.chosen, 1);
    assert_eq!((d.sigma, d.tvd), (1.0, None));
    assert!(l.backward().is_none());
    assert_eq!(l.forward(), &[0.5, -3.0, -3.0, 4.0]);
    assert_eq!(l.combined(), l.forward());
}

#[test]
fn ah_1_filters_half_of_candidates_and_weak_then_pairs_by_rank() {
    // PH = 5, AH = 1: prior of 4 steps at x = 0. Every chunk is constant in time, so with normalised
    // weights L_B = |x| and D (mean over steps) = |Δx|.
    // Candidates x = 5, 1, 7, 2, 3, 100, 4, 6 → ascending L_B: idx 1, 3, 4, 6 (x = 1, 2, 3, 4) kept (n = 4).
    // Weak x = 50, 2.5, 60, 0.5, 70, 80, 1.5, 90 → kept ranks: idx 3, 6, 1, 0 (x = 0.5, 1.5, 2.5, 50).
    // k = 2: pos(r) = nearest other kept candidate = 1 for all.
    // neg(r) = mean of the 2 nearest kept candidates to kept weak r:
    //   x=0.5: (0.5 + 1.5)/2 = 1; x=1.5: (0.5 + 0.5)/2 = 0.5; x=2.5: 0.5; x=50: (46 + 47)/2 = 46.5.
    // score = 0, 0.5, 0.5, −45.5 → rank 3 = candidate idx 6.
    let c: Vec<Vec<f32>> = [5.0, 1.0, 7.0, 2.0, 3.0, 100.0, 4.0, 6.0]
        .iter()
        .map(|&x| vec![x; 5])
        .collect();
    let w: Vec<Vec<f32>> = [50.0, 2.5, 60.0, 0.5, 70.0, 80.0, 1.5, 90.0]
        .iter()
        .map(|&x| vec![x; 5])
        .collect();
    let cr: Vec<&[f32]> = c.iter().map(Vec::as_slice).collect();
    let wr: Vec<&[f32]> = w.iter().map(Vec::as_slice).collect();
    let (d, l) = run(&cr, &wr, Some(&[0.0; 4]), 1);
    assert_eq!(d.chosen, 6);
    let inf = f32::INFINITY;
    assert_eq!(
        l.forward(),
        &[inf, 0.0, inf, 0.5, 0.5, inf, -45.5, inf],
        "filtered candidates are not scored"
    );
    assert!(close(
        l.backward().unwrap(),
        &[5.0, 1.0, 7.0, 2.0, 3.0, 100.0, 4.0, 6.0]
    ));
}

#[test]
fn ah_3_filters_on_the_two_overlapping_steps_and_contrasts_on_all_five() {
    // PH = 5, AH = 3: the prior has CH = 2 steps (x = 0, 0), compared with steps 0, 1 only.
    // Candidates: c0 = [0,0,9,9,9] (L_B 0), c1 = [1,1,0,0,0] (1), c2 = [0,0,50,50,50] (0), c3 = [5;5] (5).
    // Kept n = 2: c0, c2 (equal L_B keep index order). k = max(1, 2/2) = 1 → pos = 0 (no neighbour).
    // Weak: w0 = [0;5] (0), w1 = [3;5] (3), w2 = [0,0,40,40,40] (0), w3 = [9;5] (9) → kept w0, w2.
    // neg(0) = min(D(c0,w0), D(c2,w0)) = min(27/5, 150/5) = 5.4;
    // neg(1) = min(D(c0,w2), D(c2,w2)) = min(93/5, 30/5) = 6. score = −5.4, −6 → c2.
    let (d, l) = run(
        &[
            &[0.0, 0.0, 9.0, 9.0, 9.0],
            &[1.0, 1.0, 0.0, 0.0, 0.0],
            &[0.0, 0.0, 50.0, 50.0, 50.0],
            &[5.0; 5],
        ],
        &[
            &[0.0; 5],
            &[3.0; 5],
            &[0.0, 0.0, 40.0, 40.0, 40.0],
            &[9.0; 5],
        ],
        Some(&[0.0, 0.0]),
        3,
    );
    assert_eq!(d.chosen, 2);
    let inf = f32::INFINITY;
    assert!(
        close(l.forward(), &[-5.4, inf, -6.0, inf]),
        "{:?}",
        l.forward()
    );
    assert!(close(l.backward().unwrap(), &[0.0, 1.0, 0.0, 5.0]));
}

#[test]
fn duplicate_samples_tie_to_the_first_and_self_drop_removes_one_zero() {
    // First step, PH = 2. c0 = c1 = c2 = [0, 0], c3 = [4, 4]; weak all [10, 10]. n = 4, k = 2.
    // Summed over steps: D(dup, dup) = 0, D(dup, c3) = 8, D(dup, weak) = 20, D(c3, weak) = 12.
    // pos(dup) = 2 smallest {0, 0, 0, 8} = {0, 0}, drop the first → 0 (the other duplicate still counts);
    // pos(c3) = {0 (self), 8}, drop the first → 8, /PH → 4. neg(r) = (12 + 20)/2 /PH = 8 for every r.
    // score = −8, −8, −8, −4 → the first duplicate.
    let (d, l) = run(
        &[&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0], &[4.0, 4.0]],
        &[&[10.0f32, 10.0][..]; 4],
        None,
        1,
    );
    assert_eq!(d.chosen, 0);
    assert_eq!(l.forward(), &[-8.0, -8.0, -8.0, -4.0]);

    // With a prior: c1 and c3 are identical and the most coherent; kept n = 2 in index order (c1, c3),
    // k = 1. The two most coherent weak samples w0 = w2 are identical too, so both scores tie
    // (−D(c1, w0) = −(5 + 5)/2 = −5) and the first kept, c1, wins.
    let (d, l) = run(
        &[&[3.0, 3.0], &[0.0, 0.0], &[2.0, 2.0], &[0.0, 0.0]],
        &[&[5.0, 5.0], &[9.0, 9.0], &[5.0, 5.0], &[7.0, 7.0]],
        Some(&[0.0]),
        1,
    );
    assert_eq!(d.chosen, 1);
    let inf = f32::INFINITY;
    assert_eq!(l.forward(), &[inf, -5.0, inf, -5.0]);
}

#[test]
fn needs_as_many_weak_samples_as_candidates() {
    let c = chunks(&[&[0.0], &[1.0]]);
    let w = chunks(&[&[0.0]]);
    let mut sel = BidReference::new(&Params::default().check().unwrap(), 1).unwrap();
    let e = sel
        .decide(
            &Input::new(
                Chunks::new(&c, 2, 1).unwrap(),
                Chunks::new(&w, 1, 1).unwrap(),
                None,
            ),
            &mut Losses::new(),
        )
        .unwrap_err();
    assert_eq!(
        e,
        Error::ReferenceWeakCount {
            candidates: 2,
            weak: 1
        }
    );
    assert!(e.to_string().contains("weak"));
}

#[test]
fn single_candidate_is_chosen() {
    // Degenerate sizes the official code cannot run (topk of 0): n = max(1, 1/2) = 1, k = 1.
    let (d, l) = run(&[&[3.0, 3.0]], &[&[1.0, 1.0]], Some(&[0.0]), 1);
    assert_eq!(d.chosen, 0);
    // pos = 0 (no neighbour), neg = D/PH = (2 + 2)/2 = 2.
    assert_eq!(l.forward(), &[-2.0]);
}

//! Property tests (1,000 cases each): permutation equivariance, translation invariance of the Euclidean
//! losses, L_B = 0 for a candidate that continues the prior, σ = 0 / σ = 1 reduce BID to coherence /
//! contrast, the stateful selectors equal the stateless scorer with explicit history, ties to the
//! lowest index, and `BidReference` against an exact integer transcription of the official algorithm.

use bid::{
    Distance, Input, Knn, Losses, Params, Scorer, Selector, SelectorKind, ValidParams,
    backward_coherence,
};
use proptest::prelude::*;
use tvd::Chunks;

const PH: usize = 5;

fn cfg() -> ProptestConfig {
    ProptestConfig::with_cases(1000)
}

fn points(len: usize) -> impl Strategy<Value = Vec<[f32; 2]>> {
    prop::collection::vec([1.0f32..511.0, 1.0f32..511.0], len)
}

/// One decision: candidates (n), weak (m), AH, prior (PH − AH steps), one previous set (n').
#[derive(Clone, Debug)]
struct Case {
    n: usize,
    m: usize,
    ah: usize,
    cands: Vec<[f32; 2]>,
    weak: Vec<[f32; 2]>,
    prior: Vec<[f32; 2]>,
    prev_n: usize,
    prev: Vec<[f32; 2]>,
}

fn case() -> impl Strategy<Value = Case> {
    (1usize..10, 0usize..8, 1usize..PH, 1usize..10).prop_flat_map(|(n, m, ah, pn)| {
        (
            points(n * PH),
            points(m * PH),
            points(PH - ah),
            points(pn * PH),
        )
            .prop_map(move |(cands, weak, prior, prev)| Case {
                n,
                m,
                ah,
                cands,
                weak,
                prior,
                prev_n: pn,
                prev,
            })
    })
}

fn params() -> impl Strategy<Value = Params> {
    (
        0.1f64..=1.0,
        0.0f64..5.0,
        prop::sample::select(vec![Knn::All, Knn::Half, Knn::K(3)]),
        any::<bool>(),
        prop::sample::select(vec![Distance::Euclidean, Distance::Cosine]),
        1usize..17,
    )
        .prop_map(
            |(decay, s, knn, normalize_weights, distance, bins)| Params {
                decay,
                s,
                knn,
                normalize_weights,
                distance,
                bins,
                ..Params::default()
            },
        )
}

impl Case {
    fn input(&self) -> Input<'_> {
        Input::new(
            Chunks::new(&self.cands, self.n, PH).unwrap(),
            Chunks::new(&self.weak, self.m, PH).unwrap(),
            Some(&self.prior),
        )
    }
    fn past(&self) -> [Chunks<'_>; 1] {
        [Chunks::new(&self.prev, self.prev_n, PH).unwrap()]
    }
}

fn score(kind: SelectorKind, p: &ValidParams, c: &Case, input: &Input) -> (bid::Decision, Losses) {
    let mut scorer = Scorer::new(kind, p, c.ah).unwrap();
    let mut l = Losses::new();
    let d = scorer.score(input, &c.past()[..], &mut l).unwrap();
    (d, l)
}

fn near(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-2 + 1e-5 * a.abs().max(b.abs())
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn permuting_candidates_permutes_the_losses(
        c in case(),
        p in params(),
        seed in any::<u64>(),
    ) {
        let p = p.check().unwrap();
        // A permutation from the seed (Fisher–Yates with a tiny LCG, reproducible from the case).
        let mut perm: Vec<usize> = (0..c.n).collect();
        let mut s = seed;
        for i in (1..c.n).rev() {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            perm.swap(i, (s >> 33) as usize % (i + 1));
        }
        let mut cp = c.clone();
        for (i, &j) in perm.iter().enumerate() {
            cp.cands[i * PH..(i + 1) * PH].copy_from_slice(&c.cands[j * PH..(j + 1) * PH]);
        }
        for kind in [SelectorKind::Coherence, SelectorKind::Contrast, SelectorKind::Bid, SelectorKind::TvBid] {
            let (d, l) = score(kind, &p, &c, &c.input());
            let (dp, lp) = score(kind, &p, &c, &cp.input());
            let (b, bp) = (l.backward().unwrap(), lp.backward().unwrap());
            for i in 0..c.n {
                // L_B of a candidate does not depend on the others: exactly equal.
                prop_assert_eq!(bp[i], b[perm[i]]);
                prop_assert!(near(lp.forward()[i], l.forward()[perm[i]]), "{kind}");
                prop_assert!(near(lp.combined()[i], l.combined()[perm[i]]), "{kind}");
            }
            // Histograms do not see the order: same TVD and σ, bit for bit.
            prop_assert_eq!((dp.tvd, dp.sigma), (d.tvd, d.sigma));
            // The choice is the same candidate, up to near-ties.
            prop_assert!(near(l.combined()[perm[dp.chosen]], l.combined()[d.chosen]));
        }
    }

    #[test]
    fn euclidean_losses_are_translation_invariant(
        c in case(),
        p in params(),
        t in [-200.0f32..200.0, -200.0f32..200.0],
    ) {
        let p = Params { distance: Distance::Euclidean, ..p }.check().unwrap();
        let shift = |v: &[[f32; 2]]| -> Vec<[f32; 2]> { v.iter().map(|q| [q[0] + t[0], q[1] + t[1]]).collect() };
        let ct = Case { cands: shift(&c.cands), weak: shift(&c.weak), prior: shift(&c.prior), ..c.clone() };
        for kind in [SelectorKind::Bid, SelectorKind::Contrast] {
            let (_, l) = score(kind, &p, &c, &c.input());
            let (_, lt) = score(kind, &p, &c, &ct.input());
            for i in 0..c.n {
                prop_assert!(near(lt.backward().unwrap()[i], l.backward().unwrap()[i]));
                prop_assert!(near(lt.forward()[i], l.forward()[i]), "{} vs {}", lt.forward()[i], l.forward()[i]);
            }
        }
    }

    #[test]
    fn backward_loss_of_a_candidate_continuing_the_prior_is_zero(
        c in case(),
        p in params(),
        j in any::<prop::sample::Index>(),
    ) {
        let mut c = c;
        let j = j.index(c.n);
        let ch = c.prior.len();
        c.cands[j * PH..j * PH + ch].copy_from_slice(&c.prior);
        let mut out = vec![0.0; c.n];
        let cands = Chunks::new(&c.cands, c.n, PH).unwrap();
        backward_coherence(cands, &c.prior, p.decay, p.normalize_weights, Distance::Euclidean, &mut out);
        prop_assert_eq!(out[j], 0.0);
        prop_assert!(out.iter().all(|&x| x >= 0.0));
        backward_coherence(cands, &c.prior, p.decay, p.normalize_weights, Distance::Cosine, &mut out);
        prop_assert!(out[j].abs() < 1e-5, "{}", out[j]);
    }

    #[test]
    fn sigma_0_is_coherence_and_sigma_1_is_contrast(c in case(), p in params()) {
        let coh = score(SelectorKind::Coherence, &p.check().unwrap(), &c, &c.input());
        let con = score(SelectorKind::Contrast, &p.check().unwrap(), &c, &c.input());
        let p0 = Params { sigma: 0.0, ..p.clone() }.check().unwrap();
        let p1 = Params { sigma: 1.0, ..p.clone() }.check().unwrap();
        let (d0, l0) = score(SelectorKind::Bid, &p0, &c, &c.input());
        let (d1, l1) = score(SelectorKind::Bid, &p1, &c, &c.input());
        prop_assert_eq!(d0.chosen, coh.0.chosen);
        prop_assert_eq!(l0.combined(), l0.backward().unwrap());
        prop_assert_eq!(d1.chosen, con.0.chosen);
        prop_assert_eq!(l1.combined(), l1.forward());
        // TV-BID with s = 0 has σ = tanh(0) = 0 whenever it has a TVD: coherence again.
        let ps = Params { s: 0.0, ..p }.check().unwrap();
        let (ds, _) = score(SelectorKind::TvBid, &ps, &c, &c.input());
        prop_assert_eq!(ds.sigma, 0.0);
        prop_assert_eq!(ds.chosen, coh.0.chosen);
    }

    #[test]
    fn chosen_is_the_first_minimum_of_the_combined_loss(c in case(), p in params()) {
        let p = p.check().unwrap();
        for kind in [SelectorKind::Coherence, SelectorKind::Contrast, SelectorKind::Bid, SelectorKind::TvBid] {
            let (d, l) = score(kind, &p, &c, &c.input());
            let v = l.combined();
            prop_assert!(v[..d.chosen].iter().all(|&x| x > v[d.chosen]));
            prop_assert!(v[d.chosen..].iter().all(|&x| x >= v[d.chosen]));
        }
    }

    #[test]
    fn stateful_selectors_equal_the_stateless_scorer(
        sets in prop::collection::vec((1usize..6).prop_flat_map(|n| (Just(n), points(n * PH))), 1..7),
        weak in points(3 * PH),
        priors in prop::collection::vec(prop::option::of(points(PH - 1)), 7),
        reset_at in 0usize..7,
        p in params(),
        window in 1usize..5,
    ) {
        let p = Params { window, ..p }.check().unwrap();
        let w = Chunks::new(&weak, 3, PH).unwrap();
        for kind in [SelectorKind::TvBid, SelectorKind::SwBid, SelectorKind::Bid] {
            let mut sel = kind.build(&p, 1).unwrap();
            let mut scorer = Scorer::new(kind, &p, 1).unwrap();
            let mut since_reset: Vec<Chunks> = Vec::new();
            let (mut l1, mut l2) = (Losses::new(), Losses::new());
            for (t, (n, data)) in sets.iter().enumerate() {
                if t == reset_at {
                    sel.reset();
                    since_reset.clear();
                }
                let c = Chunks::new(data, *n, PH).unwrap();
                let input = Input::new(c, w, priors[t].as_deref());
                let d1 = sel.decide(&input, &mut l1).unwrap();
                let d2 = scorer.score(&input, since_reset.as_slice(), &mut l2).unwrap();
                prop_assert_eq!(d1, d2);
                prop_assert_eq!(l1.forward(), l2.forward());
                prop_assert_eq!(l1.backward(), l2.backward());
                prop_assert_eq!(l1.combined(), l2.combined());
                prop_assert_eq!(sel.last_decision(), Some(d1));
                since_reset.push(c);
            }
        }
    }

    #[test]
    fn bid_reference_matches_the_official_algorithm(
        n in 1usize..12,
        xs in prop::collection::vec(0i64..16, 48),
        prior in prop::option::of(0i64..16),
    ) {
        // PH = 2 chunks on the x axis with small integer coordinates: duplicates and exact ties are
        // frequent, and every distance is an exact integer, so the oracle below is exact.
        let cand: Vec<[i64; 2]> = (0..n).map(|i| [xs[2 * i], xs[2 * i + 1]]).collect();
        let weak: Vec<[i64; 2]> = (0..n).map(|i| [xs[24 + 2 * i], xs[25 + 2 * i]]).collect();
        let to_f = |v: &[[i64; 2]]| -> Vec<[f32; 2]> {
            v.iter().flat_map(|c| c.iter().map(|&x| [x as f32, 0.0])).collect()
        };
        let (cf, wf) = (to_f(&cand), to_f(&weak));
        let pf = prior.map(|p| vec![[p as f32, 0.0]]);
        let mut sel = bid::BidReference::new(&ValidParams::default(), 1).unwrap();
        let mut l = Losses::new();
        let d = sel.decide(
            &Input::new(Chunks::new(&cf, n, 2).unwrap(), Chunks::new(&wf, n, 2).unwrap(), pf.as_deref()),
            &mut l,
        ).unwrap();

        // Oracle: docs/reference/bid-official.md §3–5 with exact integers.
        // L_B (CH = 1, weight 1) = |x_0 − prior|.
        let dist = |a: [i64; 2], b: [i64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs();
        let mut oc: Vec<usize> = (0..n).collect();
        let mut ow: Vec<usize> = (0..n).collect();
        let kept = match prior {
            Some(p) => {
                oc.sort_by_key(|&i| (cand[i][0] - p).abs());
                ow.sort_by_key(|&i| (weak[i][0] - p).abs());
                (n / 2).max(1)
            }
            None => n,
        };
        let k = (kept / 2).max(1);
        let s: Vec<i64> = (0..kept).map(|r| {
            let mut pos: Vec<i64> = (0..kept).map(|j| dist(cand[oc[r]], cand[oc[j]])).collect();
            let mut neg: Vec<i64> = (0..kept).map(|j| dist(cand[oc[j]], weak[ow[r]])).collect();
            pos.sort();
            neg.sort();
            let (pn, nn): (i64, i64) = (pos[1..k].iter().sum(), neg[..k].iter().sum());
            // score = pn/(k−1) − nn/k (pos = 0 when k = 1), times k(k−1) (or 1): exact integer.
            if k > 1 { pn * k as i64 - nn * (k as i64 - 1) } else { -nn }
        }).collect();
        let denom = if k > 1 { (k * (k - 1) * 2) as f32 } else { 2.0 };
        let best = *s.iter().min().unwrap();
        let rank = oc[..kept].iter().position(|&i| i == d.chosen);
        prop_assert!(rank.is_some(), "chosen candidate was filtered out");
        prop_assert_eq!(s[rank.unwrap()], best, "chosen is not a minimiser of the official score");
        for i in 0..n {
            match oc[..kept].iter().position(|&j| j == i) {
                Some(r) => prop_assert!((l.forward()[i] - s[r] as f32 / denom).abs() < 1e-4),
                None => prop_assert_eq!(l.forward()[i], f32::INFINITY),
            }
        }
    }
}

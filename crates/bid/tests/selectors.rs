//! Behaviour of the selectors: first decision, ties, σ per selector, TVD bookkeeping, reset, errors.

use bid::{
    Bid, Coherence, Contrast, Error, Input, Losses, Params, Random, Selector, SelectorKind,
    SlidingWindowBid, TvBid, ValidParams, selector_from_name,
};
use tvd::{Chunks, Estimator};

/// N chunks of PH = 5, chunk i constant at (x_i, y).
fn constant(xs: &[f32], y: f32) -> Vec<[f32; 2]> {
    xs.iter().flat_map(|&x| [[x, y]; 5]).collect()
}

fn view(d: &[[f32; 2]]) -> Chunks<'_> {
    Chunks::new(d, d.len() / 5, 5).unwrap()
}

#[test]
fn random_always_picks_the_first_sample_and_reports_losses() {
    let c = constant(&[400.0, 10.0, 11.0], 10.0);
    let w = constant(&[400.0], 10.0);
    let mut sel = Random::new(&ValidParams::default(), 1).unwrap();
    let mut l = Losses::new();
    let d = sel
        .decide(&Input::new(view(&c), view(&w), None), &mut l)
        .unwrap();
    assert_eq!((d.chosen, d.sigma, d.tvd), (0, 0.0, None));
    assert_eq!(l.forward().len(), 3);
    // Candidate 0 sits on the weak sample: the worst contrast, still chosen.
    assert!(l.forward()[0] > l.forward()[1]);
    assert_eq!(l.combined(), &[0.0; 3]);
}

#[test]
fn coherence_picks_argmin_backward_and_index_0_without_prior() {
    let c = constant(&[50.0, 300.0, 305.0], 10.0);
    let w = constant(&[], 0.0);
    let mut sel = Coherence::new(&ValidParams::default(), 1).unwrap();
    let mut l = Losses::new();
    let input = Input::new(view(&c), Chunks::new(&w, 0, 5).unwrap(), None);
    assert_eq!(sel.decide(&input, &mut l).unwrap().chosen, 0);
    assert!(l.backward().is_none());
    let prior = [[303.0, 10.0]; 4];
    let d = sel
        .decide(
            &Input::new(view(&c), Chunks::new(&w, 0, 5).unwrap(), Some(&prior)),
            &mut l,
        )
        .unwrap();
    assert_eq!((d.chosen, d.sigma), (2, 0.0));
    // L_B = Σ_{τ<4} 0.9^τ · |x − 303| (paper weights, unnormalised): 3.439 · 2 for candidate 2.
    let lb = l.backward().unwrap();
    assert!(
        (lb[2] - 2.0 * (1.0 + 0.9 + 0.81 + 0.729)).abs() < 1e-4,
        "{lb:?}"
    );
    assert_eq!(l.combined(), lb);
}

#[test]
fn first_decision_is_contrast_only_for_every_bid_variant() {
    // Per step: L_F(x=140) = (40+20+340)/3 − (340+330)/2 = −201.7; L_F(100) = 146.7 − 375 = −228.3;
    // L_F(120) = 133.3 − 355 = −221.7; L_F(480) > 0. Candidate 1 (x = 100) is the best contrast.
    let c = constant(&[140.0, 100.0, 120.0, 480.0], 200.0);
    let w = constant(&[480.0, 470.0], 200.0);
    for kind in [SelectorKind::Bid, SelectorKind::TvBid, SelectorKind::SwBid] {
        let mut sel = kind.build(&ValidParams::default(), 1).unwrap();
        let mut l = Losses::new();
        let d = sel
            .decide(&Input::new(view(&c), view(&w), None), &mut l)
            .unwrap();
        assert_eq!((d.chosen, d.sigma, d.tvd), (1, 1.0, None), "{kind}");
        assert_eq!(l.combined(), l.forward());
    }
}

#[test]
fn ties_go_to_the_lowest_index() {
    let c = constant(&[200.0, 100.0, 100.0, 100.0], 50.0);
    let w = constant(&[200.0], 50.0);
    let prior = [[100.0, 50.0]; 4];
    for kind in SelectorKind::ALL {
        if kind == SelectorKind::BidReference {
            continue; // needs M = N; covered in tests/reference.rs
        }
        let mut sel = kind.build(&ValidParams::default(), 1).unwrap();
        let mut l = Losses::new();
        let d = sel
            .decide(&Input::new(view(&c), view(&w), Some(&prior)), &mut l)
            .unwrap();
        let expected = if kind.takes_first_sample() { 0 } else { 1 };
        assert_eq!(d.chosen, expected, "{kind}");
    }
}

#[test]
fn bid_mixes_with_fixed_sigma_once_there_is_a_prior() {
    let p = Params {
        sigma: 0.25,
        ..Params::default()
    }
    .check()
    .unwrap();
    let c = constant(&[100.0, 150.0, 300.0], 50.0);
    let w = constant(&[400.0], 50.0);
    let prior = [[100.0, 50.0]; 4];
    let mut sel = Bid::new(&p, 1).unwrap();
    let mut l = Losses::new();
    let d = sel
        .decide(&Input::new(view(&c), view(&w), Some(&prior)), &mut l)
        .unwrap();
    assert_eq!(d.sigma, 0.25);
    let (f, b) = (l.forward(), l.backward().unwrap());
    for i in 0..3 {
        assert_eq!(l.combined()[i], 0.25 * f[i] + 0.75 * b[i]);
    }
    let best = (0..3)
        .min_by(|&a, &b| l.combined()[a].total_cmp(&l.combined()[b]))
        .unwrap();
    assert_eq!(d.chosen, best);
}

#[test]
fn tv_bid_sigma_is_tanh_of_s_times_pairwise_tvd_of_recorded_sets() {
    let p = Params {
        s: 3.0,
        bins: 8,
        ..Params::default()
    }
    .check()
    .unwrap();
    let ah = 3;
    // Decision 1 at x ≈ 100, decision 2: half of the samples moved to x ≈ 450.
    let c1 = constant(&[100.0, 101.0, 102.0, 103.0], 100.0);
    let c2 = constant(&[100.0, 101.0, 450.0, 451.0], 100.0);
    let w = constant(&[300.0], 300.0);
    let mut sel = TvBid::new(&p, ah).unwrap();
    let mut l = Losses::new();
    sel.decide(&Input::new(view(&c1), view(&w), None), &mut l)
        .unwrap();
    let prior = [[100.0, 100.0]; 2];
    let d = sel
        .decide(&Input::new(view(&c2), view(&w), Some(&prior)), &mut l)
        .unwrap();
    // Every overlapping step has the same histograms: TVD = 2/4 moved = 0.5 per step, mean 0.5.
    let mut est = Estimator::new(p.grid(), p.gamma()).unwrap();
    let expected = est
        .pairwise(Some(view(&c1)), view(&c2), ah)
        .unwrap()
        .mean()
        .unwrap();
    assert_eq!(expected, 0.5);
    assert_eq!(d.tvd, Some(0.5));
    assert_eq!(d.sigma, (3.0f64 * 0.5).tanh());
    assert_eq!(sel.last_tvd(), Some(0.5));
    assert_eq!(sel.last_sigma(), Some(d.sigma));
    // Reset forgets the recorded set: the next decision has no TVD and is contrast only.
    sel.reset();
    assert_eq!(sel.last_decision(), None);
    let d = sel
        .decide(&Input::new(view(&c2), view(&w), Some(&prior)), &mut l)
        .unwrap();
    assert_eq!((d.tvd, d.sigma), (None, 1.0));
}

#[test]
fn tv_bid_without_overlap_ah_equals_ph_is_contrast_only() {
    let c = constant(&[100.0, 200.0], 100.0);
    let w = constant(&[300.0], 300.0);
    let mut sel = TvBid::new(&ValidParams::default(), 5).unwrap();
    let mut l = Losses::new();
    for _ in 0..2 {
        // AH = PH: the prior is empty (treated as none) and the TVD has no overlapping step.
        let d = sel
            .decide(&Input::new(view(&c), view(&w), Some(&[])), &mut l)
            .unwrap();
        assert_eq!((d.tvd, d.sigma), (None, 1.0));
        assert!(l.backward().is_none());
    }
}

#[test]
fn sliding_window_uses_the_last_cq_sets_and_needs_ah_1() {
    let p = Params {
        window: 2,
        bins: 4,
        gamma: 0.5,
        ..Params::default()
    }
    .check()
    .unwrap();
    assert_eq!(
        SlidingWindowBid::new(&p, 3).unwrap_err(),
        Error::SlidingWindowAh(3)
    );
    let mut sel = SlidingWindowBid::new(&p, 1).unwrap();
    let w = constant(&[300.0], 300.0);
    // Three decisions; sets constant in time, so step k of an old set equals its step 0.
    let sets = [
        constant(&[10.0, 10.0], 10.0),   // t−2: same bin as the current
        constant(&[500.0, 500.0], 10.0), // t−1: disjoint from the current
        constant(&[10.0, 10.0], 10.0),   // t
    ];
    let mut l = Losses::new();
    let mut last = None;
    for (i, s) in sets.iter().enumerate() {
        let prior = [[10.0, 10.0]; 4];
        let prior = (i > 0).then_some(&prior[..]);
        last = Some(
            sel.decide(&Input::new(view(s), view(&w), prior), &mut l)
                .unwrap(),
        );
    }
    // k = 1: TVD 1, k = 2: TVD 0; ρ = (0.5, 0.25)/0.75 → TVD̄ = 2/3.
    let d = last.unwrap();
    assert!((d.tvd.unwrap() - 2.0 / 3.0).abs() < 1e-15);
    assert_eq!(d.sigma, tvd::sigma(1.0, d.tvd.unwrap()));
}

#[test]
fn failed_decision_records_nothing() {
    let mut sel = TvBid::new(&ValidParams::default(), 1).unwrap();
    let c = constant(&[100.0, 200.0], 100.0);
    let w = constant(&[300.0], 300.0);
    let mut l = Losses::new();
    sel.decide(&Input::new(view(&c), view(&w), None), &mut l)
        .unwrap();
    let mut bad = constant(&[400.0, 400.0], 400.0);
    bad[7][1] = f32::NAN;
    let e = sel
        .decide(&Input::new(view(&bad), view(&w), None), &mut l)
        .unwrap_err();
    assert_eq!(
        e,
        Error::NonFinite {
            field: "candidates[1][2]".into()
        }
    );
    // The next decision still compares with the first set (identical: TVD 0).
    let d = sel
        .decide(&Input::new(view(&c), view(&w), None), &mut l)
        .unwrap();
    assert_eq!(d.tvd, Some(0.0));
}

#[test]
fn input_errors_name_the_field() {
    let c = constant(&[100.0, 200.0], 100.0);
    let w = constant(&[300.0], 300.0);
    let w4: Vec<[f32; 2]> = vec![[1.0, 1.0]; 4];
    let mut l = Losses::new();
    let mut sel = Contrast::new(&ValidParams::default(), 2).unwrap();
    let cases: Vec<(Input, &str)> = vec![
        (
            Input::new(Chunks::new(&[], 0, 5).unwrap(), view(&w), None),
            "candidates: the candidate set is empty",
        ),
        (
            Input::new(view(&c), Chunks::new(&w4, 1, 4).unwrap(), None),
            "weak: chunks have PH = 4",
        ),
        (
            Input::new(view(&c), view(&w), Some(&c[..4])),
            "prior: has 4 steps, expected PH - AH = 3",
        ),
    ];
    for (input, msg) in cases {
        let e = sel.decide(&input, &mut l).unwrap_err().to_string();
        assert!(e.starts_with(msg), "{e}");
    }
    let short: Vec<[f32; 2]> = vec![[1.0, 1.0]; 2];
    let mut sel = Contrast::new(&ValidParams::default(), 3).unwrap();
    let e = sel
        .decide(
            &Input::new(
                Chunks::new(&short, 1, 2).unwrap(),
                Chunks::new(&[], 0, 2).unwrap(),
                None,
            ),
            &mut l,
        )
        .unwrap_err();
    assert_eq!(e, Error::InvalidAh { ah: 3, ph: 2 });
    let mut bad_prior = [[1.0f32, 1.0]; 3];
    bad_prior[1][0] = f32::INFINITY;
    let mut sel = Contrast::new(&ValidParams::default(), 2).unwrap();
    let e = sel
        .decide(&Input::new(view(&c), view(&w), Some(&bad_prior)), &mut l)
        .unwrap_err();
    assert_eq!(e.to_string(), "prior[1]: coordinate is not finite");
}

#[test]
fn huge_coordinates_give_an_error_not_a_nan_choice() {
    let c = constant(&[3e38, -3e38], 0.0);
    let w = constant(&[0.0], 0.0);
    let mut sel = Contrast::new(&ValidParams::default(), 1).unwrap();
    let e = sel
        .decide(&Input::new(view(&c), view(&w), None), &mut Losses::new())
        .unwrap_err();
    assert!(matches!(e, Error::NonFiniteLoss { .. }), "{e}");
}

#[test]
fn names_round_trip_and_unknown_names_list_the_valid_ones() {
    for (kind, name) in SelectorKind::ALL.iter().zip(SelectorKind::NAMES) {
        assert_eq!(kind.name(), name);
        assert_eq!(name.parse::<SelectorKind>().unwrap(), *kind);
        let sel = selector_from_name(name, &ValidParams::default(), 1).unwrap();
        assert_eq!(sel.kind(), *kind);
    }
    let e = SelectorKind::from_name("tvbid").unwrap_err().to_string();
    assert_eq!(
        e,
        "unknown selector \"tvbid\"; valid names: random, coherence, contrast, bid, tv-bid, sw-bid, bid-reference, temporal-ensemble, ema"
    );
    assert!(selector_from_name("bid", &ValidParams::default(), 0).is_err());
}

#[test]
fn selectors_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Random>();
    check::<Coherence>();
    check::<Contrast>();
    check::<Bid>();
    check::<TvBid>();
    check::<SlidingWindowBid>();
    check::<bid::BidReference>();
    check::<bid::Scorer>();
    check::<Losses>();
    fn send<T: Send + ?Sized>() {}
    send::<dyn Selector>();
}

//! `bid::score`: the request/response core of `cargo xtask bid score`; shape checks name the field.

use bid::{Error, Params, ScoreRequest, score};

fn chunk(x: f64, ph: usize) -> Vec<Vec<f64>> {
    (0..ph).map(|t| vec![x + t as f64, 100.0]).collect()
}

fn request(selector: &str) -> ScoreRequest {
    ScoreRequest {
        selector: selector.into(),
        candidates: vec![chunk(100.0, 5), chunk(110.0, 5), chunk(300.0, 5)],
        weak: vec![chunk(300.0, 5), chunk(310.0, 5), chunk(290.0, 5)],
        prior: Some(chunk(111.0, 4)),
        previous_samples: vec![
            vec![chunk(99.0, 5), chunk(109.0, 5), chunk(299.0, 5)],
            vec![chunk(99.0, 5), chunk(400.0, 5), chunk(299.0, 5)],
        ],
        ah: 1,
        params: Params::default(),
    }
}

#[test]
fn every_selector_scores_a_valid_request() {
    for name in bid::SelectorKind::NAMES {
        let r = score(&request(name)).unwrap();
        assert!(r.chosen < 3, "{name}");
        assert_eq!(r.forward.len(), 3);
        assert_eq!(r.combined.len(), 3);
        assert_eq!(r.backward.as_ref().map(Vec::len), Some(3));
        assert_eq!(
            r.tvd.is_some(),
            name == "tv-bid" || name == "sw-bid",
            "{name}"
        );
        if name != "bid-reference" {
            assert!(r.forward.iter().all(Option::is_some));
        }
    }
}

#[test]
fn tv_bid_reads_the_last_previous_set_and_sw_bid_the_window() {
    let r = score(&request("tv-bid")).unwrap();
    let tvd = r.tvd.unwrap();
    assert_eq!(r.sigma, tvd::sigma(1.0, tvd));
    // Same answer as feeding the sets one by one to a stateful selector.
    use bid::{Input, Losses, Selector, TvBid};
    let flat = |s: &[Vec<Vec<f64>>]| -> Vec<[f32; 2]> {
        s.iter()
            .flatten()
            .map(|p| [p[0] as f32, p[1] as f32])
            .collect()
    };
    let req = request("tv-bid");
    let mut sel = TvBid::new(&bid::ValidParams::default(), 1).unwrap();
    let mut l = Losses::new();
    let w = flat(&req.weak);
    for set in &req.previous_samples {
        let d = flat(set);
        sel.decide(
            &Input::new(
                tvd::Chunks::new(&d, 3, 5).unwrap(),
                tvd::Chunks::new(&w, 3, 5).unwrap(),
                None,
            ),
            &mut l,
        )
        .unwrap();
    }
    let c = flat(&req.candidates);
    let prior: Vec<[f32; 2]> = req
        .prior
        .unwrap()
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32])
        .collect();
    let d = sel
        .decide(
            &Input::new(
                tvd::Chunks::new(&c, 3, 5).unwrap(),
                tvd::Chunks::new(&w, 3, 5).unwrap(),
                Some(&prior),
            ),
            &mut l,
        )
        .unwrap();
    assert_eq!((d.chosen, d.sigma, d.tvd), (r.chosen, r.sigma, r.tvd));
    assert_eq!(r.backward.unwrap(), l.backward().unwrap());
    let sw = score(&request("sw-bid")).unwrap();
    assert!(sw.tvd.is_some());
}

#[test]
fn bid_reference_reports_filtered_candidates_as_none() {
    let mut req = request("bid-reference");
    req.candidates.push(chunk(500.0, 5));
    req.weak.push(chunk(20.0, 5));
    let r = score(&req).unwrap();
    // N = 4 with a prior: n = 2 kept, so two candidates have no score.
    assert_eq!(r.forward.iter().filter(|x| x.is_none()).count(), 2);
    assert!(r.forward[r.chosen].is_some());
}

#[test]
fn shape_errors_name_the_field() {
    let check = |f: &dyn Fn(&mut ScoreRequest), expected: &str| {
        let mut r = request("tv-bid");
        f(&mut r);
        let e = score(&r).unwrap_err().to_string();
        assert!(e.contains(expected), "{e:?} should contain {expected:?}");
    };
    check(
        &|r| r.candidates.clear(),
        "candidates: the candidate set is empty",
    );
    check(
        &|r| r.candidates[1].pop().map(drop).unwrap(),
        "candidates[1]: has 4 steps, candidates[0] has 5",
    );
    check(
        &|r| r.candidates[2][3].push(1.0),
        "candidates[2][3]: has 3 values, expected 2",
    );
    check(
        &|r| r.candidates[0] = vec![],
        "candidates[0]: chunk has no steps",
    );
    check(
        &|r| r.candidates[0][0][1] = 1e300,
        "candidates[0][0]: coordinate is not finite",
    );
    check(
        &|r| r.weak = vec![chunk(1.0, 4)],
        "weak: chunks have PH = 4 but candidates have PH = 5",
    );
    check(
        &|r| r.weak[2].pop().map(drop).unwrap(),
        "weak[2]: has 4 steps",
    );
    check(
        &|r| r.prior = Some(chunk(1.0, 3)),
        "prior: has 3 steps, expected PH - AH = 4",
    );
    check(
        &|r| r.prior.as_mut().unwrap()[1] = vec![1.0],
        "prior[1]: has 1 values",
    );
    check(&|r| r.ah = 0, "ah (action horizon) must be in 1..=5");
    check(&|r| r.ah = -2, "got -2");
    check(&|r| r.ah = 6, "got 6");
    check(
        &|r| r.previous_samples[1] = vec![chunk(1.0, 6)],
        "previous_samples[1]: chunks have PH = 6",
    );
    check(
        &|r| r.previous_samples[0] = vec![],
        "previous_samples[0]: empty sample set",
    );
    check(
        &|r| r.previous_samples[0][1][0] = vec![],
        "previous_samples[0][1][0]: has 0 values",
    );
    check(
        &|r| r.selector = "bidd".into(),
        "valid names: random, coherence",
    );
    check(&|r| r.params.gamma = 2.0, "gamma must be");
    let mut r = request("sw-bid");
    r.ah = 2;
    r.prior = Some(chunk(1.0, 3));
    assert_eq!(score(&r).unwrap_err(), Error::SlidingWindowAh(2));
}

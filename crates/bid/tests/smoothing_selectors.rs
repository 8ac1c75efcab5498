//! The `ema` and `temporal-ensemble` selectors: they take the first sample, declare their smoothing
//! with the official / ACT parameters, and `temporal-ensemble` refuses AH > 1.

use bid::{
    EmaParams, EnsembleParams, Input, Losses, SelectorKind, Smoothing, ValidParams,
    selector_from_name,
};
use tvd::Chunks;

#[test]
fn smoothing_selectors_take_the_first_sample_and_declare_their_smoothing() {
    // Candidate 1 is both the most coherent and the best contrast: only first-sample kinds pick 0.
    let cands = [[300.0f32, 300.0]; 5]
        .into_iter()
        .chain([[100.0, 100.0]; 5])
        .collect::<Vec<_>>();
    let weak = [[300.0f32, 300.0]; 5];
    let prior = [[100.0f32, 100.0]; 4];
    let (c, w) = (
        Chunks::new(&cands, 2, 5).unwrap(),
        Chunks::new(&weak, 1, 5).unwrap(),
    );
    for kind in SelectorKind::ALL {
        if kind == SelectorKind::BidReference {
            continue; // needs M = N
        }
        let mut sel = kind.build(&ValidParams::default(), 1).unwrap();
        let d = sel
            .decide(&Input::new(c, w, Some(&prior)), &mut Losses::new())
            .unwrap();
        assert_eq!(d.chosen == 0, kind.takes_first_sample(), "{kind}");
        assert_eq!(sel.smoothing(), kind.smoothing(), "{kind}");
    }
    let ema = selector_from_name("ema", &ValidParams::default(), 3).unwrap();
    assert_eq!(
        ema.smoothing(),
        Smoothing::Ema(EmaParams { beta: 0.25 }.check().unwrap())
    );
    let te = selector_from_name("temporal-ensemble", &ValidParams::default(), 1).unwrap();
    assert_eq!(
        te.smoothing(),
        Smoothing::TemporalEnsemble(EnsembleParams { m: 0.01 }.check().unwrap())
    );
    assert_eq!(SelectorKind::Bid.smoothing(), Smoothing::None);
}

#[test]
fn temporal_ensemble_needs_closed_loop() {
    let e = selector_from_name("temporal-ensemble", &ValidParams::default(), 3)
        .err()
        .expect("AH = 3 refused")
        .to_string();
    assert_eq!(
        e,
        "temporal-ensemble is defined for ah = 1 only (ACT ensembles a new chunk at every step), got ah = 3"
    );
}

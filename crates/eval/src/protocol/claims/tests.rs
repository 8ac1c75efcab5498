//! Tests of the protocol report on small synthetic tuning and test stores.

use super::*;

use crate::protocol::claims::fixtures::{claims_report, params};
use crate::protocol::fixtures::{protocol, seeds, tuned_fixture, tv};

fn line<'a>(r: &'a ProtocolReport, label: &str) -> Option<&'a Table1Line> {
    r.table1.iter().find(|l| l.label == label)
}

#[test]
fn tuned_configuration_is_chosen_on_tuning_and_reported_on_test() {
    let (tuning, test) = tuned_fixture();
    let r = build(&tuning, &test, &protocol(), &params()).unwrap();
    assert_eq!(r.selections.len(), 1);
    assert_eq!(r.selections[0].spec, tv(2.0, 8));
    let tuned = line(&r, "TV-BID (tuned)").unwrap();
    for c in &tuned.cells {
        let s = c.ours.as_ref().unwrap();
        assert_eq!(s.config.selector, tv(2.0, 8));
        assert_eq!(s.episodes, 600);
        assert_eq!(s.success_per_seed, vec![60.0, 55.0, 55.0]);
        // numpy: np.mean([60, 55, 55]) = 56.666…, np.std([60, 55, 55], ddof=1) = 2.886751345948129
        assert!((s.success_mean - 170.0 / 3.0).abs() < 1e-12);
        assert!((s.success_std - 2.886751345948129).abs() < 1e-12);
        assert!(s.success_ci.0 < s.success_mean && s.success_mean < s.success_ci.1);
    }
    let fixed = line(&r, "TV-BID (paper's s = 1, b = 12, fixed)").unwrap();
    assert_eq!(
        fixed.cells[1].ours.as_ref().unwrap().config.selector,
        PAPER_TV_BID
    );
    // Baselines present in the test records get rows; absent ones do not.
    assert!(line(&r, "EMA sampler (bid_lerobot, β = 0.25)").is_some());
    assert!(line(&r, "Temporal ensembling (ACT, m = 0.01)").is_none());
    assert!(line(&r, "Coherence only").is_none());
    assert!(line(&r, "SW-BID (tuned)").is_none());
    assert_eq!(r.test_episodes_per_cell, (600, 600));
    // The grid-sensitivity table is the per-cell best on tuning episodes: tv(1,12) at η = 0 (80 %).
    let g = &r.grid_sensitivity;
    let best0 = g
        .iter()
        .find(|l| l.label.starts_with("TVD-BID"))
        .unwrap()
        .cells[0]
        .ours
        .as_ref()
        .unwrap();
    assert_eq!(
        (best0.config.selector, best0.success_mean),
        (tv(1.0, 12), 80.0)
    );
    // The report round-trips through JSON (tables.json).
    let json = serde_json::to_string(&r).unwrap();
    let back: ProtocolReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back.selections, r.selections);
}

#[test]
fn swapped_or_incomplete_stores_are_errors() {
    let (tuning, test) = tuned_fixture();
    let e = build(&test, &tuning, &protocol(), &params()).unwrap_err();
    assert!(e.to_string().contains("start state"), "{e}");
    // A tuned configuration that was never run on the test start states.
    let no_tuned: Vec<UnitRecord> = test
        .iter()
        .filter(|r| r.unit.config.selector != tv(2.0, 8))
        .cloned()
        .collect();
    let e = build(&tuning, &no_tuned, &protocol(), &params()).unwrap_err();
    assert!(
        e.to_string()
            .contains("tv-bid(s=2,b=8) at AH = 1 has no test episodes"),
        "{e}"
    );
}

#[test]
fn paired_claims_hold_contradict_or_detect_nothing() {
    let r = claims_report();
    let claim = |s: &str| r.claims.iter().find(|c| c.statement == s).unwrap();
    let holds =
        claim("Closed loop (AH = 1): TV-BID (tuned) beats BID (official) under noise (η > 0)");
    assert_eq!(holds.verdict, "holds");
    let p = holds.cells[0].comparison.as_ref().unwrap();
    assert_eq!((p.pairs, p.a_only, p.b_only), (600, 90, 0));
    assert!((p.diff_pp - 15.0).abs() < 1e-9);
    // scipy: stats.binomtest(0, 90, 0.5).pvalue = 2 · 0.5**90 = 1.6155871338926322e-27
    assert!(
        (p.mcnemar_p / 1.6155871338926322e-27 - 1.0).abs() < 1e-9,
        "{}",
        p.mcnemar_p
    );
    let contra =
        claim("Closed loop (AH = 1): TV-BID (tuned) beats BID (paper mix) under noise (η > 0)");
    assert_eq!(contra.verdict, "contradicted");
    assert_eq!(
        contra.cells[0].comparison.as_ref().unwrap().verdict,
        PairedVerdict::Contradicted
    );
    let none =
        claim("Closed loop (AH = 1): SW-BID (tuned) beats BID (official) under noise (η > 0)");
    assert_eq!(none.verdict, "no difference detected");
    let n = none.cells[0].comparison.as_ref().unwrap();
    assert_eq!((n.a_only, n.b_only, n.mcnemar_p), (60, 60, 1.0));
    let PairedVerdict::NoDifferenceDetected { mde_pp: Some(mde) } = n.verdict else {
        panic!("{:?}", n.verdict)
    };
    // 120 discordant of 600 (ψ = 0.2), as in paired::tests: 5.105 points.
    assert!((mde - 5.10492762831693).abs() < 1e-6, "{mde}");
    // The paper's fixed configuration was not run on the test states: not run, not an error.
    let fixed = claim(
        "Closed loop (AH = 1): TV-BID (s = 1, b = 12) beats BID (official) under noise (η > 0)",
    );
    assert_eq!(fixed.verdict, "not run");
}

#[test]
fn overall_verdicts_combine_cells() {
    let cell = |verdict| ClaimCell {
        ah: 1,
        noise: 1.0,
        a: RunConfig {
            ah: 1,
            noise: 1.0,
            selector: SelectorSpec::Random,
            temperature: None,
        },
        b: RunConfig {
            ah: 1,
            noise: 1.0,
            selector: SelectorSpec::Bid,
            temperature: None,
        },
        comparison: Some(PairedComparison {
            pairs: 10,
            seeds: 1,
            success_a: 0.0,
            success_b: 0.0,
            a_only: 0,
            b_only: 0,
            diff_pp: 0.0,
            ci_pp: (0.0, 0.0),
            mcnemar_p: 1.0,
            mde_pp: None,
            verdict,
        }),
    };
    let (h, c, n) = (
        PairedVerdict::Holds,
        PairedVerdict::Contradicted,
        PairedVerdict::NoDifferenceDetected { mde_pp: None },
    );
    assert_eq!(overall(&[cell(h), cell(h)], false), "holds");
    assert_eq!(overall(&[cell(h), cell(n)], false), "mixed");
    assert_eq!(overall(&[cell(h), cell(h), cell(n)], true), "holds");
    assert_eq!(overall(&[cell(h), cell(h), cell(c)], true), "mixed");
    assert_eq!(overall(&[cell(c), cell(c)], false), "contradicted");
    assert_eq!(
        overall(&[cell(n), cell(n)], false),
        "no difference detected"
    );
    assert_eq!(overall(&[], false), "not run");
}

#[test]
fn open_loop_claims_pair_across_loop_modes_on_the_same_start_states() {
    let mut tuning = Vec::new();
    let mut test = Vec::new();
    for ah in [1, 3] {
        for noise in [0.0, 1.0] {
            tuning.extend(seeds(Stage::Tuning, ah, noise, tv(2.0, 8), |_, i| i < 25));
        }
    }
    for noise in [0.0, 1.0] {
        // Open loop: TV-BID and official BID identical (no discordant start state); closed loop 50 fewer.
        test.extend(seeds(Stage::Test, 3, noise, tv(2.0, 8), |_, i| i < 150));
        test.extend(seeds(
            Stage::Test,
            3,
            noise,
            SelectorSpec::BidReference,
            |_, i| i < 150,
        ));
        test.extend(seeds(Stage::Test, 1, noise, tv(2.0, 8), |_, i| i < 100));
    }
    let r = build(&tuning, &test, &protocol(), &params()).unwrap();
    let loop_mode = r
        .claims
        .iter()
        .find(|c| c.statement.starts_with("Open-loop TV-BID"))
        .unwrap();
    assert_eq!(loop_mode.cells.len(), 2);
    assert_eq!(loop_mode.verdict, "holds");
    let p = loop_mode.cells[1].comparison.as_ref().unwrap();
    assert_eq!((p.a_only, p.b_only, p.diff_pp), (150, 0, 25.0));
    let same = r
        .claims
        .iter()
        .find(|c| {
            c.statement
                == "Open loop (AH = 3): TV-BID (tuned) beats BID (official) at every noise level"
        })
        .unwrap();
    assert_eq!(same.cells.len(), 2);
    assert_eq!(same.verdict, "no difference detected");
    let n = same.cells[0].comparison.as_ref().unwrap();
    assert_eq!(
        (n.a_only, n.b_only, n.diff_pp, n.mcnemar_p),
        (0, 0, 0.0, 1.0)
    );
    // Closed-loop claims cover η > 0 only.
    let closed = r
        .claims
        .iter()
        .find(|c| {
            c.statement
                .starts_with("Closed loop (AH = 1): TV-BID (tuned) beats BID (official)")
        })
        .unwrap();
    assert_eq!(closed.cells.len(), 1);
    assert_eq!(
        (closed.cells[0].noise, closed.verdict.as_str()),
        (1.0, "not run")
    );
}

//! Unit behaviour of grids, histograms and the two estimators, with hand-computed reference values.

use tvd::{
    Chunks, Error, Estimate, Estimator, Grid, Histogram, History, NoOverlap, PairwiseTracker,
    PastSamples, WindowTracker,
};

/// One chunk per point: a set of N chunks whose step `t` holds `steps[t][i]`.
fn set_from_steps(steps: &[Vec<[f32; 2]>]) -> (Vec<[f32; 2]>, usize, usize) {
    let ph = steps.len();
    let n = steps[0].len();
    let mut data = vec![[0.0; 2]; n * ph];
    for (t, pts) in steps.iter().enumerate() {
        for (i, p) in pts.iter().enumerate() {
            data[i * ph + t] = *p;
        }
    }
    (data, n, ph)
}

#[test]
fn grid_rejects_bad_fields() {
    assert_eq!(Grid::pusht(0), Err(Error::InvalidBins(0)));
    assert!(matches!(Grid::pusht(5000), Err(Error::TooManyBins { .. })));
    let e = Grid::new(4, [0.0, 5.0], [1.0, 5.0]).unwrap_err();
    assert_eq!(
        e,
        Error::InvalidBounds {
            axis: 1,
            lo: 5.0,
            hi: 5.0
        }
    );
    assert!(e.to_string().contains("axis 1"));
    assert!(Grid::new(4, [f64::NAN, 0.0], [1.0, 1.0]).is_err());
    assert!(Grid::new(4, [0.0, 0.0], [f64::INFINITY, 1.0]).is_err());
    assert!(Grid::new(4, [-f64::MAX, 0.0], [f64::MAX, 1.0]).is_err());
}

#[test]
fn bin_formula_edges_and_clamping() {
    // b = 12 over [0, 512]: bin width 42.666..; floor(x / 512 * 12).
    let g = Grid::pusht(12).unwrap();
    assert_eq!(g.axis_bin(0, 0.0), 0);
    assert_eq!(g.axis_bin(0, 42.6), 0);
    assert_eq!(g.axis_bin(0, 42.7), 1);
    assert_eq!(g.axis_bin(0, 256.0), 6); // 256 / 512 * 12 = 6 exactly
    assert_eq!(g.axis_bin(0, 511.99), 11);
    assert_eq!(g.axis_bin(0, 512.0), 11); // hi goes to the last bin
    assert_eq!(g.axis_bin(0, 1e30), 11);
    assert_eq!(g.axis_bin(0, -1.0), 0);
    assert_eq!(g.bin([256.0, 0.0]), Some(6 * 12));
    assert_eq!(g.bin([0.0, 256.0]), Some(6));
    assert_eq!(g.bin([f32::INFINITY, 0.0]), None);
    // Shifted bounds.
    let g = Grid::new(2, [-1.0, 10.0], [1.0, 20.0]).unwrap();
    assert_eq!(g.bin([-0.5, 19.0]), Some(1));
    assert_eq!(g.bin([0.0, 10.0]), Some(2));
}

#[test]
fn histogram_rejects_nan_and_empty_and_is_reusable() {
    let g = Grid::pusht(4).unwrap();
    let mut h = Histogram::new(g);
    assert_eq!(h.fill(&[]), Err(Error::EmptySamples("histogram")));
    let e = h.fill(&[[1.0, 1.0], [f32::NAN, 2.0]]).unwrap_err();
    assert!(matches!(e, Error::NonFinitePoint { index: 1, .. }), "{e}");
    assert!(h.is_empty());
    h.fill(&[[1.0, 1.0], [500.0, 1.0], [500.0, 2.0]]).unwrap();
    assert_eq!(h.total(), 3);
    assert_eq!(h.counts()[0], 1);
    assert_eq!(h.counts()[3 * 4], 2);
    // Refilling replaces the previous content.
    h.fill(&[[500.0, 500.0]]).unwrap();
    assert_eq!(h.total(), 1);
    assert_eq!(h.probability(15), 1.0);
}

#[test]
fn tvd_with_different_totals_matches_probability_formula() {
    let g = Grid::pusht(2).unwrap();
    // P = (2/3, 1/3, 0, 0), Q = (1/4, 1/4, 1/2, 0): ½ (5/12 + 1/12 + 1/2) = 1/2.
    let p = Histogram::from_points(g, &[[1.0, 1.0], [1.0, 2.0], [1.0, 300.0]]).unwrap();
    let q =
        Histogram::from_points(g, &[[1.0, 1.0], [1.0, 300.0], [300.0, 1.0], [300.0, 2.0]]).unwrap();
    assert_eq!(p.tvd(&q), 0.5);
    assert_eq!(q.tvd(&p), 0.5);
}

#[test]
fn pairwise_aligns_overlapping_steps_for_ah_3() {
    // PH = 5, AH = 3: prev steps 3, 4 against curr steps 0, 1 (paper: t_i = t + AH + x − 1).
    let far = [480.0, 480.0];
    let a = [10.0, 10.0];
    let b = [10.0, 200.0];
    // prev: steps 0..2 anywhere, step 3 = {a, a}, step 4 = {a, b}.
    let (prev, n, ph) = set_from_steps(&[
        vec![far, far],
        vec![far, far],
        vec![far, far],
        vec![a, a],
        vec![a, b],
    ]);
    // curr: step 0 = {a, a} (same as prev step 3), step 1 = {b, b} (one point moved), rest anywhere.
    let (curr, _, _) = set_from_steps(&[
        vec![a, a],
        vec![b, b],
        vec![a, far],
        vec![b, far],
        vec![far, a],
    ]);
    let mut est = Estimator::new(Grid::pusht(4).unwrap(), 0.5).unwrap();
    let e = est
        .pairwise(
            Some(Chunks::new(&prev, n, ph).unwrap()),
            Chunks::new(&curr, n, ph).unwrap(),
            3,
        )
        .unwrap();
    assert_eq!(e.terms(), &[0.0, 0.5]);
    // ρ = (0.5, 0.25) / 0.75; mean = 0.25 * 0.5 / 0.75 = 1/6.
    let Estimate::Overlap(o) = e else {
        panic!("expected an overlap")
    };
    assert!((o.mean - 1.0 / 6.0).abs() < 1e-15, "{}", o.mean);
    assert!((o.weights[0] - 2.0 / 3.0).abs() < 1e-15);
}

#[test]
fn pairwise_reports_no_overlap_explicitly() {
    let d = [[1.0f32, 1.0]; 5];
    let c = Chunks::new(&d, 1, 5).unwrap();
    let mut est = Estimator::new(Grid::pusht(8).unwrap(), 0.9).unwrap();
    assert_eq!(
        est.pairwise(None, c, 1).unwrap(),
        Estimate::NoOverlap(NoOverlap::NoPrevious)
    );
    assert_eq!(
        est.pairwise(Some(c), c, 5).unwrap(),
        Estimate::NoOverlap(NoOverlap::NoOverlappingSteps)
    );
    assert_eq!(
        est.pairwise(Some(c), c, 6).unwrap_err(),
        Error::InvalidAh { ah: 6, ph: 5 }
    );
    assert_eq!(
        est.pairwise(Some(c), c, 0).unwrap_err(),
        Error::InvalidAh { ah: 0, ph: 5 }
    );
    let d4 = [[1.0f32, 1.0]; 4];
    let c4 = Chunks::new(&d4, 1, 4).unwrap();
    assert!(matches!(
        est.pairwise(Some(c4), c, 1),
        Err(Error::PhMismatch {
            expected: 5,
            got: 4,
            ..
        })
    ));
}

#[test]
fn window_uses_lag_k_step_k_and_k_limits() {
    // PH = 3, N = 1. Current step 0 at `x`. Set drawn 1 ago predicted x at its step 1; the one drawn
    // 2 ago predicted y at its step 2.
    let x = [10.0, 10.0];
    let y = [400.0, 400.0];
    let z = [250.0, 10.0];
    let old2 = [z, z, y]; // step 2 = y
    let old1 = [z, x, z]; // step 1 = x
    let curr = [x, z, z];
    let past = [
        Chunks::new(&old2, 1, 3).unwrap(),
        Chunks::new(&old1, 1, 3).unwrap(),
    ];
    let curr = Chunks::new(&curr, 1, 3).unwrap();
    let mut est = Estimator::new(Grid::pusht(4).unwrap(), 0.5).unwrap();
    let e = est.sliding_window(&past[..], curr, 4).unwrap();
    assert_eq!(e.terms(), &[0.0, 1.0]); // k = 1 agrees, k = 2 is disjoint
    assert!((e.mean().unwrap() - 1.0 / 3.0).abs() < 1e-15); // (0.5·0 + 0.25·1) / 0.75
    // CQ = 1: only the previous set.
    assert_eq!(
        est.sliding_window(&past[..], curr, 1).unwrap().mean(),
        Some(0.0)
    );
    // Only one past set available.
    assert_eq!(
        est.sliding_window(&past[1..], curr, 4).unwrap().terms(),
        &[0.0]
    );
    assert_eq!(
        est.sliding_window(&past[..0], curr, 4).unwrap(),
        Estimate::NoOverlap(NoOverlap::NoPrevious)
    );
    assert_eq!(
        est.sliding_window(&past[..], curr, 0).unwrap_err(),
        Error::InvalidWindow(0)
    );
}

#[test]
fn window_with_cq_1_equals_pairwise_at_current_step() {
    // CQ = 1, AH = 1: the previous set's step 1 against the current step 0, which is the pairwise
    // estimator's first term.
    let prev: Vec<[f32; 2]> = (0..20).map(|i| [i as f32 * 25.0, 100.0]).collect();
    let curr: Vec<[f32; 2]> = (0..20).map(|i| [300.0, i as f32 * 25.0]).collect();
    let prev = Chunks::new(&prev, 4, 5).unwrap();
    let curr = Chunks::new(&curr, 4, 5).unwrap();
    let mut est = Estimator::new(Grid::pusht(8).unwrap(), 0.9).unwrap();
    let pw = est.pairwise(Some(prev), curr, 1).unwrap().terms()[0];
    let sw = est
        .sliding_window(&[prev][..], curr, 1)
        .unwrap()
        .mean()
        .unwrap();
    assert_eq!(pw, sw);
}

#[test]
fn history_ring_evicts_oldest_and_clears() {
    let sets: Vec<[[f32; 2]; 1]> = (0..5).map(|i| [[i as f32, 0.0]]).collect();
    let mut h = History::new(3);
    for s in &sets {
        h.push(Chunks::new(s, 1, 1).unwrap());
    }
    assert_eq!(h.count(), 3);
    assert_eq!(h.back(1).unwrap().get(0, 0)[0], 4.0);
    assert_eq!(h.back(3).unwrap().get(0, 0)[0], 2.0);
    assert!(h.back(4).is_none() && h.back(0).is_none());
    h.clear();
    assert!(h.is_empty() && h.back(1).is_none());
    h.push(Chunks::new(&sets[1], 1, 1).unwrap());
    assert_eq!(h.back(1).unwrap().get(0, 0)[0], 1.0);
    let mut none = History::new(0);
    none.push(Chunks::new(&sets[0], 1, 1).unwrap());
    assert_eq!(none.count(), 0);
}

#[test]
fn trackers_match_explicit_history_and_reset() {
    let grid = Grid::pusht(6).unwrap();
    let sets: Vec<Vec<[f32; 2]>> = (0..6)
        .map(|d| {
            (0..15)
                .map(|k| {
                    [
                        (k * 37 + d * 53) as f32 % 512.0,
                        (k * 11 + d * 97) as f32 % 512.0,
                    ]
                })
                .collect()
        })
        .collect();
    let views: Vec<Chunks> = sets.iter().map(|s| Chunks::new(s, 3, 5).unwrap()).collect();
    let mut pt = PairwiseTracker::new(grid, 0.9, 2).unwrap();
    let mut wt = WindowTracker::new(grid, 0.9, 3).unwrap();
    let mut est = Estimator::new(grid, 0.9).unwrap();
    for (d, &v) in views.iter().enumerate() {
        let p = pt.observe(v).unwrap().mean();
        let expected = est
            .pairwise(d.checked_sub(1).map(|i| views[i]), v, 2)
            .unwrap()
            .mean();
        assert_eq!(p, expected);
        let w = wt.observe(v).unwrap().mean();
        let lo = d.saturating_sub(3);
        assert_eq!(w, est.sliding_window(&views[lo..d], v, 3).unwrap().mean());
    }
    pt.reset();
    wt.reset();
    assert_eq!(pt.observe(views[0]).unwrap().mean(), None);
    assert_eq!(wt.observe(views[0]).unwrap().mean(), None);
}

#[test]
fn chunks_views_check_shapes() {
    let d = [[0.0f32; 2]; 6];
    assert!(Chunks::new(&d, 2, 3).is_ok());
    assert_eq!(
        Chunks::new(&d, 4, 2).unwrap_err(),
        Error::ChunkShape {
            len: 6,
            n: 4,
            ph: 2
        }
    );
    assert_eq!(Chunks::new(&d, 0, 0).unwrap_err(), Error::ZeroHorizon);
    assert!(Chunks::new(&[], 0, 5).unwrap().is_empty());
    let flat = [0.0f32, 1.0, 2.0, 3.0];
    let c = Chunks::from_flat(&flat, 1, 2).unwrap();
    assert_eq!(c.get(0, 1), [2.0, 3.0]);
    assert_eq!(
        Chunks::from_flat(&flat[..3], 1, 1).unwrap_err(),
        Error::OddFlatLength(3)
    );
    let bad = [[0.0, 0.0], [0.0, 0.0], [0.0, f32::NAN]];
    assert_eq!(
        Chunks::new(&bad, 1, 3).unwrap().first_non_finite(),
        Some((0, 2))
    );
}

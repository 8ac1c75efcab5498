"""Selection API: estimators, the stateful Selector, errors, and parity with `cargo xtask bid score`."""

import json
import math
import subprocess
import zlib

import numpy as np
import pytest

import tvbid


def test_tvd_matches_a_numpy_histogram():
    rng = np.random.default_rng(1)
    p, q = rng.uniform(0, 512, (200, 2)), rng.normal(256, 80, (150, 2))
    bins = 12

    def hist(x):
        # The crate's binning: floor((x - lo) / (hi - lo) * b) clamped to [0, b - 1], flat index ix * b + iy.
        i = np.clip(np.floor(x / 512 * bins), 0, bins - 1).astype(int)
        return np.bincount(i[:, 0] * bins + i[:, 1], minlength=bins * bins) / len(x)

    expected = 0.5 * np.abs(hist(p.astype(np.float32)) - hist(q.astype(np.float32))).sum()
    assert tvbid.tvd(p, q, bins) == pytest.approx(expected, abs=1e-12)
    assert tvbid.tvd(p, p, bins) == 0.0
    assert tvbid.tvd([[1.0, 1.0]], [[500.0, 500.0]], 2) == 1.0
    # Custom bounds: both points fall in one bin of a 1 x 1 grid.
    assert tvbid.tvd([[1.0, 1.0]], [[500.0, 500.0]], 1, ((0, 0), (10, 10))) == 0.0


def test_pairwise_and_sliding_window_estimators():
    # The tvd crate's doc example: PH = 3, AH = 1, bins = 4, gamma = 1 -> terms [0, 0.5], mean 0.25.
    prev = np.array([[[10, 10], [100, 100], [300, 300]], [[10, 10], [100, 100], [300, 300]]], dtype=np.float32)
    curr = np.array([[[100, 100], [300, 300], [500, 500]], [[100, 100], [500, 10], [500, 500]]], dtype=np.float32)
    mean, terms, weights = tvbid.pairwise_tvd(prev, curr, ah=1, bins=4, gamma=1.0, return_terms=True)
    assert mean == 0.25 and list(terms) == [0.0, 0.5] and list(weights) == [0.5, 0.5]
    assert tvbid.pairwise_tvd(None, curr, ah=1) is None
    assert tvbid.pairwise_tvd(prev, curr, ah=3) is None  # PH - AH = 0: nothing shared
    # Sliding window, CQ = 1: the previous set's step-1 prediction against the current step 0.
    assert tvbid.sliding_window_tvd([prev], curr, window=1, bins=4, gamma=1.0) == tvbid.pairwise_tvd(
        prev, curr, ah=1, bins=4, gamma=1.0, return_terms=True
    )[1][0]
    assert tvbid.sliding_window_tvd([], curr) is None
    assert tvbid.sigma(1.0, 0.5) == math.tanh(0.5)


def test_selector_keeps_prior_history_and_resets():
    sel = tvbid.Selector("tv-bid", s=1.0, bins=12, gamma=0.9, decay=0.9, ah=1)
    assert sel.params == tvbid.default_params() and sel.name == "tv-bid" and sel.ah == 1
    cands = np.full((2, 5, 2), 100.0, dtype=np.float32)
    weak = np.full((1, 5, 2), 300.0, dtype=np.float32)
    assert sel.sigma is None and sel.prior is None
    assert sel.select(cands, weak) == 0
    assert (sel.sigma, sel.tvd) == (1.0, None)  # first decision: contrast only
    np.testing.assert_array_equal(sel.prior, cands[0, 1:])  # chosen chunk shifted by AH
    sel.select(cands, weak)
    assert sel.tvd == 0.0 and sel.sigma == 0.0 and sel.backward is not None
    sel.reset()
    assert sel.sigma is None and sel.prior is None and sel.tvd is None
    sel.select(cands, weak)
    assert sel.tvd is None and sel.backward is None  # history and prior were forgotten


def test_explicit_prior_overrides_the_kept_one():
    sel = tvbid.Selector("coherence", ah=1)
    c = np.array([[[0, 0], [0, 0]], [[50, 0], [50, 0]]], dtype=np.float32)
    sel.select(c)
    assert sel.select(c, prior=[[49.0, 0.0]]) == 1
    assert sel.select(c, prior=[[1.0, 0.0]]) == 0


def test_inputs_convert_from_lists_and_float64():
    sel = tvbid.Selector("contrast")
    assert sel.select([[[0.0, 0.0]], [[1.0, 0.0]], [[10.0, 0.0]]], [[[10.0, 0.0]]]) == 0
    np.testing.assert_array_equal(sel.forward, np.array([-4.5, -4.0, 9.5], dtype=np.float32))


@pytest.mark.parametrize(
    "make, exc, text",
    [
        (lambda: tvbid.Selector("nope"), ValueError, "unknown selector"),
        (lambda: tvbid.Selector("tv-bid", bins=0), ValueError, "bins"),
        (lambda: tvbid.Selector("tv-bid", bins=-3), ValueError, "bins"),
        (lambda: tvbid.Selector("tv-bid", gamma=0.0), ValueError, "gamma"),
        (lambda: tvbid.Selector("tv-bid", decay=2.0), ValueError, "decay"),
        (lambda: tvbid.Selector("tv-bid", s=float("nan")), ValueError, "s (TVD sharpness)"),
        (lambda: tvbid.Selector("tv-bid", bounds=((0, 0), (0, 512))), ValueError, "bounds"),
        (lambda: tvbid.Selector("tv-bid", knn=0), ValueError, "knn"),
        (lambda: tvbid.Selector("tv-bid", distance="manhattan"), ValueError, "distance"),
        (lambda: tvbid.Selector("tv-bid", bogus=1), TypeError, "bogus"),
        (lambda: tvbid.Selector("tv-bid", bins="twelve"), TypeError, "bins"),
        (lambda: tvbid.Selector("sw-bid", ah=2), ValueError, "ah = 1"),
        (lambda: tvbid.Selector("bid", ah=0), ValueError, "ah"),
        (lambda: tvbid.Selector("tv-bid").select(np.zeros((3, 5))), ValueError, "strong: expected shape"),
        (lambda: tvbid.Selector("tv-bid").select(np.zeros((0, 5, 2))), ValueError, "candidate set is empty"),
        (lambda: tvbid.Selector("tv-bid").select(np.full((3, 5, 2), np.nan)), ValueError, "not finite"),
        (lambda: tvbid.Selector("tv-bid").select(np.zeros((3, 5, 2)), np.zeros((3, 4, 2))), ValueError, "PH"),
        (lambda: tvbid.Selector("tv-bid", ah=6).select(np.zeros((3, 5, 2))), ValueError, "ah"),
        (lambda: tvbid.Selector("tv-bid").select(np.zeros((3, 5, 2)), prior=np.zeros((2, 2))), ValueError, "prior"),
        (lambda: tvbid.Selector("bid-reference").select(np.zeros((4, 5, 2)), np.zeros((2, 5, 2))), ValueError, "weak"),
        (lambda: tvbid.Selector("tv-bid").select("abc"), ValueError, "strong"),
        (lambda: tvbid.tvd(np.zeros((3, 2)), np.zeros((3, 2)), 0), ValueError, "bins"),
        (lambda: tvbid.tvd(np.zeros((0, 2)), np.zeros((3, 2))), ValueError, "samples_p"),
        (lambda: tvbid.tvd(np.zeros((3, 3)), np.zeros((3, 2))), ValueError, "samples_p: expected shape"),
        (lambda: tvbid.tvd([[np.nan, 0.0]], [[0.0, 0.0]]), ValueError, "not finite"),
        (lambda: tvbid.pairwise_tvd(np.zeros((2, 4, 2)), np.zeros((2, 5, 2))), ValueError, "PH"),
        (lambda: tvbid.sliding_window_tvd([np.zeros((2, 5, 2))], np.zeros((2, 5, 2)), window=0), ValueError, "window"),
    ],
)
def test_bad_input_raises_with_the_rust_message(make, exc, text):
    with pytest.raises(exc, match=None) as info:
        make()
    assert text in str(info.value)


def test_error_leaves_the_selector_state_untouched():
    sel = tvbid.Selector("tv-bid")
    c = np.random.default_rng(0).uniform(0, 512, (4, 5, 2))
    sel.select(c)
    before = (sel.sigma, sel.tvd, sel.prior.copy())
    with pytest.raises(ValueError):
        sel.select(np.full((4, 5, 2), np.inf))
    assert (sel.sigma, sel.tvd) == before[:2]
    np.testing.assert_array_equal(sel.prior, before[2])


def _episode(rng, decisions, n, ph, spread):
    """Candidate and weak sets that drift smoothly (so TVDs and choices vary), float32."""
    base = rng.uniform(100, 400, 2)
    out = []
    for _ in range(decisions):
        base = base + rng.normal(0, 10, 2)
        steps = base + np.cumsum(rng.normal(0, 6, (ph, 2)), axis=0)
        strong = steps[None] + rng.normal(0, spread, (n, ph, 2))
        weak = steps[None] + rng.normal(0, 3 * spread, (n, ph, 2))
        out.append((strong.astype(np.float32), weak.astype(np.float32)))
    return out


PARAMS = [{}, {"s": 3.0, "bins": 6, "gamma": 0.7, "decay": 1.0}, {"normalize_weights": True, "knn": "half", "distance": "cosine"}]


@pytest.mark.parametrize("name", tvbid.SELECTORS)
@pytest.mark.parametrize("params", range(len(PARAMS)))
def test_choices_match_the_cli(xtask, name, params):
    kw = PARAMS[params]
    rng = np.random.default_rng(zlib.crc32(f"{name}-{params}".encode()))
    for ah in (1,) if name in ("sw-bid", "temporal-ensemble") else (1, 3):
        sel = tvbid.Selector(name, ah=ah, **kw)
        history, prior = [], None
        for strong, weak in _episode(rng, decisions=6, n=8, ph=5, spread=12.0):
            chosen = sel.select(strong, weak)
            req = {
                "selector": name,
                "candidates": strong.tolist(),
                "weak": weak.tolist(),
                "prior": None if prior is None else prior.tolist(),
                "previous_samples": [h.tolist() for h in history],
                "ah": ah,
                "params": kw,
            }
            res = subprocess.run([xtask, "bid", "score"], input=json.dumps(req), capture_output=True, text=True, check=True)
            resp = json.loads(res.stdout)
            assert chosen == resp["chosen"], (name, ah, len(history))
            assert sel.sigma == resp["sigma"] and sel.tvd == resp["tvd"]
            as32 = lambda v: np.array([np.inf if x is None else x for x in v], dtype=np.float32)  # noqa: E731
            np.testing.assert_array_equal(sel.forward, as32(resp["forward"]))
            np.testing.assert_array_equal(sel.combined, as32(resp["combined"]))
            if resp["backward"] is None:
                assert sel.backward is None
            else:
                np.testing.assert_array_equal(sel.backward, as32(resp["backward"]))
            history.append(strong)
            prior = strong[chosen, ah:]


@pytest.mark.parametrize("name", tvbid.SELECTORS)
def test_random_shapes_raise_python_errors_never_panic(name):
    """Small random shapes, horizons and values (huge coordinates included): a result or ValueError/TypeError.

    A Rust panic would surface as pyo3's PanicException, a BaseException that this test does not catch.
    """
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    results = errors = 0
    for _ in range(100):
        ah, n, m, ph = (int(x) for x in rng.integers(0, 4, 4))
        kw = {"knn": int(rng.integers(1, 5))} if rng.random() < 0.3 else {}
        try:
            sel = tvbid.Selector(name, ah=ah, **kw)
            for _ in range(3):
                strong = rng.uniform(-1e3, 1e3, (n, ph, 2))
                if rng.random() < 0.05:
                    strong[...] = 1e38
                weak = rng.uniform(0, 512, (m, ph + int(rng.random() < 0.1), 2))
                assert 0 <= sel.select(strong, weak if rng.random() < 0.8 else None) < n
                results += 1
        except (ValueError, TypeError):
            errors += 1
    assert results > 0 and errors > 0

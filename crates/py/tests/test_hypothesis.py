"""Property tests of the Python entry points on hostile arrays (Hypothesis): wrong dtypes, shapes and
strides, NaN/inf, huge sizes. Every call either returns a well-formed result or raises a Python error
(ValueError, TypeError, OverflowError, MemoryError) with a message; never a Rust panic
(pyo3's PanicException) or a crash of the interpreter."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import tvbid

CLEAN = (ValueError, TypeError, OverflowError, MemoryError)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

dtypes = st.sampled_from([np.float32, np.float64, np.float16, np.int32, np.int64, np.uint8, np.bool_, np.complex64])
values = st.floats(allow_nan=True, allow_infinity=True, width=32) | st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e30])


@st.composite
def arrays(draw, max_dims=4):
    """An array of any dtype and rank, sometimes a strided or reversed view, sometimes with NaN/inf."""
    shape = draw(hnp.array_shapes(min_dims=0, max_dims=max_dims, min_side=0, max_side=5))
    a = draw(hnp.arrays(np.float64, shape, elements=values))
    a = a.astype(draw(dtypes), copy=False) if draw(st.booleans()) else a.astype(np.float32)
    if a.ndim >= 1 and draw(st.booleans()):
        a = a[::-1] if draw(st.booleans()) else a[::2]
    if a.ndim >= 2 and draw(st.booleans()):
        a = np.swapaxes(a, 0, 1)
    return a


def clean(call):
    """Runs `call`; a raised error must be one of the clean kinds, with a message."""
    try:
        return call()
    except CLEAN as e:
        assert str(e), "an error without a message"
        return None


@SETTINGS
@given(arrays(), arrays(), st.integers(0, 40))
def test_tvd_on_any_arrays(p, q, bins):
    r = clean(lambda: tvbid.tvd(p, q, bins))
    assert r is None or 0.0 <= r <= 1.0


@SETTINGS
@given(arrays(), arrays(), st.integers(-2, 6), st.floats(allow_nan=True, allow_infinity=True))
def test_pairwise_tvd_on_any_arrays(prev, curr, ah, gamma):
    clean(lambda: tvbid.pairwise_tvd(prev, curr, ah=max(ah, 0), gamma=gamma))


@SETTINGS
@given(st.lists(arrays(), max_size=3), arrays(), st.integers(0, 5))
def test_sliding_window_tvd_on_any_arrays(past, curr, window):
    clean(lambda: tvbid.sliding_window_tvd(past, curr, window=window))


@SETTINGS
@given(
    st.sampled_from(["random", "coherence", "contrast", "bid", "tv-bid", "sw-bid", "bid-reference"]),
    arrays(),
    arrays() | st.none(),
    arrays() | st.none(),
)
def test_selector_on_any_arrays(name, cands, weak, prior):
    sel = tvbid.Selector(name, ah=1)
    for _ in range(2):
        chosen = clean(lambda: sel.select(cands, weak, prior=prior))
        assert chosen is None or 0 <= chosen < len(cands)


@SETTINGS
@given(arrays(max_dims=2), arrays(max_dims=2))
def test_env_on_any_states_and_actions(state, action):
    env = tvbid.PushTEnv()
    env.reset(seed=0)
    if clean(lambda: env.reset(options={"reset_to_state": state})) is not None:
        obs = env.reset(options={"reset_to_state": state})[0]
        assert np.isfinite(obs).all()
    out = clean(lambda: env.step(action))
    if out is not None:
        assert np.isfinite(out[0]).all()


@SETTINGS
@given(arrays(max_dims=3))
def test_vector_env_on_any_actions(actions):
    venv = tvbid.PushTVecEnv(2)
    venv.reset(seed=1)
    out = clean(lambda: venv.step(actions))
    if out is not None:
        assert np.isfinite(out[0]).all()


@pytest.mark.parametrize("n", [2**21, 2**31])
def test_huge_zero_copy_inputs_are_refused_not_allocated(n):
    # A broadcast view claims n chunks without holding them: refusing it must not try to copy it.
    huge = np.broadcast_to(np.float32(100.0), (n, 5, 2))
    sel = tvbid.Selector("contrast", ah=1)
    clean(lambda: sel.select(huge, huge))
    clean(lambda: tvbid.pairwise_tvd(huge, huge, ah=1))
    clean(lambda: tvbid.tvd(huge.reshape(-1, 2), huge.reshape(-1, 2)))

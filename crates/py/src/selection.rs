//! TVD estimators (crate `tvd`, paper §3) and the stateful `Selector` (crate `bid`, paper §2.3, §3).
//!
//! `Selector.select(strong[N, PH, 2], weak[M, PH, 2])` runs one decision of a `bid` selector: it keeps the
//! candidate sets the TVD estimators need (the selector's own history) and the prior, the chosen chunk
//! shifted by AH, so a Python loop passes only the new samples. An explicit `prior=` overrides the kept
//! one (e.g. a noise-perturbed plan, as the evaluation does).

use crate::arrays::{Input, as_points, check_shape};
use crate::errors::value_error;
use crate::params;
use bid::{Decision, Losses, SelectorKind};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Mutex;
use tvd::{Chunks, Estimate, Estimator, Grid, Histogram, History};

/// Registers the functions and classes of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tvd_py, m)?)?;
    m.add_function(wrap_pyfunction!(pairwise_tvd, m)?)?;
    m.add_function(wrap_pyfunction!(sliding_window_tvd, m)?)?;
    m.add_function(wrap_pyfunction!(sigma, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_class::<Selector>()?;
    m.add("SELECTORS", SelectorKind::NAMES.to_vec())?;
    m.add("PARAM_NAMES", params::NAMES.to_vec())?;
    Ok(())
}

/// A `[N, PH, 2]` sample set read as `f32`.
struct Set<'py> {
    input: Input<'py, f32>,
    n: usize,
    ph: usize,
}

impl<'py> Set<'py> {
    fn new(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Self> {
        let input = Input::<f32>::new(name, obj)?;
        check_shape(name, &input.shape, &[None, None, Some(2)], "[N, PH, 2]")?;
        let (n, ph) = (input.shape[0], input.shape[1]);
        if ph == 0 {
            return Err(PyValueError::new_err(format!(
                "{name}: chunks have no steps (PH must be >= 1)"
            )));
        }
        Ok(Self { input, n, ph })
    }
}

fn grid(bins: usize, bounds: &Bound<'_, PyAny>) -> PyResult<Grid> {
    let b = params::bounds(bounds)?;
    Grid::new(bins, b[0], b[1]).map_err(value_error)
}

fn points<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Input<'py, f32>> {
    let input = Input::<f32>::new(name, obj)?;
    check_shape(name, &input.shape, &[None, Some(2)], "[n, 2]")?;
    if input.shape[0] == 0 {
        return Err(value_error(tvd::Error::EmptySamples(
            if name == "samples_p" {
                "samples_p"
            } else {
                "samples_q"
            },
        )));
    }
    Ok(input)
}

/// `TVD(P, Q) = ½ Σ |P_i − Q_i|` between the histograms of two point sets `[n, 2]` on a `bins × bins`
/// grid over `bounds` (paper §3). Out-of-bounds points fall into the edge bins; NaN is an error.
#[pyfunction(name = "tvd")]
#[pyo3(signature = (samples_p, samples_q, bins = 12, bounds = None))]
fn tvd_py(
    samples_p: &Bound<'_, PyAny>,
    samples_q: &Bound<'_, PyAny>,
    bins: usize,
    bounds: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let g = match bounds {
        Some(b) => grid(bins, b)?,
        None => Grid::pusht(bins).map_err(value_error)?,
    };
    let (p, q) = (
        points("samples_p", samples_p)?,
        points("samples_q", samples_q)?,
    );
    let hp = Histogram::from_points(g, as_points(&p.flat())).map_err(value_error)?;
    let hq = Histogram::from_points(g, as_points(&q.flat())).map_err(value_error)?;
    Ok(hp.tvd(&hq))
}

fn estimator(bins: usize, bounds: Option<&Bound<'_, PyAny>>, gamma: f64) -> PyResult<Estimator> {
    let g = match bounds {
        Some(b) => grid(bins, b)?,
        None => Grid::pusht(bins).map_err(value_error)?,
    };
    Estimator::new(g, gamma).map_err(value_error)
}

/// `mean` or `(mean, terms, weights)`; `mean` is `None` when there is no overlap.
fn estimate_out<'py>(py: Python<'py>, e: Estimate<'_>, full: bool) -> PyResult<Bound<'py, PyAny>> {
    let (mean, terms, weights) = match e {
        Estimate::Overlap(o) => (Some(o.mean), o.terms.to_vec(), o.weights.to_vec()),
        Estimate::NoOverlap(_) => (None, vec![], vec![]),
    };
    if !full {
        return Ok(mean.into_pyobject(py)?.into_any());
    }
    let t = (
        mean,
        PyArray1::from_vec(py, terms),
        PyArray1::from_vec(py, weights),
    );
    Ok(t.into_pyobject(py)?.into_any())
}

/// Pairwise TVD (TV-BID, paper §3) between the previous decision's samples `prev[N, PH, 2]` (drawn at t)
/// and the current `curr[N', PH, 2]` (drawn at t + ah), over their PH − AH shared steps with weights
/// `γ^x / Σ γ^j`. `prev=None` or `ah = PH`: no overlap, `None`.
#[pyfunction]
#[pyo3(signature = (prev, curr, ah = 1, bins = 12, bounds = None, gamma = 0.9, return_terms = false))]
fn pairwise_tvd<'py>(
    py: Python<'py>,
    prev: Option<&Bound<'py, PyAny>>,
    curr: &Bound<'py, PyAny>,
    ah: usize,
    bins: usize,
    bounds: Option<&Bound<'py, PyAny>>,
    gamma: f64,
    return_terms: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut est = estimator(bins, bounds, gamma)?;
    let c = Set::new("curr", curr)?;
    let p = prev.map(|p| Set::new("prev", p)).transpose()?;
    let cf = c.input.flat();
    let cv = Chunks::new(as_points(&cf), c.n, c.ph).map_err(value_error)?;
    let pf = p.as_ref().map(|p| p.input.flat());
    let pv = match (&p, &pf) {
        (Some(p), Some(f)) => Some(Chunks::new(as_points(f), p.n, p.ph).map_err(value_error)?),
        _ => None,
    };
    let e = est.pairwise(pv, cv, ah).map_err(value_error)?;
    estimate_out(py, e, return_terms)
}

/// Sliding-window TVD (SW-BID, paper §3, AH = 1) of `curr[N, PH, 2]` against the last `window` (CQ)
/// sets of `past` (a sequence of `[N', PH, 2]`, oldest first), the set k decisions ago read at step k.
#[pyfunction]
#[pyo3(signature = (past, curr, window = 4, bins = 12, bounds = None, gamma = 0.9, return_terms = false))]
fn sliding_window_tvd<'py>(
    py: Python<'py>,
    past: &Bound<'py, PyAny>,
    curr: &Bound<'py, PyAny>,
    window: usize,
    bins: usize,
    bounds: Option<&Bound<'py, PyAny>>,
    gamma: f64,
    return_terms: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut est = estimator(bins, bounds, gamma)?;
    let c = Set::new("curr", curr)?;
    let cf = c.input.flat();
    let cv = Chunks::new(as_points(&cf), c.n, c.ph).map_err(value_error)?;
    let list = PyList::new(py, past.try_iter()?.collect::<PyResult<Vec<_>>>()?)?;
    let mut history = History::new(window.max(1));
    for (k, item) in list.iter().enumerate() {
        let s = Set::new(&format!("past[{k}]"), &item)?;
        let f = s.input.flat();
        history.push(Chunks::new(as_points(&f), s.n, s.ph).map_err(value_error)?);
    }
    let e = est
        .sliding_window(&history, cv, window)
        .map_err(value_error)?;
    estimate_out(py, e, return_terms)
}

/// The mixing coefficient `σ = tanh(s · tvd)` (paper §3, "Loss Mixing").
#[pyfunction]
fn sigma(s: f64, tvd: f64) -> f64 {
    tvd::sigma(s, tvd)
}

/// The `bid` crate's default selector parameters, as a dict.
#[pyfunction]
fn default_params(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    params::to_dict(py, &bid::ValidParams::default())
}

/// A stateful per-episode chunk selector: `Selector(name, ah=1, **params)` with `name` one of
/// `tvbid.SELECTORS` and `params` the `bid` crate's parameter names (`s`, `bins`, `gamma`, `decay`,
/// `bounds`, `window`, `sigma`, `distance`, `normalize_weights`, `knn`) and defaults.
#[pyclass(module = "tvbid._core")]
pub struct Selector {
    /// Only used through `&mut self` (`get_mut`, no locking); the mutex makes the class `Sync`.
    inner: Mutex<Box<dyn bid::Selector>>,
    kind: SelectorKind,
    last: Option<Decision>,
    params: bid::ValidParams,
    ah: usize,
    losses: Losses,
    prior: Vec<[f32; 2]>,
    has_prior: bool,
}

#[pymethods]
impl Selector {
    #[new]
    #[pyo3(signature = (name, ah = 1, **kwargs))]
    fn new(name: &str, ah: i64, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let kind = SelectorKind::from_name(name).map_err(value_error)?;
        let params = params::from_kwargs(kwargs)?;
        if ah < 1 {
            return Err(value_error(bid::Error::InvalidAh { ah, ph: 0 }));
        }
        let ah = ah as usize;
        let inner = kind.build(&params, ah).map_err(value_error)?;
        Ok(Self {
            inner: Mutex::new(inner),
            kind,
            last: None,
            params,
            ah,
            losses: Losses::new(),
            prior: Vec::new(),
            has_prior: false,
        })
    }

    /// Picks one of the `strong[N, PH, 2]` candidates given the weak samples `weak[M, PH, 2]` (default
    /// none) and returns its index. The prior is the last chosen chunk shifted by AH unless `prior`
    /// (`[PH − AH, 2]`) is given. On error nothing is recorded.
    #[pyo3(signature = (strong, weak = None, prior = None))]
    fn select(
        &mut self,
        strong: &Bound<'_, PyAny>,
        weak: Option<&Bound<'_, PyAny>>,
        prior: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<usize> {
        let s = Set::new("strong", strong)?;
        if s.n == 0 {
            return Err(value_error(bid::Error::NoCandidates));
        }
        let sf = s.input.flat();
        let cands = Chunks::new(as_points(&sf), s.n, s.ph).map_err(value_error)?;
        let w = weak.map(|w| Set::new("weak", w)).transpose()?;
        let wf = w.as_ref().map(|w| w.input.flat());
        let weak = match (&w, &wf) {
            (Some(w), Some(f)) => Chunks::new(as_points(f), w.n, w.ph).map_err(value_error)?,
            _ => Chunks::new(&[], 0, s.ph).map_err(value_error)?,
        };
        let given = prior
            .map(|p| -> PyResult<Vec<[f32; 2]>> {
                let i = Input::<f32>::new("prior", p)?;
                check_shape("prior", &i.shape, &[None, Some(2)], "[PH - AH, 2]")?;
                Ok(as_points(&i.flat()).to_vec())
            })
            .transpose()?;
        let prior = match &given {
            Some(p) => Some(&p[..]),
            None if self.has_prior => Some(&self.prior[..]),
            None => None,
        };
        let d = self
            .inner
            .get_mut()
            .unwrap_or_else(|e| e.into_inner())
            .decide(&bid::Input::new(cands, weak, prior), &mut self.losses)
            .map_err(value_error)?;
        self.prior.clear();
        if self.ah <= s.ph {
            self.prior
                .extend_from_slice(&cands.chunk(d.chosen)[self.ah..]);
        }
        self.has_prior = true;
        self.last = Some(d);
        Ok(d.chosen)
    }

    /// Forgets the prior, the recorded sample sets and the last decision (call between episodes).
    fn reset(&mut self) {
        self.inner
            .get_mut()
            .unwrap_or_else(|e| e.into_inner())
            .reset();
        self.last = None;
        self.prior.clear();
        self.has_prior = false;
    }

    /// The selector's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The action horizon AH.
    #[getter]
    fn ah(&self) -> usize {
        self.ah
    }

    /// The checked parameters (a dict of the `bid` crate's names).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params::to_dict(py, &self.params)
    }

    /// σ of the last decision (`None` before any since the last reset).
    #[getter]
    fn sigma(&self) -> Option<f64> {
        self.last.map(|d| d.sigma)
    }

    /// TVD̄ of the last decision (`None` before any, or without an estimate).
    #[getter]
    fn tvd(&self) -> Option<f64> {
        self.last.and_then(|d| d.tvd)
    }

    /// Index chosen by the last decision.
    #[getter]
    fn chosen(&self) -> Option<usize> {
        self.last.map(|d| d.chosen)
    }

    /// The prior the next decision will use (`[PH − AH, 2]`), `None` at the start of an episode.
    #[getter]
    fn prior<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f32>>>> {
        if !self.has_prior {
            return Ok(None);
        }
        let flat: Vec<f32> = self.prior.iter().flatten().copied().collect();
        Ok(Some(
            PyArray1::from_vec(py, flat).reshape([self.prior.len(), 2])?,
        ))
    }

    /// L_B per candidate of the last decision (`None` without prior).
    #[getter]
    fn backward<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.last?;
        self.losses.backward().map(|b| PyArray1::from_slice(py, b))
    }

    /// L_F per candidate of the last decision (`bid-reference`: its score, `inf` if filtered out).
    #[getter]
    fn forward<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.last?;
        Some(PyArray1::from_slice(py, self.losses.forward()))
    }

    /// The score the last choice minimised, per candidate.
    #[getter]
    fn combined<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.last?;
        Some(PyArray1::from_slice(py, self.losses.combined()))
    }

    fn __repr__(&self) -> String {
        format!("Selector({:?}, ah={})", self.kind.name(), self.ah)
    }
}

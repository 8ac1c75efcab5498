//! `VecPushTCore`: n Push-T environments stepped (and, for pixel observations, rendered) in one
//! call with the GIL released, the core of `tvbid.PushTVecEnv`.
//!
//! Optionally on a thread pool: environments are independent and a frame depends only on its
//! environment's state, so results do not depend on the thread count. Each pool thread renders
//! with its own `Renderer` (buffers reused across steps). Implements gymnasium's next-step
//! autoreset: an environment flagged in `reset_mask` is reset to its row of `reset_states` instead
//! of stepped.

use std::sync::{Mutex, PoisonError};

use crate::arrays::{Input, check_shape};
use crate::env::{new_env, obs_renderer, order};
use crate::errors::value_error;
use crate::obs::{self, Batch, ObsType};
use numpy::{PyArray1, PyArrayMethods};
use pusht_sim::render::Renderer;
use pusht_sim::{Obs, PushTEnv, coverage};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

/// What one environment reports after a vector step.
#[derive(Clone, Copy)]
struct Out {
    obs: Obs,
    reward: f64,
    coverage: f64,
    terminated: bool,
    truncated: bool,
}

/// n Push-T environments stepped in one call (the core of `tvbid.PushTVecEnv`).
#[pyclass(module = "tvbid._core")]
pub struct VecPushTCore {
    envs: Vec<PushTEnv>,
    kind: ObsType,
    pool: Option<rayon::ThreadPool>,
    outs: Vec<Out>,
    /// One observation renderer per pool thread (one without a pool); empty without pixels.
    renderers: Vec<Mutex<Renderer>>,
    /// The renderer of the last `render()` size.
    frames: Option<Renderer>,
}

impl VecPushTCore {
    /// Bytes of one pixel observation (0 without pixels) and its `(height, width)`.
    fn frame(&self) -> (usize, (usize, usize)) {
        match self.renderers.first() {
            Some(r) => {
                let r = r.lock().unwrap_or_else(PoisonError::into_inner);
                (r.frame_len(), (r.height() as usize, r.width() as usize))
            }
            None => (0, (0, 0)),
        }
    }
}

/// Renders `env`'s observation into `px` with the calling pool thread's renderer.
fn draw(renderers: &[Mutex<Renderer>], env: &PushTEnv, px: &mut [u8]) {
    let k = rayon::current_thread_index().unwrap_or(0) % renderers.len();
    let mut r = renderers[k].lock().unwrap_or_else(PoisonError::into_inner);
    obs::render_or_white(&mut r, &obs::scene(env), px);
}

#[pymethods]
impl VecPushTCore {
    /// `num_envs` environments; `threads > 1` steps them on a pool of that many threads; pixel
    /// observations are `observation_width × observation_height`.
    #[new]
    #[pyo3(signature = (num_envs, obs_type = "state", max_episode_steps = 300, threads = 1, observation_width = 96, observation_height = 96))]
    fn new(
        num_envs: usize,
        obs_type: &str,
        max_episode_steps: u32,
        threads: usize,
        observation_width: u32,
        observation_height: u32,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be >= 1, got 0"));
        }
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be >= 1, got 0"));
        }
        let kind = ObsType::parse(obs_type)?;
        let renderer = obs_renderer(kind, observation_width, observation_height)?;
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(value_error)?,
            )
        } else {
            None
        };
        let env = new_env(max_episode_steps)?;
        Ok(Self {
            envs: vec![env; num_envs],
            kind,
            pool,
            outs: Vec::with_capacity(num_envs),
            renderers: renderer
                .map(|r| (0..threads).map(|_| Mutex::new(r.clone())).collect())
                .unwrap_or_default(),
            frames: None,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Resets every environment to its row of `states[n, 5]` (gym-pusht's order when `legacy`);
    /// returns the batched observation.
    #[pyo3(signature = (states, legacy = true))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        legacy: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.envs.len();
        let s = Input::<f64>::new("states", states)?;
        check_shape(
            "states",
            &s.shape,
            &[Some(n), Some(5)],
            &format!("[{n}, 5]"),
        )?;
        let flat = s.flat();
        check_all_finite("states", &flat, 5)?;
        let (fsz, hw) = self.frame();
        let mut b = Batch {
            f64s: Vec::with_capacity(18 * n),
            f32s: Vec::with_capacity(20 * n),
            pixels: vec![0; n * fsz],
        };
        for (env, row) in self.envs.iter_mut().zip(flat.chunks_exact(5)) {
            let st = [row[0], row[1], row[2], row[3], row[4]];
            let o = env.reset_to_state(st, order(legacy)).map_err(value_error)?;
            self.kind.write(&o, &mut b.f64s, &mut b.f32s);
        }
        if fsz > 0 {
            let (envs, renderers) = (&self.envs, &self.renderers);
            let pixels = &mut b.pixels;
            py.detach(|| {
                for (env, px) in envs.iter().zip(pixels.chunks_exact_mut(fsz)) {
                    draw(renderers, env, px);
                }
            });
        }
        obs::to_numpy(py, self.kind, n, hw, b)
    }

    /// Steps environment i with `actions[i]`, or, where `reset_mask[i]`, resets it to `reset_states[i]`
    /// (reward 0, not terminated, not truncated). Returns `(obs, reward[n], terminated[n], truncated[n],
    /// coverage[n])`.
    #[pyo3(signature = (actions, reset_mask = None, reset_states = None, legacy = true))]
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        reset_mask: Option<&Bound<'py, PyAny>>,
        reset_states: Option<&Bound<'py, PyAny>>,
        legacy: bool,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let n = self.envs.len();
        let a = Input::<f64>::new("actions", actions)?;
        check_shape(
            "actions",
            &a.shape,
            &[Some(n), Some(2)],
            &format!("[{n}, 2]"),
        )?;
        let acts = a.flat();
        check_all_finite("actions", &acts, 2)?;
        let mask: Option<Vec<bool>> = match reset_mask {
            Some(m) => {
                let m: Vec<bool> = m.extract().or_else(|_| {
                    let arr = Input::<bool>::new("reset_mask", m)?;
                    Ok::<_, PyErr>(arr.flat().into_owned())
                })?;
                if m.len() != n {
                    return Err(PyValueError::new_err(format!(
                        "reset_mask: expected {n} entries, got {}",
                        m.len()
                    )));
                }
                Some(m)
            }
            None => None,
        };
        let any_reset = mask.as_ref().is_some_and(|m| m.iter().any(|&x| x));
        let rs_input = match (any_reset, reset_states) {
            (true, Some(s)) => Some(Input::<f64>::new("reset_states", s)?),
            (true, None) => {
                return Err(PyValueError::new_err(
                    "reset_states: required when reset_mask has a True entry",
                ));
            }
            _ => None,
        };
        let rs = match &rs_input {
            Some(i) => {
                check_shape(
                    "reset_states",
                    &i.shape,
                    &[Some(n), Some(5)],
                    &format!("[{n}, 5]"),
                )?;
                let f = i.flat().into_owned();
                check_all_finite("reset_states", &f, 5)?;
                f
            }
            None => Vec::new(),
        };
        let order = order(legacy);
        let (fsz, hw) = self.frame();
        let mut pixels = vec![0u8; n * fsz];
        let envs = &mut self.envs;
        let outs = &mut self.outs;
        let pool = &self.pool;
        let renderers = &self.renderers;
        let mask = mask.as_deref();
        py.detach(|| {
            let one = |(i, env): (usize, &mut PushTEnv)| -> Out {
                if mask.is_some_and(|m| m[i]) {
                    let s = &rs[5 * i..5 * i + 5];
                    let o = env
                        .reset_to_state([s[0], s[1], s[2], s[3], s[4]], order)
                        .expect("checked finite");
                    Out {
                        obs: o,
                        reward: 0.0,
                        coverage: coverage(&o.block()),
                        terminated: false,
                        truncated: false,
                    }
                } else {
                    let r = env
                        .step([acts[2 * i], acts[2 * i + 1]])
                        .expect("checked finite");
                    Out {
                        obs: r.obs,
                        reward: r.reward,
                        coverage: r.coverage,
                        terminated: r.terminated,
                        truncated: r.truncated,
                    }
                }
            };
            // Step, then render the same environment while its state is in cache.
            let one_drawn = |(i, (env, px)): (usize, (&mut PushTEnv, &mut [u8]))| -> Out {
                let o = one((i, env));
                draw(renderers, env, px);
                o
            };
            outs.clear();
            match (pool, fsz) {
                (Some(p), 0) => p.install(|| {
                    envs.par_iter_mut()
                        .enumerate()
                        .map(one)
                        .collect_into_vec(outs)
                }),
                (Some(p), _) => p.install(|| {
                    envs.par_iter_mut()
                        .zip(pixels.par_chunks_mut(fsz))
                        .enumerate()
                        .map(one_drawn)
                        .collect_into_vec(outs)
                }),
                (None, 0) => outs.extend(envs.iter_mut().enumerate().map(one)),
                (None, _) => outs.extend(
                    envs.iter_mut()
                        .zip(pixels.chunks_mut(fsz))
                        .enumerate()
                        .map(one_drawn),
                ),
            }
        });
        let mut b = Batch {
            f64s: Vec::with_capacity(18 * n),
            f32s: Vec::with_capacity(20 * n),
            pixels,
        };
        let (mut rew, mut term, mut trunc, mut cov) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for o in &self.outs {
            self.kind.write(&o.obs, &mut b.f64s, &mut b.f32s);
            rew.push(o.reward);
            term.push(o.terminated);
            trunc.push(o.truncated);
            cov.push(o.coverage);
        }
        Ok((
            obs::to_numpy(py, self.kind, n, hw, b)?,
            PyArray1::from_vec(py, rew),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
            PyArray1::from_vec(py, cov),
        ))
    }

    /// The state vectors `[n, 5]` (`[agent_x, agent_y, block_x, block_y, angle mod 2π]`).
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = self.envs.iter().flat_map(|e| e.state()).collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([self.envs.len(), 5])?
            .into_any())
    }

    /// An RGB frame of environment `index` (see `PushTCore.render`).
    #[pyo3(signature = (index, width = 680, height = None))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        index: usize,
        width: u32,
        height: Option<u32>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let env = self.envs.get(index).ok_or_else(|| {
            PyValueError::new_err(format!(
                "index must be < num_envs = {}, got {index}",
                self.envs.len()
            ))
        })?;
        obs::render_frame(py, &mut self.frames, env, (width, height.unwrap_or(width)))
    }
}

/// Names the first non-finite number of `flat` as `name[row][col]`.
fn check_all_finite(name: &str, flat: &[f64], cols: usize) -> PyResult<()> {
    match flat.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(PyValueError::new_err(format!(
            "{name}[{}][{}] must be finite, got {}",
            k / cols,
            k % cols,
            flat[k]
        ))),
        None => Ok(()),
    }
}

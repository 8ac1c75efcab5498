//! `PushTCore` and `VecPushTCore`: `pusht-sim`'s Push-T behind the gymnasium wrappers of `tvbid`.
//!
//! Observations are gym-pusht's (`state`: `[agent_x, agent_y, block_x, block_y, angle mod 2π]` in `f64`;
//! `environment_state_agent_pos`: the 8 T vertices (16, `f64`) and the agent (2, `f64`)) and
//! diffusion_policy's 20-d `keypoints` observation (9 block keypoints + agent, `f32`, like the datasets).
//! The vector core steps n environments in one call, releasing the GIL, optionally on a thread pool
//! (environments are independent, so results do not depend on the thread count), and implements
//! gymnasium's next-step autoreset: an environment flagged in `reset_mask` is reset to its row of
//! `reset_states` instead of stepped.

use crate::arrays::{Input, check_shape};
use crate::errors::value_error;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pusht_sim::render::{Scene, render_observation};
use pusht_sim::{EnvParams, Obs, PushTEnv, ResetOrder, coverage};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

/// Registers the classes of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PushTCore>()?;
    m.add_class::<VecPushTCore>()?;
    m.add_function(wrap_pyfunction!(legacy_reset_state, m)?)?;
    m.add("OBS_TYPES", ObsType::NAMES.to_vec())?;
    Ok(())
}

/// The observation types that need no pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ObsType {
    State,
    EnvStateAgentPos,
    Keypoints,
}

impl ObsType {
    const NAMES: [&'static str; 3] = ["state", "environment_state_agent_pos", "keypoints"];

    fn parse(name: &str) -> PyResult<Self> {
        match name {
            "state" => Ok(Self::State),
            "environment_state_agent_pos" => Ok(Self::EnvStateAgentPos),
            "keypoints" => Ok(Self::Keypoints),
            _ => Err(PyValueError::new_err(format!(
                "unknown obs_type {name:?}; valid: {} (pixel observations are not provided)",
                Self::NAMES.join(", ")
            ))),
        }
    }

    /// Writes the observation of `o` into `f64` rows (`state`, or vertices then agent) or `f32` rows.
    fn write(self, o: &Obs, f64s: &mut Vec<f64>, f32s: &mut Vec<f32>) {
        match self {
            ObsType::State => f64s.extend_from_slice(&o.state),
            ObsType::EnvStateAgentPos => {
                f64s.extend(pusht_sim::vertices(&o.block()).iter().flatten());
                f64s.extend_from_slice(&o.agent());
            }
            ObsType::Keypoints => f32s.extend_from_slice(&o.keypoint_obs()),
        }
    }
}

/// Batched observations as numpy arrays: `[n, 5]` f64, `([n, 16], [n, 2])` f64, or `[n, 20]` f32.
fn obs_out<'py>(
    py: Python<'py>,
    kind: ObsType,
    n: usize,
    f64s: Vec<f64>,
    f32s: Vec<f32>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match kind {
        ObsType::State => PyArray1::from_vec(py, f64s).reshape([n, 5])?.into_any(),
        ObsType::Keypoints => PyArray1::from_vec(py, f32s).reshape([n, 20])?.into_any(),
        ObsType::EnvStateAgentPos => {
            let mut env_state = Vec::with_capacity(16 * n);
            let mut agent = Vec::with_capacity(2 * n);
            for row in f64s.chunks_exact(18) {
                env_state.extend_from_slice(&row[..16]);
                agent.extend_from_slice(&row[16..]);
            }
            (
                PyArray1::from_vec(py, env_state).reshape([n, 16])?,
                PyArray1::from_vec(py, agent).reshape([n, 2])?,
            )
                .into_pyobject(py)?
                .into_any()
        }
    })
}

fn order(legacy: bool) -> ResetOrder {
    if legacy {
        ResetOrder::Legacy
    } else {
        ResetOrder::Exact
    }
}

fn new_env(max_episode_steps: u32) -> PyResult<PushTEnv> {
    PushTEnv::new(EnvParams {
        max_episode_steps,
        ..EnvParams::default()
    })
    .map_err(value_error)
}

fn finite2(name: &str, v: [f64; 2]) -> PyResult<[f64; 2]> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be finite, got [{}, {}]",
            v[0], v[1]
        )))
    }
}

/// diffusion_policy's legacy reset draw for `seed` (numpy `RandomState(seed)`): `[randint(50, 450) × 2,
/// randint(100, 400) × 2, randn()·2π − π]`.
#[pyfunction]
fn legacy_reset_state(seed: u32) -> [f64; 5] {
    pusht_sim::legacy_reset_state(seed)
}

/// One Push-T environment (the core of `tvbid.PushTEnv`).
#[pyclass(module = "tvbid._core")]
pub struct PushTCore {
    env: PushTEnv,
    kind: ObsType,
    n_contacts: u32,
}

#[pymethods]
impl PushTCore {
    /// `obs_type` one of `tvbid.OBS_TYPES`; `max_episode_steps` sets `truncated` (the gymnasium
    /// wrapper uses a huge value and leaves truncation to `TimeLimit`, as gym-pusht does).
    #[new]
    #[pyo3(signature = (obs_type = "state", max_episode_steps = 300))]
    fn new(obs_type: &str, max_episode_steps: u32) -> PyResult<Self> {
        Ok(Self {
            env: new_env(max_episode_steps)?,
            kind: ObsType::parse(obs_type)?,
            n_contacts: 0,
        })
    }

    /// Resets to `state` (5 numbers) in gym-pusht's order (`legacy=True`: position, then angle) or the
    /// dataset's (`legacy=False`), then one settle substep; returns the observation.
    #[pyo3(signature = (state, legacy = true))]
    fn reset_to_state<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        legacy: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let s = Input::<f64>::new("reset_to_state", state)?;
        check_shape("reset_to_state", &s.shape, &[Some(5)], "[5]")?;
        let flat = s.flat();
        let st = [flat[0], flat[1], flat[2], flat[3], flat[4]];
        let o = self
            .env
            .reset_to_state(st, order(legacy))
            .map_err(value_error)?;
        self.n_contacts = 0;
        self.observe(py, &o)
    }

    /// Applies `action` (absolute agent target, 2 numbers); returns
    /// `(obs, reward, coverage, success, truncated)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, f64, f64, bool, bool)> {
        let a = Input::<f64>::new("action", action)?;
        let flat = a.flat();
        if flat.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "action: expected 2 numbers (x, y), got shape {:?}",
                a.shape
            )));
        }
        let r = self.env.step([flat[0], flat[1]]).map_err(value_error)?;
        self.n_contacts = r.n_contacts;
        let obs = self.observe(py, &r.obs)?;
        Ok((obs, r.reward, r.coverage, r.success, r.truncated))
    }

    /// The current observation.
    fn obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.observe(py, &self.env.obs())
    }

    /// Agent position.
    fn agent_pos(&self) -> [f64; 2] {
        self.env.agent_pos()
    }

    /// Agent velocity (px/s).
    fn agent_vel(&self) -> [f64; 2] {
        self.env.agent_vel()
    }

    /// Block pose `[x, y, raw angle]` (body origin).
    fn block_pose(&self) -> [f64; 3] {
        let p = self.env.block_pose();
        [p.x, p.y, p.angle]
    }

    /// Contact points solved during the last step (summed over its 10 substeps).
    fn n_contact_points(&self) -> u32 {
        self.n_contacts
    }

    /// Goal coverage of the current state.
    fn coverage(&self) -> f64 {
        self.env.coverage()
    }

    /// Moves the agent without simulating (planning); errors on non-finite numbers.
    fn set_agent(&mut self, pos: [f64; 2], vel: [f64; 2]) -> PyResult<()> {
        self.env
            .set_agent(finite2("pos", pos)?, finite2("vel", vel)?)
            .map_err(value_error)
    }

    /// An RGB frame `[size, size, 3]` (uint8) like gym-pusht's `render()`: the 512 canvas resized
    /// bilinearly, with the last action as a red cross.
    #[pyo3(signature = (size = 680))]
    fn render<'py>(&self, py: Python<'py>, size: u32) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if size == 0 || size > 4096 {
            return Err(PyValueError::new_err(format!(
                "render size must be in 1..=4096, got {size}"
            )));
        }
        let scene = Scene {
            agent: self.env.agent_pos(),
            block: self.env.block_pose(),
            action: self.env.last_action(),
        };
        let f = render_observation(&scene, size);
        let (h, w) = (f.height as usize, f.width as usize);
        PyArray1::from_vec(py, f.rgb).reshape([h, w, 3])
    }
}

impl PushTCore {
    fn observe<'py>(&self, py: Python<'py>, o: &Obs) -> PyResult<Bound<'py, PyAny>> {
        let (mut a, mut b) = (Vec::with_capacity(18), Vec::new());
        self.kind.write(o, &mut a, &mut b);
        let batch = obs_out(py, self.kind, 1, a, b)?;
        // Drop the batch axis.
        Ok(match self.kind {
            ObsType::EnvStateAgentPos => {
                let (e, p): (Bound<'py, PyAny>, Bound<'py, PyAny>) = batch.extract()?;
                (e.get_item(0)?, p.get_item(0)?)
                    .into_pyobject(py)?
                    .into_any()
            }
            _ => batch.get_item(0)?,
        })
    }
}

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
}

#[pymethods]
impl VecPushTCore {
    /// `num_envs` environments; `threads > 1` steps them on a pool of that many threads.
    #[new]
    #[pyo3(signature = (num_envs, obs_type = "state", max_episode_steps = 300, threads = 1))]
    fn new(
        num_envs: usize,
        obs_type: &str,
        max_episode_steps: u32,
        threads: usize,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be >= 1, got 0"));
        }
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be >= 1, got 0"));
        }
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
            kind: ObsType::parse(obs_type)?,
            pool,
            outs: Vec::with_capacity(num_envs),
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
        let (mut a, mut b) = (Vec::with_capacity(18 * n), Vec::with_capacity(20 * n));
        for (env, row) in self.envs.iter_mut().zip(flat.chunks_exact(5)) {
            let st = [row[0], row[1], row[2], row[3], row[4]];
            let o = env.reset_to_state(st, order(legacy)).map_err(value_error)?;
            self.kind.write(&o, &mut a, &mut b);
        }
        obs_out(py, self.kind, n, a, b)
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
        let envs = &mut self.envs;
        let outs = &mut self.outs;
        let pool = &self.pool;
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
            outs.clear();
            match pool {
                Some(p) => p.install(|| {
                    envs.par_iter_mut()
                        .enumerate()
                        .map(one)
                        .collect_into_vec(outs)
                }),
                None => outs.extend(envs.iter_mut().enumerate().map(one)),
            }
        });
        let (mut f64s, mut f32s) = (Vec::with_capacity(18 * n), Vec::with_capacity(20 * n));
        let (mut rew, mut term, mut trunc, mut cov) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for o in &self.outs {
            self.kind.write(&o.obs, &mut f64s, &mut f32s);
            rew.push(o.reward);
            term.push(o.terminated);
            trunc.push(o.truncated);
            cov.push(o.coverage);
        }
        Ok((
            obs_out(py, self.kind, n, f64s, f32s)?,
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
    #[pyo3(signature = (index, size = 680))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        size: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let env = self.envs.get(index).ok_or_else(|| {
            PyValueError::new_err(format!(
                "index must be < num_envs = {}, got {index}",
                self.envs.len()
            ))
        })?;
        if size == 0 || size > 4096 {
            return Err(PyValueError::new_err(format!(
                "render size must be in 1..=4096, got {size}"
            )));
        }
        let scene = Scene {
            agent: env.agent_pos(),
            block: env.block_pose(),
            action: env.last_action(),
        };
        let f = render_observation(&scene, size);
        let (h, w) = (f.height as usize, f.width as usize);
        PyArray1::from_vec(py, f.rgb).reshape([h, w, 3])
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

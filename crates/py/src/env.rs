//! `PushTCore`: one Push-T of `pusht-sim` behind the gymnasium wrapper `tvbid.PushTEnv`.
//!
//! Observations are those of [`crate::obs`]; pixel observations and `render()` frames are
//! gym-pusht's images (`pusht_sim::render::Renderer`: its pygame canvas and OpenCV resize, pixel for
//! pixel), rendered with buffers the core keeps. The vector core (`vec_env`) builds on this one.

use crate::arrays::{Input, check_shape};
use crate::errors::value_error;
use crate::obs::{self, Batch, ObsType};
use pusht_sim::render::Renderer;
use pusht_sim::{EnvParams, Obs, PushTEnv, ResetOrder};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Registers the classes of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PushTCore>()?;
    m.add_function(wrap_pyfunction!(legacy_reset_state, m)?)?;
    m.add("OBS_TYPES", obs::NAMES.to_vec())?;
    Ok(())
}

/// gym-pusht's position-then-angle order (`legacy`) or the dataset's.
pub fn order(legacy: bool) -> ResetOrder {
    if legacy {
        ResetOrder::Legacy
    } else {
        ResetOrder::Exact
    }
}

/// A fresh environment with `max_episode_steps`.
pub fn new_env(max_episode_steps: u32) -> PyResult<PushTEnv> {
    PushTEnv::new(EnvParams {
        max_episode_steps,
        ..EnvParams::default()
    })
    .map_err(value_error)
}

/// The observation renderer of `kind` (`None` without pixels), sides checked.
pub fn obs_renderer(kind: ObsType, w: u32, h: u32) -> PyResult<Option<Renderer>> {
    let (w, h) = (
        obs::check_side("observation_width", w)?,
        obs::check_side("observation_height", h)?,
    );
    if kind.has_pixels() {
        Ok(Some(obs::renderer(w, h)?))
    } else {
        Ok(None)
    }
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
    /// The renderer of pixel observations.
    pixels: Option<Renderer>,
    /// The renderer of the last `render()` size.
    frames: Option<Renderer>,
}

#[pymethods]
impl PushTCore {
    /// `obs_type` one of `tvbid.OBS_TYPES`; `max_episode_steps` sets `truncated` (the gymnasium
    /// wrapper uses a huge value and leaves truncation to `TimeLimit`, as gym-pusht does);
    /// `observation_width` × `observation_height`: the pixel observation's size (gym-pusht's 96 × 96).
    #[new]
    #[pyo3(signature = (obs_type = "state", max_episode_steps = 300, observation_width = 96, observation_height = 96))]
    fn new(
        obs_type: &str,
        max_episode_steps: u32,
        observation_width: u32,
        observation_height: u32,
    ) -> PyResult<Self> {
        let kind = ObsType::parse(obs_type)?;
        Ok(Self {
            env: new_env(max_episode_steps)?,
            kind,
            n_contacts: 0,
            pixels: obs_renderer(kind, observation_width, observation_height)?,
            frames: None,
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
    fn obs<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let o = self.env.obs();
        self.observe(py, &o)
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

    /// An RGB frame `[height, width, 3]` (uint8; `height` defaults to `width`) as gym-pusht's
    /// `render()` makes it: the 512 canvas resized, with the last action as a red cross.
    #[pyo3(signature = (width = 680, height = None))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        width: u32,
        height: Option<u32>,
    ) -> PyResult<Bound<'py, PyAny>> {
        obs::render_frame(
            py,
            &mut self.frames,
            &self.env,
            (width, height.unwrap_or(width)),
        )
    }
}

impl PushTCore {
    fn observe<'py>(&mut self, py: Python<'py>, o: &Obs) -> PyResult<Bound<'py, PyAny>> {
        let mut b = Batch::default();
        self.kind.write(o, &mut b.f64s, &mut b.f32s);
        let mut hw = (0, 0);
        if let Some(r) = self.pixels.as_mut() {
            hw = (r.height() as usize, r.width() as usize);
            b.pixels = vec![0; r.frame_len()];
            obs::render_or_white(r, &obs::scene(&self.env), &mut b.pixels);
        }
        let batch = obs::to_numpy(py, self.kind, 1, hw, b)?;
        // Drop the batch axis.
        Ok(match self.kind {
            ObsType::EnvStateAgentPos | ObsType::PixelsAgentPos => {
                let (e, p): (Bound<'py, PyAny>, Bound<'py, PyAny>) = batch.extract()?;
                (e.get_item(0)?, p.get_item(0)?)
                    .into_pyobject(py)?
                    .into_any()
            }
            _ => batch.get_item(0)?,
        })
    }
}

//! Observation types of `tvbid.PushTEnv` and their batched numpy outputs.
//!
//! gym-pusht's `state` (`[agent_x, agent_y, block_x, block_y, angle mod 2π]`, f64),
//! `environment_state_agent_pos` (8 T vertices (16, f64) and the agent (2, f64)), `pixels`
//! (`[h, w, 3]` uint8: the 512 canvas resized like gym-pusht's `cv2.resize`, 96 × 96 by default) and
//! `pixels_agent_pos` (pixels and the agent), plus diffusion_policy's 20-d `keypoints` (9 block
//! keypoints + agent, f32, like the datasets).

use numpy::{PyArray1, PyArrayMethods};
use pusht_sim::render::{Renderer, Scene};
use pusht_sim::{Obs, PushTEnv};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The observation types (the order of `tvbid.OBS_TYPES`).
pub const NAMES: [&str; 5] = [
    "state",
    "environment_state_agent_pos",
    "keypoints",
    "pixels",
    "pixels_agent_pos",
];

/// One observation type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObsType {
    State,
    EnvStateAgentPos,
    Keypoints,
    Pixels,
    PixelsAgentPos,
}

impl ObsType {
    /// Parses a name of [`NAMES`].
    pub fn parse(name: &str) -> PyResult<Self> {
        Ok(match name {
            "state" => Self::State,
            "environment_state_agent_pos" => Self::EnvStateAgentPos,
            "keypoints" => Self::Keypoints,
            "pixels" => Self::Pixels,
            "pixels_agent_pos" => Self::PixelsAgentPos,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "unknown obs_type {name:?}; valid: {}",
                    NAMES.join(", ")
                )));
            }
        })
    }

    /// Whether the observation has pixels.
    pub fn has_pixels(self) -> bool {
        matches!(self, Self::Pixels | Self::PixelsAgentPos)
    }

    /// Writes the numeric part of `o`: `f64` rows (`state`; vertices then agent; the agent of
    /// `pixels_agent_pos`) or `f32` rows (`keypoints`).
    pub fn write(self, o: &Obs, f64s: &mut Vec<f64>, f32s: &mut Vec<f32>) {
        match self {
            Self::State => f64s.extend_from_slice(&o.state),
            Self::EnvStateAgentPos => {
                f64s.extend(pusht_sim::vertices(&o.block()).iter().flatten());
                f64s.extend_from_slice(&o.agent());
            }
            Self::Keypoints => f32s.extend_from_slice(&o.keypoint_obs()),
            Self::Pixels => {}
            Self::PixelsAgentPos => f64s.extend_from_slice(&o.agent()),
        }
    }
}

/// The numbers of a batch of `n` observations, before they become numpy arrays.
#[derive(Default)]
pub struct Batch {
    pub f64s: Vec<f64>,
    pub f32s: Vec<f32>,
    /// `n × h × w × 3` bytes for the pixel types.
    pub pixels: Vec<u8>,
}

/// The observation scene of an environment (no action marker: gym-pusht's observation path
/// draws none).
pub fn scene(env: &PushTEnv) -> Scene {
    Scene {
        agent: env.agent_pos(),
        block: env.block_pose(),
        action: None,
    }
}

/// Renders `scene` into `out`; a non-finite state (only reachable with enormous actions) gives a
/// white frame, as its numbers give NaN in the state observation.
pub fn render_or_white(r: &mut Renderer, scene: &Scene, out: &mut [u8]) {
    if r.render_into(scene, out).is_err() {
        out.fill(255);
    }
}

/// Batched observations as numpy arrays: `[n, 5]` f64, `([n, 16], [n, 2])` f64, `[n, 20]` f32,
/// `[n, h, w, 3]` uint8, or `([n, h, w, 3], [n, 2])`.
pub fn to_numpy<'py>(
    py: Python<'py>,
    kind: ObsType,
    n: usize,
    (h, w): (usize, usize),
    b: Batch,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match kind {
        ObsType::State => PyArray1::from_vec(py, b.f64s).reshape([n, 5])?.into_any(),
        ObsType::Keypoints => PyArray1::from_vec(py, b.f32s).reshape([n, 20])?.into_any(),
        ObsType::EnvStateAgentPos => {
            let mut env_state = Vec::with_capacity(16 * n);
            let mut agent = Vec::with_capacity(2 * n);
            for row in b.f64s.chunks_exact(18) {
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
        ObsType::Pixels => PyArray1::from_vec(py, b.pixels)
            .reshape([n, h, w, 3])?
            .into_any(),
        ObsType::PixelsAgentPos => (
            PyArray1::from_vec(py, b.pixels).reshape([n, h, w, 3])?,
            PyArray1::from_vec(py, b.f64s).reshape([n, 2])?,
        )
            .into_pyobject(py)?
            .into_any(),
    })
}

/// Checks an image side (`observation_width`, `render` sizes, ...).
pub fn check_side(name: &str, v: u32) -> PyResult<u32> {
    if (1..=pusht_sim::render::MAX_SIZE).contains(&v) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be in 1..={}, got {v}",
            pusht_sim::render::MAX_SIZE
        )))
    }
}

/// A renderer of `w × h` frames (sides checked before).
pub fn renderer(w: u32, h: u32) -> PyResult<Renderer> {
    Renderer::new(w, h).map_err(crate::errors::value_error)
}

/// The frame of `render()`: gym-pusht's `render()` image with the last action as a red cross,
/// from a renderer kept for the last size asked for.
pub fn render_frame<'py>(
    py: Python<'py>,
    cache: &mut Option<Renderer>,
    env: &PushTEnv,
    (w, h): (u32, u32),
) -> PyResult<Bound<'py, PyAny>> {
    let (w, h) = (
        check_side("render width", w)?,
        check_side("render height", h)?,
    );
    if cache
        .as_ref()
        .is_none_or(|r| (r.width(), r.height()) != (w, h))
    {
        *cache = Some(renderer(w, h)?);
    }
    let r = cache.as_mut().expect("set above");
    let scene = Scene {
        action: env.last_action(),
        ..scene(env)
    };
    let mut rgb = vec![0u8; r.frame_len()];
    render_or_white(r, &scene, &mut rgb);
    Ok(PyArray1::from_vec(py, rgb)
        .reshape([h as usize, w as usize, 3])?
        .into_any())
}

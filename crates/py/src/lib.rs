//! `tvbid._core`: the Rust half of the `tvbid` Python package (PyO3).
//!
//! * [`selection`]: `tvd`, the pairwise and sliding-window TVD estimators, `sigma` (crate `tvd`, paper
//!   §3) and `Selector`, a stateful per-episode selector over every `bid` selector (paper §2.3, §3);
//! * [`env`]: `PushTCore` (one Push-T of `pusht-sim`) and [`vec_env`]: `VecPushTCore` (n of them
//!   stepped, and rendered for pixel observations, in one call), the cores of the pure-Python
//!   gymnasium wrappers in `python/tvbid`; [`obs`]: the observation types (gym-pusht's, pixels
//!   included, and diffusion_policy's keypoints).
//!
//! Every bad input becomes a Python exception carrying the Rust message ([`errors`]); nothing panics
//! across the boundary (inputs are validated before any kernel that asserts shapes).

mod arrays;
mod env;
mod errors;
mod obs;
mod params;
mod selection;
mod vec_env;

use pyo3::prelude::*;

/// The extension module `tvbid._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    selection::register(m)?;
    env::register(m)?;
    m.add_class::<vec_env::VecPushTCore>()?;
    Ok(())
}

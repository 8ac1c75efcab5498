//! The SIMD level of the inference kernels ([`crate::rowkernel`], [`crate::infer`]): pulp's runtime
//! dispatch (AVX-512 = x86-v4, else AVX2 + FMA = x86-v3, else scalar), or a level pinned by the
//! `TVBID_SIMD` environment variable (`scalar`, `avx2` / `x86-v3`, `avx512` / `x86-v4`), e.g. to
//! benchmark the AVX2 path on an AVX-512 machine. Results do not depend on the level: every output is
//! one fused multiply-add chain in a fixed order, which each level rounds the same way (tested on every
//! level the CPU offers, `tests/simd_levels.rs`).
//!
//! ```
//! use vqbet::simd::{Level, available};
//! assert_eq!(available()[0], Level::Scalar); // every CPU has the scalar path
//! assert!(Level::parse("avx2").is_ok() && Level::parse("sse9").is_err());
//! ```

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

use pulp::Arch;

use crate::error::{Error, Result};

/// The environment variable that pins the level.
pub const ENV_VAR: &str = "TVBID_SIMD";

/// A SIMD level of the kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// No SIMD (pulp's scalar fallback).
    Scalar,
    /// x86-64-v3: AVX2 and FMA.
    X86V3,
    /// x86-64-v4: AVX-512.
    X86V4,
}

impl Level {
    /// Parses a level name: `scalar`, `avx2` or `x86-v3`, `avx512` or `x86-v4` (any case).
    pub fn parse(name: &str) -> Result<Self> {
        match name.trim().to_ascii_lowercase().as_str() {
            "scalar" => Ok(Self::Scalar),
            "avx2" | "x86-v3" | "v3" => Ok(Self::X86V3),
            "avx512" | "x86-v4" | "v4" => Ok(Self::X86V4),
            other => Err(Error::config(
                ENV_VAR,
                format!("unknown SIMD level {other:?}: expected scalar, avx2 or avx512"),
            )),
        }
    }

    /// The level's name as [`Level::parse`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            Self::X86V3 => "avx2",
            Self::X86V4 => "avx512",
        }
    }

    /// pulp's dispatcher for this level, if the CPU has it.
    fn arch(self) -> Option<Arch> {
        match self {
            Self::Scalar => Some(Arch::Scalar),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Self::X86V3 => pulp::x86::V3::try_new().map(Arch::V3),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Self::X86V4 => pulp::x86::V4::try_new().map(Arch::V4),
            #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
            _ => None,
        }
    }
}

/// The levels this CPU offers, lowest first.
pub fn available() -> Vec<Level> {
    [Level::Scalar, Level::X86V3, Level::X86V4]
        .into_iter()
        .filter(|l| l.arch().is_some())
        .collect()
}

/// The level pinned by [`set_level`]: 0 = none, else `Level as u8 + 1`.
static PINNED: AtomicU8 = AtomicU8::new(0);

/// Pins the kernels of this process to `level` (`None`: back to the environment variable or the best
/// level). For tests and benchmarks that compare levels in one process; the level applies to every
/// thread. Errors when the CPU lacks the level.
pub fn set_level(level: Option<Level>) -> Result<()> {
    let code = match level {
        None => 0,
        Some(l) if l.arch().is_some() => l as u8 + 1,
        Some(l) => {
            return Err(Error::config(
                ENV_VAR,
                format!("this CPU has no {} path", l.name()),
            ));
        }
    };
    PINNED.store(code, Ordering::Relaxed);
    Ok(())
}

/// The level the kernels use now: the pinned one, else `TVBID_SIMD` (read once; an unknown or
/// unavailable level falls back to the best one, as [`env_level`] reports), else the best one.
pub fn current() -> Level {
    match PINNED.load(Ordering::Relaxed) {
        1 => Level::Scalar,
        2 => Level::X86V3,
        3 => Level::X86V4,
        _ => *env_or_best(),
    }
}

/// What `TVBID_SIMD` asks for, checked against the CPU: `None` when unset.
pub fn env_level() -> Option<Result<Level>> {
    let v = std::env::var(ENV_VAR).ok()?;
    Some(Level::parse(&v).and_then(|l| match l.arch() {
        Some(_) => Ok(l),
        None => Err(Error::config(
            ENV_VAR,
            format!("this CPU has no {} path", l.name()),
        )),
    }))
}

fn env_or_best() -> &'static Level {
    static LEVEL: OnceLock<Level> = OnceLock::new();
    LEVEL.get_or_init(|| match env_level() {
        Some(Ok(l)) => l,
        _ => *available().last().expect("scalar is always available"),
    })
}

/// pulp's dispatcher for [`current`].
pub(crate) fn arch() -> Arch {
    current().arch().unwrap_or(Arch::Scalar)
}

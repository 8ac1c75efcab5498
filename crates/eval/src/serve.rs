//! A policy server's sessions: JSON requests in, sampled or selected chunks out, selector state kept.
//!
//! Drives a chunked policy from another process (e.g. inside gym-pusht itself). Each request names a
//! session (default `"default"`); a session owns its selector, its random streams (derived from the
//! server seed and the session name) and the chunk it chose last. Request (one JSON object per line):
//!
//! ```json
//! {"session": "env0", "obs": [[20 floats] x 5], "reset": false, "mode": "select", "prior": null}
//! ```
//!
//! * `obs`: the observation window, oldest first: 9 block keypoints (x, y) then the agent (x, y), pixels;
//! * `reset`: start a new episode in this session (forget the selector history and the prior);
//! * `mode`: `"select"` (default) returns the chosen chunk; `"samples"` returns the N strong chunks;
//! * `prior`: the previous chunk's remaining `PH − AH` actions, if the caller tracks them (e.g. noised);
//!   by default the session uses its own last chosen chunk shifted by AH.
//!
//! Responses: `{"chunk": [[x, y] x PH], "chosen": i, "sigma": f, "tvd": f | null}` or
//! `{"chunks": [[[x, y] x PH] x N]}`; a bad request gets `{"error": "..."}` and the server goes on.

use std::collections::BTreeMap;

use bid::{Input, Losses, Selector};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tvd::Chunks;

use crate::error::{EvalError, Result};
use crate::grid::RunConfig;
use crate::policy::{ChunkPolicy, OBS_DIM, OBS_WINDOW, PolicySamples};
use crate::rng::{Purpose, stream};
use crate::sweep::build_selector;

/// One request line.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// Session name.
    #[serde(default = "default_session")]
    pub session: String,
    /// Observation window, oldest first.
    pub obs: Vec<Vec<f32>>,
    /// Start a new episode.
    #[serde(default)]
    pub reset: bool,
    /// `select` or `samples`.
    #[serde(default = "default_mode")]
    pub mode: String,
    /// The prior to use instead of the session's own.
    #[serde(default)]
    pub prior: Option<Vec<[f32; 2]>>,
}

fn default_session() -> String {
    "default".into()
}

fn default_mode() -> String {
    "select".into()
}

/// One response line.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Response {
    /// The selected chunk.
    Selected {
        /// PH actions, pixels.
        chunk: Vec<[f32; 2]>,
        /// Index among the N samples.
        chosen: usize,
        /// σ used.
        sigma: f64,
        /// TVD̄, if estimated.
        tvd: Option<f64>,
    },
    /// The raw samples.
    Samples {
        /// N chunks of PH actions.
        chunks: Vec<Vec<[f32; 2]>>,
    },
    /// A bad request.
    Error {
        /// What was wrong.
        error: String,
    },
}

struct Session<P> {
    strong: P,
    weak: P,
    selector: Box<dyn Selector>,
    rng_strong: ChaCha8Rng,
    rng_weak: ChaCha8Rng,
    prior: Option<Vec<[f32; 2]>>,
    s: PolicySamples,
    w: PolicySamples,
    losses: Losses,
}

/// Settings of a server.
#[derive(Clone, Debug)]
pub struct ServeParams {
    /// Configuration (AH, selector; the noise level is ignored).
    pub config: RunConfig,
    /// Selector base parameters.
    pub selector: bid::Params,
    /// Strong (and weak) samples per decision.
    pub n_samples: usize,
    /// Sampling temperature.
    pub temperature: f32,
    /// Seed of the sessions' random streams.
    pub seed: u64,
}

/// The server's state: a policy pair and its sessions.
pub struct Server<P: ChunkPolicy> {
    params: ServeParams,
    strong: P,
    weak: P,
    sessions: BTreeMap<String, Session<P>>,
}

impl<P: ChunkPolicy> Server<P> {
    /// A server for the given policies; checks the settings once.
    pub fn new(params: ServeParams, strong: P, weak: P) -> Result<Self> {
        build_selector(&params.config, &params.selector)?;
        if params.n_samples == 0 || !(params.temperature.is_finite() && params.temperature > 0.0) {
            return Err(EvalError::Config(
                "n_samples must be >= 1 and temperature finite and > 0".into(),
            ));
        }
        if params.config.ah == 0 || params.config.ah > strong.chunk_len() {
            return Err(EvalError::Config(format!(
                "ah = {} outside 1..={}",
                params.config.ah,
                strong.chunk_len()
            )));
        }
        Ok(Self {
            params,
            strong,
            weak,
            sessions: BTreeMap::new(),
        })
    }

    /// Handles one request line; never panics on bad input.
    pub fn handle_line(&mut self, line: &str) -> Response {
        match serde_json::from_str::<Request>(line) {
            Ok(req) => self.handle(req).unwrap_or_else(|e| Response::Error {
                error: e.to_string(),
            }),
            Err(e) => Response::Error {
                error: format!("bad request JSON: {e}"),
            },
        }
    }

    /// Handles one parsed request.
    pub fn handle(&mut self, req: Request) -> Result<Response> {
        if req.obs.len() != OBS_WINDOW || req.obs.iter().any(|o| o.len() != OBS_DIM) {
            return Err(EvalError::Config(format!(
                "obs must be {OBS_WINDOW} observations of {OBS_DIM} numbers, got {} rows",
                req.obs.len()
            )));
        }
        if req.obs.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EvalError::Config("obs contains a non-finite number".into()));
        }
        let mut window = [[0f32; OBS_DIM]; OBS_WINDOW];
        for (w, o) in window.iter_mut().zip(&req.obs) {
            w.copy_from_slice(o);
        }
        let p = &self.params;
        let ph = self.strong.chunk_len();
        if !self.sessions.contains_key(&req.session) {
            let episode = req
                .session
                .bytes()
                .fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b)));
            let session = Session {
                strong: self.strong.clone(),
                weak: self.weak.clone(),
                selector: build_selector(&p.config, &p.selector)?,
                rng_strong: stream(p.seed, episode, Purpose::StrongSamples),
                rng_weak: stream(p.seed, episode, Purpose::WeakSamples),
                prior: None,
                s: PolicySamples::default(),
                w: PolicySamples::default(),
                losses: Losses::new(),
            };
            self.sessions.insert(req.session.clone(), session);
        }
        let s = self.sessions.get_mut(&req.session).expect("inserted above");
        if req.reset {
            s.selector.reset();
            s.prior = None;
        }
        s.strong.sample(
            &window,
            p.n_samples,
            p.temperature,
            &mut s.rng_strong,
            &mut s.s,
        )?;
        if req.mode == "samples" {
            return Ok(Response::Samples {
                chunks: (0..s.s.n).map(|i| s.s.chunk(i).to_vec()).collect(),
            });
        }
        if req.mode != "select" {
            return Err(EvalError::Config(format!(
                "mode {:?} is not select or samples",
                req.mode
            )));
        }
        let ch = ph - p.config.ah;
        if let Some(prior) = &req.prior
            && (prior.len() != ch || prior.iter().flatten().any(|v| !v.is_finite()))
        {
            return Err(EvalError::Config(format!(
                "prior must be {ch} finite actions (PH - AH)"
            )));
        }
        if p.config.selector.needs_weak() {
            s.weak.sample(
                &window,
                p.n_samples,
                p.temperature,
                &mut s.rng_weak,
                &mut s.w,
            )?;
        } else {
            s.w.n = 0;
            s.w.chunks.clear();
        }
        let cands = Chunks::new(&s.s.chunks, s.s.n, ph)?;
        let weak = Chunks::new(&s.w.chunks, s.w.n, ph)?;
        let prior = req
            .prior
            .as_deref()
            .or(s.prior.as_deref())
            .filter(|p| !p.is_empty());
        let d = s
            .selector
            .decide(&Input::new(cands, weak, prior), &mut s.losses)?;
        let chunk = s.s.chunk(d.chosen).to_vec();
        s.prior = Some(chunk[p.config.ah..].to_vec());
        Ok(Response::Selected {
            chunk,
            chosen: d.chosen,
            sigma: d.sigma,
            tvd: d.tvd,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::SelectorSpec;
    use crate::policy::ScriptedPolicy;

    fn server() -> Server<ScriptedPolicy> {
        let params = ServeParams {
            config: RunConfig {
                ah: 1,
                noise: 0.0,
                selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
            },
            selector: bid::Params::default(),
            n_samples: 6,
            temperature: 1.0,
            seed: 0,
        };
        Server::new(params, ScriptedPolicy::default(), ScriptedPolicy::default()).unwrap()
    }

    fn obs_line(session: &str, reset: bool) -> String {
        let o: Vec<f32> = (0..20).map(|i| 200.0 + i as f32).collect();
        serde_json::json!({"session": session, "obs": vec![o; 5], "reset": reset}).to_string()
    }

    #[test]
    fn sessions_keep_their_own_state_and_are_deterministic() {
        let mut a = server();
        let first = serde_json::to_string(&a.handle_line(&obs_line("x", true))).unwrap();
        let second = serde_json::to_string(&a.handle_line(&obs_line("x", false))).unwrap();
        assert!(first.contains("\"tvd\":null"), "{first}");
        assert!(
            !second.contains("\"tvd\":null"),
            "second decision has a TVD: {second}"
        );
        // Another session starts fresh; a second server replays the same answers.
        let other = serde_json::to_string(&a.handle_line(&obs_line("y", false))).unwrap();
        assert!(other.contains("\"tvd\":null"));
        let mut b = server();
        assert_eq!(
            serde_json::to_string(&b.handle_line(&obs_line("x", true))).unwrap(),
            first
        );
    }

    #[test]
    fn bad_requests_get_an_error_line() {
        let mut a = server();
        for bad in [
            "not json",
            "{\"obs\": [[1.0]]}",
            "{\"obs\": [], \"mode\": \"x\"}",
            "{\"obz\": []}",
        ] {
            let r = serde_json::to_string(&a.handle_line(bad)).unwrap();
            assert!(r.starts_with("{\"error\""), "{bad} -> {r}");
        }
    }
}

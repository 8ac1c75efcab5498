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
//! * `states` instead of `obs` for a pixel policy (LeRobot's image VQ-BeT): the last 5 simulator states
//!   `[agent x, agent y, block x, block y, block angle]`, oldest first, from which the server renders
//!   gym-pusht's frames (pixel-identical); such requests are served one at a time;
//! * `reset`: start a new episode in this session (forget the selector history and the prior);
//! * `mode`: `"select"` (default) returns the chosen chunk; `"samples"` returns the N strong chunks;
//! * `prior`: the previous chunk's remaining `PH − AH` actions, if the caller tracks them (e.g. noised);
//!   by default the session uses its own last chosen chunk shifted by AH.
//!
//! Responses: `{"chunk": [[x, y] x PH], "chosen": i, "sigma": f, "tvd": f | null}` or
//! `{"chunks": [[[x, y] x PH] x N]}`; a bad request gets `{"error": "..."}` and the server goes on.
//!
//! **Batch form**, for a caller with vector environments: `{"batch": [request, request, ...]}` (each a
//! request as above, for distinct sessions) gets `{"batch": [response, ...]}` in the same order. The
//! whole batch goes through one batched strong forward and one batched weak forward (the policy's
//! [`ChunkPolicy::prepare_batch`]), and every session's answer is bit-identical to what the same request
//! alone would get: each session keeps its own random streams, and a window's forward does not depend on
//! the other windows. A batch with any bad request is refused as a whole (`{"error": "batch[i]: ..."}`)
//! before any session changes.
//!
//! **Limits** ([`ServeLimits`], `docs/security.md`): a line longer than `max_line_bytes`, a batch of more
//! than `max_batch` requests and a session name over [`MAX_SESSION_NAME`] bytes get an error answer; `N`
//! above `max_samples` is refused when the server starts; beyond `max_sessions` live sessions, a new
//! session evicts the least recently used one (a note says which, through [`Server::take_notes`]), which
//! starts afresh — same streams, empty history — if it comes back. [`serve_lines`] is the whole loop of
//! `cargo xtask policy serve`: raw bytes in, exactly one answer line per non-blank request line out.

use std::collections::BTreeMap;

use bid::{Input, Losses, Selector};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tvd::Chunks;

use crate::error::{EvalError, Result};
use crate::rollouts::policy::{
    ChunkPolicy, Draw, OBS_DIM, OBS_WINDOW, PolicySamples, Window, draw_batch,
};
use crate::rollouts::rng::{EvalPurpose, stream};
use crate::rollouts::spec::{RunConfig, ValidSelector};

mod limits;
mod lines;

pub use limits::{MAX_SESSION_NAME, ServeLimits};
pub use lines::{ServeSummary, serve_lines};

/// One request line.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// Session name.
    #[serde(default = "default_session")]
    pub session: String,
    /// Observation window, oldest first (keypoint policies).
    #[serde(default)]
    pub obs: Vec<Vec<f32>>,
    /// The last simulator states, oldest first (pixel policies).
    #[serde(default)]
    pub states: Option<Vec<Vec<f64>>>,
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
    /// The responses of a batch request, in request order.
    Batch {
        /// One response per request.
        batch: Vec<Response>,
    },
    /// A bad request.
    Error {
        /// What was wrong.
        error: String,
    },
}

struct Session {
    selector: Box<dyn Selector>,
    rng_strong: ChaCha8Rng,
    rng_weak: ChaCha8Rng,
    prior: Option<Vec<[f32; 2]>>,
    s: PolicySamples,
    w: PolicySamples,
    losses: Losses,
    /// The server's clock when the session was last used (its key in the eviction order).
    last_used: u64,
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
    /// What a client may cost.
    pub limits: ServeLimits,
}

/// The server's state: a policy pair and its sessions.
pub struct Server<P: ChunkPolicy> {
    params: ServeParams,
    selector: ValidSelector,
    strong: P,
    weak: P,
    sessions: BTreeMap<String, Session>,
    /// Session names by last use, oldest first (the eviction order).
    lru: BTreeMap<u64, String>,
    /// Counts requests served; orders the sessions' last uses.
    clock: u64,
    /// Eviction notes not yet taken.
    notes: Vec<String>,
    /// Windows of the request being served (reused).
    windows: Vec<Window>,
}

/// A request that passed validation.
struct Checked {
    session: String,
    window: Window,
    /// A pixel policy's simulator states.
    states: Option<[[f64; 5]; OBS_WINDOW]>,
    reset: bool,
    select: bool,
    prior: Option<Vec<[f32; 2]>>,
}

impl<P: ChunkPolicy> Server<P> {
    /// A server for the given policies; checks the settings once.
    pub fn new(params: ServeParams, strong: P, weak: P) -> Result<Self> {
        let c = &params.config;
        if c.ah == 0 || c.ah > strong.chunk_len() {
            return Err(EvalError::invalid(
                "ah",
                format!("{} outside 1..={}", c.ah, strong.chunk_len()),
            ));
        }
        let selector = ValidSelector::new(&c.selector, &params.selector, c.ah)?;
        if selector.smoothing() != bid::Smoothing::None {
            // The blend / ensemble acts on the executed actions across decisions, which the caller owns.
            return Err(EvalError::invalid(
                "selector",
                format!(
                    "{} smooths the executed actions inside a rollout; the server returns chunks \
                     only (use random and smooth on the caller's side)",
                    c.selector.label()
                ),
            ));
        }
        params.limits.check()?;
        if params.n_samples == 0 || params.n_samples > params.limits.max_samples {
            return Err(EvalError::invalid(
                "n_samples",
                format!(
                    "{} outside 1..={} (max_samples)",
                    params.n_samples, params.limits.max_samples
                ),
            ));
        }
        if !(params.temperature.is_finite() && params.temperature > 0.0) {
            return Err(EvalError::invalid("temperature", "must be finite and > 0"));
        }
        Ok(Self {
            params,
            selector,
            strong,
            weak,
            sessions: BTreeMap::new(),
            lru: BTreeMap::new(),
            clock: 0,
            notes: Vec::new(),
            windows: Vec::new(),
        })
    }

    /// The settings the server runs with.
    pub fn params(&self) -> &ServeParams {
        &self.params
    }

    /// Number of live sessions (at most `max_sessions`).
    pub fn live_sessions(&self) -> usize {
        self.sessions.len()
    }

    /// The notes (session evictions) since the last call, oldest first.
    pub fn take_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// Handles one request line (single or batch form); never panics on bad input.
    pub fn handle_line(&mut self, line: &str) -> Response {
        let value: serde_json::Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(e) => {
                return Response::Error {
                    error: format!("bad request JSON: {e}"),
                };
            }
        };
        let result = match value.get("batch") {
            Some(_) if value.as_object().is_some_and(|o| o.len() > 1) => Err(EvalError::Request(
                "a batch line holds only \"batch\": put session, obs, ... inside each request"
                    .into(),
            )),
            Some(items) => parse_batch(items, self.params.limits.max_batch)
                .and_then(|reqs| self.handle_batch(reqs)),
            None => serde_json::from_value::<Request>(value)
                .map_err(|e| EvalError::Request(format!("bad request: {e}")))
                .and_then(|req| self.handle(req)),
        };
        result.unwrap_or_else(|e| Response::Error {
            error: e.to_string(),
        })
    }

    /// Handles one parsed request.
    pub fn handle(&mut self, req: Request) -> Result<Response> {
        let checked = self.check(req)?;
        Ok(self
            .serve(vec![checked])?
            .pop()
            .expect("one response per request"))
    }

    /// Handles the requests of a batch (distinct sessions) with one batched forward per policy;
    /// answers as if each came alone, in order. Refuses the whole batch if one request is bad.
    pub fn handle_batch(&mut self, reqs: Vec<Request>) -> Result<Response> {
        let max = self.params.limits.max_batch;
        if reqs.len() > max {
            return Err(EvalError::Request(format!(
                "a batch holds at most {max} requests (max_batch), got {}",
                reqs.len()
            )));
        }
        let mut checked = Vec::with_capacity(reqs.len());
        for (i, req) in reqs.into_iter().enumerate() {
            if checked.iter().any(|c: &Checked| c.session == req.session) {
                return Err(EvalError::Request(format!(
                    "batch[{i}]: session {:?} appears twice in one batch",
                    req.session
                )));
            }
            checked.push(self.check(req).map_err(|e| match e {
                EvalError::Request(m) => EvalError::Request(format!("batch[{i}]: {m}")),
                other => other,
            })?);
        }
        Ok(Response::Batch {
            batch: self.serve(checked)?,
        })
    }

    /// Validates a request (nothing changes on error).
    fn check(&self, req: Request) -> Result<Checked> {
        if req.session.len() > MAX_SESSION_NAME {
            return Err(EvalError::Request(format!(
                "session names are at most {MAX_SESSION_NAME} bytes, got {}",
                req.session.len()
            )));
        }
        let states = if self.strong.pixels() {
            if !req.obs.is_empty() {
                return Err(EvalError::Request(
                    "this policy observes frames: send \"states\" (the last 5 simulator states), not \"obs\""
                        .into(),
                ));
            }
            Some(check_states(req.states.as_deref())?)
        } else {
            if req.states.is_some() {
                return Err(EvalError::Request(
                    "this policy observes keypoints: send \"obs\", not \"states\"".into(),
                ));
            }
            if req.obs.len() != OBS_WINDOW || req.obs.iter().any(|o| o.len() != OBS_DIM) {
                return Err(EvalError::Request(format!(
                    "obs must be {OBS_WINDOW} observations of {OBS_DIM} numbers, got {} rows",
                    req.obs.len()
                )));
            }
            if req.obs.iter().flatten().any(|v| !v.is_finite()) {
                return Err(EvalError::Request(
                    "obs contains a non-finite number".into(),
                ));
            }
            None
        };
        let select = match req.mode.as_str() {
            "select" => true,
            "samples" => false,
            other => {
                return Err(EvalError::Request(format!(
                    "mode {other:?} is not select or samples"
                )));
            }
        };
        let ch = self.strong.chunk_len() - self.params.config.ah;
        if let Some(prior) = &req.prior
            && (prior.len() != ch || prior.iter().flatten().any(|v| !v.is_finite()))
        {
            return Err(EvalError::Request(format!(
                "prior must be {ch} finite actions (PH - AH)"
            )));
        }
        let mut window = [[0f32; OBS_DIM]; OBS_WINDOW];
        for (w, o) in window.iter_mut().zip(&req.obs) {
            w.copy_from_slice(o);
        }
        Ok(Checked {
            session: req.session,
            window,
            states,
            reset: req.reset,
            select,
            prior: req.prior,
        })
    }

    /// Serves validated requests of distinct sessions: one batched strong forward, one batched weak
    /// forward for those that select with a selector that needs it, then each session's selector.
    fn serve(&mut self, reqs: Vec<Checked>) -> Result<Vec<Response>> {
        for r in &reqs {
            if !self.sessions.contains_key(&r.session) {
                self.make_room(&reqs);
                let session = new_session(&self.params, &self.selector, &r.session);
                self.sessions.insert(r.session.clone(), session);
            }
        }
        for r in &reqs {
            self.clock += 1;
            let s = self.sessions.get_mut(&r.session).expect("inserted above");
            self.lru.remove(&s.last_used);
            s.last_used = self.clock;
            self.lru.insert(self.clock, r.session.clone());
        }
        let p = &self.params;
        for r in reqs.iter().filter(|r| r.reset) {
            let s = self.sessions.get_mut(&r.session).expect("inserted above");
            s.selector.reset();
            s.prior = None;
        }
        // The sessions of this request, in request order, each with its window.
        let mut items: Vec<(Window, &mut Session)> = Vec::with_capacity(reqs.len());
        let mut order: Vec<usize> = Vec::with_capacity(reqs.len());
        for (name, session) in self.sessions.iter_mut() {
            if let Some(k) = reqs.iter().position(|r| &r.session == name) {
                order.push(k);
                items.push((reqs[k].window, session));
            }
        }
        let needs_weak = p.config.selector.needs_weak();
        if self.strong.pixels() {
            // A pixel policy renders and encodes one window at a time (its frame cache is shared).
            let mut by_request: Vec<usize> = (0..items.len()).collect();
            by_request.sort_by_key(|&i| order[i]);
            for i in by_request {
                let r = &reqs[order[i]];
                let states = r
                    .states
                    .as_ref()
                    .expect("checked: pixel requests carry states");
                let s = &mut *items[i].1;
                self.strong.sample_states(
                    states,
                    p.n_samples,
                    p.temperature,
                    &mut s.rng_strong,
                    &mut s.s,
                )?;
                if r.select && needs_weak {
                    self.weak.sample_states(
                        states,
                        p.n_samples,
                        p.temperature,
                        &mut s.rng_weak,
                        &mut s.w,
                    )?;
                }
            }
            items.clear();
        }
        let mut group: Vec<usize> = (0..items.len()).collect();
        group.sort_by_key(|&i| order[i]);
        let (n, temp) = (p.n_samples, p.temperature);
        // Strong samples for every request, weak ones for those that select with a contrast selector.
        for weak in [false, true] {
            if weak {
                group.retain(|&i| reqs[order[i]].select && needs_weak);
            }
            let policy = if weak {
                &mut self.weak
            } else {
                &mut self.strong
            };
            draw_batch(
                policy,
                temp,
                &mut items,
                &group,
                &mut self.windows,
                |(w, s)| {
                    let (rng, out) = if weak {
                        (&mut s.rng_weak, &mut s.w)
                    } else {
                        (&mut s.rng_strong, &mut s.s)
                    };
                    Draw {
                        window: *w,
                        n,
                        rng,
                        out,
                    }
                },
            )?;
        }
        drop(items);
        let ph = self.strong.chunk_len();
        let mut out = Vec::with_capacity(reqs.len());
        for r in &reqs {
            let s = self.sessions.get_mut(&r.session).expect("inserted above");
            if !r.select {
                out.push(Response::Samples {
                    chunks: (0..s.s.n).map(|i| s.s.chunk(i).to_vec()).collect(),
                });
                continue;
            }
            if !needs_weak {
                s.w.n = 0;
                s.w.chunks.clear();
            }
            let cands = Chunks::new(&s.s.chunks, s.s.n, ph)?;
            let weak = Chunks::new(&s.w.chunks, s.w.n, ph)?;
            let prior = r
                .prior
                .as_deref()
                .or(s.prior.as_deref())
                .filter(|p| !p.is_empty());
            let d = s
                .selector
                .decide(&Input::new(cands, weak, prior), &mut s.losses)?;
            let chunk = s.s.chunk(d.chosen).to_vec();
            s.prior = Some(chunk[p.config.ah..].to_vec());
            out.push(Response::Selected {
                chunk,
                chosen: d.chosen,
                sigma: d.sigma,
                tvd: d.tvd,
            });
        }
        Ok(out)
    }
}

impl<P: ChunkPolicy> Server<P> {
    /// Evicts the least recently used session outside `reqs` while the sessions are at the limit.
    fn make_room(&mut self, reqs: &[Checked]) {
        while self.sessions.len() >= self.params.limits.max_sessions {
            // A batch holds at most max_batch <= max_sessions sessions, so one is outside it.
            let Some((&t, name)) = self
                .lru
                .iter()
                .find(|(_, n)| !reqs.iter().any(|r| &r.session == *n))
            else {
                return;
            };
            let name = name.clone();
            self.lru.remove(&t);
            self.sessions.remove(&name);
            self.notes.push(format!(
                "evicted session {name:?}, the least recently used of {} live sessions \
                 (max_sessions); it starts afresh if it comes back",
                self.params.limits.max_sessions
            ));
        }
    }
}

/// A fresh session: its selector and its random streams, keyed by the server seed and the name.
fn new_session(p: &ServeParams, selector: &ValidSelector, name: &str) -> Session {
    let episode = name
        .bytes()
        .fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b)));
    Session {
        selector: selector.build(),
        rng_strong: stream(p.seed, episode, EvalPurpose::StrongSamples),
        rng_weak: stream(p.seed, episode, EvalPurpose::WeakSamples),
        prior: None,
        s: PolicySamples::default(),
        w: PolicySamples::default(),
        losses: Losses::new(),
        last_used: 0,
    }
}

/// Bound on a state's coordinates (pixels, radians): far outside the 512-px arena, never near a
/// rasteriser's integer limits.
const STATE_BOUND: f64 = 1e4;

/// A pixel request's `states`: [`OBS_WINDOW`] finite simulator states of 5 numbers.
fn check_states(states: Option<&[Vec<f64>]>) -> Result<[[f64; 5]; OBS_WINDOW]> {
    let bad = || {
        EvalError::Request(format!(
            "states must be {OBS_WINDOW} simulator states of 5 numbers within ±{STATE_BOUND} (agent x, agent y, block x, block y, block angle)"
        ))
    };
    let states = states.ok_or_else(bad)?;
    if states.len() != OBS_WINDOW
        || states
            .iter()
            .flatten()
            .any(|v| v.is_nan() || v.abs() > STATE_BOUND)
    {
        return Err(bad());
    }
    let mut out = [[0.0; 5]; OBS_WINDOW];
    for (o, s) in out.iter_mut().zip(states) {
        *o = s.as_slice().try_into().map_err(|_| bad())?;
    }
    Ok(out)
}

/// The requests of a batch line's `"batch"` array.
fn parse_batch(items: &serde_json::Value, max: usize) -> Result<Vec<Request>> {
    let items = items
        .as_array()
        .ok_or_else(|| EvalError::Request("\"batch\" must be an array of requests".into()))?;
    if items.is_empty() {
        return Err(EvalError::Request("\"batch\" is empty".into()));
    }
    if items.len() > max {
        return Err(EvalError::Request(format!(
            "a batch holds at most {max} requests (max_batch), got {}",
            items.len()
        )));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, v)| {
            Request::deserialize(v)
                .map_err(|e| EvalError::Request(format!("batch[{i}]: bad request: {e}")))
        })
        .collect()
}

#[cfg(test)]
mod tests;

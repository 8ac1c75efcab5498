//! The two benchmark workloads of the speed comparison with gym-pusht ("near" and "push").
//!
//! * `near`: target = agent position + N(0, 20²) per coordinate (mostly free motion, few contacts);
//! * `push`: target = block origin + N(0, 30²) per coordinate (the agent keeps pushing the block).
//!
//! Episodes reset with the legacy sampler every 300 steps (seeds 0, 1, 2, …) and coverage is
//! computed every step (it is part of [`PushTEnv::step`]). The noise comes from numpy's legacy
//! `RandomState(seed).randn()`, so `scripts/gym_pusht_bench.py` draws the same kind of actions.
//!
//! ```
//! use pusht_sim::workload::{Workload, Kind};
//! let mut w = Workload::new(Kind::Push, Default::default()).unwrap();
//! for _ in 0..10 { w.step(); }
//! assert_eq!(w.steps(), 10);
//! ```

use crate::{EnvParams, LegacyRng, PushTEnv, Result, StepResult};

/// Which workload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Target = agent + N(0, 20²).
    Near,
    /// Target = block origin + N(0, 30²).
    Push,
}

impl Kind {
    /// Name used by the benches and the comparison script.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Near => "near",
            Kind::Push => "push",
        }
    }
}

/// Episode length of the workloads.
pub const EPISODE: u32 = 300;

/// A running workload: an environment, its noise stream and a step counter.
#[derive(Clone, Debug)]
pub struct Workload {
    env: PushTEnv,
    kind: Kind,
    rng: LegacyRng,
    seed: u32,
    steps: u64,
    last: Option<StepResult>,
    /// Sum of coverages, so the work cannot be optimised away.
    pub coverage_sum: f64,
}

impl Workload {
    /// A workload on an environment with `params`, reset to seed 0.
    pub fn new(kind: Kind, params: EnvParams) -> Result<Self> {
        let mut env = PushTEnv::new(params)?;
        env.reset(0);
        Ok(Self {
            env,
            kind,
            rng: LegacyRng::new(0),
            seed: 0,
            steps: 0,
            last: None,
            coverage_sum: 0.0,
        })
    }

    /// One environment step (and a reset after every 300).
    pub fn step(&mut self) {
        let s = self.env.state();
        let (sd, base) = match self.kind {
            Kind::Near => (20.0, [s[0], s[1]]),
            Kind::Push => (30.0, [s[2], s[3]]),
        };
        let action = [
            base[0] + sd * self.rng.randn(),
            base[1] + sd * self.rng.randn(),
        ];
        let r = self.env.step(action).expect("finite action");
        self.coverage_sum += r.coverage;
        self.steps += 1;
        self.last = Some(r);
        if self.env.steps() >= EPISODE {
            self.seed += 1;
            self.env.reset(self.seed);
        }
    }

    /// The result of the last step.
    pub fn last(&self) -> Option<StepResult> {
        self.last
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

//! The built-in presets: `quick` (the default), `paper`, `quick-fast-expert`, `paper-fast-expert` and
//! `smoke`. The same configurations are
//! files in the repository's `configs/` folder (a test keeps them equal), so a variant is a copied and
//! edited file run with `--config`.
//!
//! `quick` and `paper` train the regime the diversity screen chose on tuning start states
//! (docs/regime.md, "The rule"): DART 12 px demonstrations with failures replaced, offsets trained at
//! the ground-truth codes. `quick-fast-expert` and `paper-fast-expert` are `quick`
//! and `paper` before the screen (the fast expert's demonstrations, offsets at sampled codes), so their
//! cached artifacts stay valid; each new preset's report shows the old regime beside its own.

use crate::error::{EvalError, Result};
use crate::protocol::claims::PAPER_TV_BID;
use crate::protocol::paper::NOISE_LEVELS;
use crate::protocol::stages::{ProtocolParams, StageParams};
use crate::reproduce::config::{
    DemosSpec, EvalSpec, ReportSpec, ReproduceConfig, TestSpec, TuningSpec,
};
use crate::rollouts::rollout::RolloutParams;
use crate::rollouts::spec::SelectorSpec;

/// The presets' names, the default first.
pub const PRESETS: [&str; 5] = [
    "quick",
    "paper",
    "quick-fast-expert",
    "paper-fast-expert",
    "smoke",
];

/// Training steps (phase 1, phase 2) of `quick`: the `cpu` recipe's full phase 1 (the codebook; ≈ 1 min,
/// and fewer steps cost closed-loop success: 1000 steps gave 16 % vanilla) and a shorter phase 2 (its
/// cosine schedule ends with it), sized to the preset's 15-minute budget on 2 cores.
pub const QUICK_TRAIN_STEPS: (usize, usize) = (3000, 8000);

/// The finer noise axis of the success-vs-η figure (`paper`).
const ETA_AXIS: [f64; 6] = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5];

impl ReproduceConfig {
    /// The built-in preset `name` (one of [`PRESETS`]).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "quick" => Ok(quick()),
            "paper" => Ok(paper()),
            "quick-fast-expert" => Ok(quick_fast_expert()),
            "paper-fast-expert" => Ok(paper_fast_expert()),
            "smoke" => Ok(smoke()),
            other => Err(EvalError::invalid(
                "preset",
                format!(
                    "unknown preset {other:?}: expected one of {}",
                    PRESETS.join(", ")
                ),
            )),
        }
    }
}

/// The expert of every preset: defaults plus 4 px of execution noise (recorded actions stay clean),
/// which raised the `cpu` VQ-BeT's vanilla success from 60 % to 82 % (crates/vqbet/README.md).
fn demo_expert() -> pusht_sim::expert::ExpertParams {
    pusht_sim::expert::ExpertParams {
        exec_noise: 4.0,
        ..Default::default()
    }
}

/// The fast expert's demonstrations (DART 4 px, failures kept): `paper-fast-expert` and `smoke`.
fn fast_expert_demos(episodes: usize) -> DemosSpec {
    DemosSpec {
        episodes,
        seed_start: 0,
        solved: false,
        expert: demo_expert(),
    }
}

/// The chosen regime's demonstrations: DART 12 px of execution noise (recorded actions stay clean),
/// failed demonstrations replaced (`dart12` in docs/regime.md).
fn regime_demos(episodes: usize) -> DemosSpec {
    DemosSpec {
        episodes,
        seed_start: 0,
        solved: true,
        expert: pusht_sim::expert::ExpertParams {
            exec_noise: 12.0,
            ..Default::default()
        },
    }
}

/// The chosen regime's training: the offsets read at the ground-truth codes (`dart12-gt`: the samples
/// spread 22.5 px instead of 2.3, 3 of the rule's 5 targets on the tuning states).
fn regime_train(mut train: vqbet::Params) -> vqbet::Params {
    train.loss.offset_codes = vqbet::OffsetCodes::GroundTruth;
    train
}

/// Table 1's fixed rows: the baselines, the paper's fixed TV-BID, and the two baselines the paper
/// omits (temporal ensembling runs at AH = 1 only).
fn table1_rows() -> Vec<SelectorSpec> {
    vec![
        SelectorSpec::Random,
        SelectorSpec::Coherence,
        SelectorSpec::Contrast,
        SelectorSpec::Bid,
        SelectorSpec::BidReference,
        PAPER_TV_BID,
        SelectorSpec::TemporalEnsemble,
        SelectorSpec::Ema,
    ]
}

/// The default: 200 demonstrations, the `cpu` VQ-BeT ([`QUICK_TRAIN_STEPS`]), a small tuning grid on
/// 3 × 20 tuning episodes, every row on 3 × 100 test episodes at the paper's noise levels.
fn quick() -> ReproduceConfig {
    let mut train = vqbet::Params::cpu();
    (train.phase1.steps, train.phase2.steps) = QUICK_TRAIN_STEPS;
    let mut protocol = ProtocolParams::default();
    protocol.tuning.episodes = 20;
    protocol.test.episodes = 100;
    ReproduceConfig {
        preset: "quick".into(),
        demos: regime_demos(200),
        train: regime_train(train),
        protocol,
        eval: EvalSpec {
            block: 10,
            rollout: RolloutParams::default(),
            selector: bid::Params::default(),
        },
        tuning: TuningSpec {
            ah: vec![1, 3],
            noise: NOISE_LEVELS.to_vec(),
            s: vec![1.0, 3.0],
            bins: vec![8, 12],
            window: vec![2, 4],
        },
        test: TestSpec {
            ah: vec![1, 3],
            noise: NOISE_LEVELS.to_vec(),
            tuned: true,
            eta: NOISE_LEVELS.to_vec(),
            rows: table1_rows(),
            eta_rows: vec![
                SelectorSpec::Random,
                SelectorSpec::Bid,
                SelectorSpec::BidReference,
            ],
        },
        report: ReportSpec {
            bins: 12,
            bootstrap: 1000,
            paired_bootstrap: 5000,
            gifs: 2,
            meaningful: true,
            compare_with: Some("quick-fast-expert".into()),
        },
    }
}

/// The paper's protocol at full size: the whole §4.3 grid on 3 × 50 tuning episodes, every row on
/// 3 × 200 test episodes, the `cpu` VQ-BeT's full schedule, the finer η axis.
fn paper() -> ReproduceConfig {
    let mut c = quick();
    c.preset = "paper".into();
    c.train = regime_train(vqbet::Params::cpu());
    c.protocol = ProtocolParams::default();
    c.tuning = TuningSpec::paper();
    c.test.eta = ETA_AXIS.to_vec();
    c.report.bootstrap = 2000;
    c.report.paired_bootstrap = 10_000;
    c.report.compare_with = Some("paper-fast-expert".into());
    c
}

/// `quick` on the fast expert's demonstrations (DART 4 px, failures kept) with the offsets trained at
/// sampled codes: `quick` of before the diversity screen (the same cache keys), and the base of the
/// regime studies in `configs/`.
fn quick_fast_expert() -> ReproduceConfig {
    let mut c = quick();
    c.preset = "quick-fast-expert".into();
    c.demos = fast_expert_demos(200);
    c.train = vqbet::Params::cpu();
    (c.train.phase1.steps, c.train.phase2.steps) = QUICK_TRAIN_STEPS;
    c.report.compare_with = None;
    c
}

/// The paper's protocol on the fast expert's demonstrations (DART 4 px, the greedy expert): strong
/// without noise and collapsing under it, its samples within a few pixels of each other
/// (docs/regime.md). Its demonstrations, checkpoints and results are `paper`'s of before the
/// diversity screen (the same cache keys).
fn paper_fast_expert() -> ReproduceConfig {
    let mut c = paper();
    c.preset = "paper-fast-expert".into();
    c.demos = fast_expert_demos(200);
    c.train = vqbet::Params::cpu();
    c.report.compare_with = None;
    c
}

/// The tests' and the SLURM self-test's tiny preset (seconds; numbers not meaningful): a few
/// demonstrations, 40 + 40 training steps of the tiny model, 2 seeds × 2 episodes of 30 steps.
fn smoke() -> ReproduceConfig {
    let mut c = quick();
    c.preset = "smoke".into();
    c.demos = fast_expert_demos(6);
    c.train = vqbet::Params::tiny();
    c.train.phase1.steps = 40;
    c.train.phase2.steps = 40;
    let stage = |base| StageParams {
        base,
        seeds: 2,
        episodes: 2,
    };
    c.protocol = ProtocolParams {
        stride: 200,
        tuning: stage(200_000),
        test: stage(100_000),
    };
    c.eval.block = 2;
    c.eval.rollout = RolloutParams {
        n_samples: 4,
        n_weak: 4,
        max_steps: 30,
        ..RolloutParams::default()
    };
    c.tuning = TuningSpec {
        ah: vec![1, 3],
        noise: vec![0.0, 1.0],
        s: vec![1.0, 5.0],
        bins: vec![12],
        window: vec![2],
    };
    c.test.noise = vec![0.0, 1.0];
    c.test.eta = vec![0.0, 0.5, 1.0];
    c.report = ReportSpec {
        bins: 12,
        bootstrap: 100,
        paired_bootstrap: 200,
        gifs: 1,
        meaningful: false,
        compare_with: None,
    };
    c
}

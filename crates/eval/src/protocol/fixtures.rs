//! Synthetic tuning and test records for the tests of the protocol and report modules (reports built
//! from them: [`crate::protocol::claims::fixtures`]).

use crate::protocol::stages::{Protocol, ProtocolParams, Stage};
use crate::rollouts::records::{EpisodeResult, UnitRecord};
use crate::rollouts::spec::{RunConfig, SelectorSpec, WorkUnit};

/// The default protocol (tuning 3 × 50 from 200000, test 3 × 200 from 100000).
pub fn protocol() -> Protocol {
    ProtocolParams::default().check().unwrap()
}

/// The `n` episodes of seed `seed` from `stage`'s start states; episode i succeeds iff `win(i)`.
pub fn stage_record(
    stage: Stage,
    ah: usize,
    noise: f64,
    selector: SelectorSpec,
    seed: u64,
    n: usize,
    win: impl Fn(usize) -> bool,
) -> UnitRecord {
    let unit = WorkUnit {
        config: RunConfig {
            ah,
            noise,
            selector,
            temperature: None,
        },
        seed,
        first_episode: 0,
        episodes: n,
    };
    let p = protocol();
    UnitRecord {
        key: unit.key(),
        unit,
        episodes: (0..n)
            .map(|i| EpisodeResult {
                episode: i,
                env_seed: p.env_seed(stage, seed, i as u64).unwrap(),
                success: win(i),
                steps: 100,
                max_coverage: 0.5,
                final_coverage: 0.5,
                decisions: 100,
                mean_tvd: None,
                mean_sigma: None,
                mean_latent_diff: None,
                noise_size: None,
                multimodal_share: None,
                diversity: None,
            })
            .collect(),
    }
}

/// Three seeds of `stage` (50 tuning or 200 test episodes each).
pub fn seeds(
    stage: Stage,
    ah: usize,
    noise: f64,
    spec: SelectorSpec,
    win: impl Fn(u64, usize) -> bool,
) -> Vec<UnitRecord> {
    let n = if stage == Stage::Tuning { 50 } else { 200 };
    (0..3)
        .map(|k| stage_record(stage, ah, noise, spec, k, n, |i| win(k, i)))
        .collect()
}

pub fn tv(s: f64, bins: usize) -> SelectorSpec {
    SelectorSpec::TvBid { s, bins }
}

/// Tuning: tv(2,8) best on average (30, 30 of 50) over tv(1,12) (40, 10), though tv(1,12) has the
/// best single cell. Test: tv(0.5,5) beats both (must not be picked: it was never tuned), tv(2,8)
/// succeeds on 120 of 200 in seed 0, 110 in seeds 1–2, at both η.
pub fn tuned_fixture() -> (Vec<UnitRecord>, Vec<UnitRecord>) {
    let mut tuning = Vec::new();
    for (noise, a, b) in [(0.0, 30, 40), (1.0, 30, 10)] {
        tuning.extend(seeds(Stage::Tuning, 1, noise, tv(2.0, 8), |_, i| i < a));
        tuning.extend(seeds(Stage::Tuning, 1, noise, tv(1.0, 12), |_, i| i < b));
    }
    let mut test = Vec::new();
    for noise in [0.0, 1.0] {
        test.extend(seeds(
            Stage::Test,
            1,
            noise,
            SelectorSpec::Random,
            |_, i| i < 80,
        ));
        test.extend(seeds(
            Stage::Test,
            1,
            noise,
            SelectorSpec::BidReference,
            |_, i| i < 100,
        ));
        test.extend(seeds(Stage::Test, 1, noise, tv(2.0, 8), |k, i| {
            i < if k == 0 { 120 } else { 110 }
        }));
        test.extend(seeds(Stage::Test, 1, noise, tv(1.0, 12), |_, i| i < 90));
        test.extend(seeds(Stage::Test, 1, noise, tv(0.5, 5), |_, i| i < 190));
        test.extend(seeds(Stage::Test, 1, noise, SelectorSpec::Ema, |_, i| {
            i < 70
        }));
    }
    (tuning, test)
}

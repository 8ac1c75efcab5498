//! Reports built from the synthetic records of [`crate::protocol::fixtures`], for the tests of the
//! claims and of their renderings in [`crate::report`].

use crate::protocol::claims::{ProtocolReport, ReportParams, build};
use crate::protocol::fixtures::{protocol, seeds, tuned_fixture, tv};
use crate::protocol::paired::PairedParams;
use crate::protocol::stages::Stage;
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::SelectorSpec;

/// Bootstrap sizes small enough for tests.
pub fn params() -> ReportParams {
    ReportParams {
        bootstrap_resamples: 500,
        paired: PairedParams {
            resamples: 2000,
            ..Default::default()
        },
    }
}

/// The report of [`tuned_fixture`].
pub fn tuned_report() -> (ProtocolReport, Vec<UnitRecord>) {
    let (tuning, test) = tuned_fixture();
    (build(&tuning, &test, &protocol(), &params()).unwrap(), test)
}

/// Claims that hold, are contradicted and detect nothing at AH = 1, η = 1 (the paper-mix and official
/// BID, a tuned TV-BID and SW-BID; see the comments for the win counts).
pub fn claims_report() -> ProtocolReport {
    let sw = SelectorSpec::SwBid {
        s: 1.0,
        bins: 12,
        window: 4,
    };
    let mut tuning = Vec::new();
    tuning.extend(seeds(Stage::Tuning, 1, 1.0, tv(2.0, 8), |_, i| i < 25));
    tuning.extend(seeds(Stage::Tuning, 1, 1.0, sw, |_, i| i < 25));
    // Per seed of 200: official BID wins 0..100; TV-BID 0..130 (30 more, none fewer); the paper-mix
    // BID 0..160 (30 more than TV-BID); SW-BID 20..120 (20 discordant each way with official BID).
    let mut test = Vec::new();
    test.extend(seeds(
        Stage::Test,
        1,
        1.0,
        SelectorSpec::BidReference,
        |_, i| i < 100,
    ));
    test.extend(seeds(Stage::Test, 1, 1.0, tv(2.0, 8), |_, i| i < 130));
    test.extend(seeds(Stage::Test, 1, 1.0, SelectorSpec::Bid, |_, i| {
        i < 160
    }));
    test.extend(seeds(Stage::Test, 1, 1.0, sw, |_, i| {
        (20..120).contains(&i)
    }));
    build(&tuning, &test, &protocol(), &params()).unwrap()
}

//! `cargo xtask bid`: BID selectors driven by JSON (wiring only; the logic is `bid::score`).

use crate::io;
use anyhow::{Context, Result};

/// The request/response schema, shown by `cargo xtask bid score --help`.
const SCORE_HELP: &str = r#"Score candidate chunks with one BID selector: a JSON request on stdin, one JSON line on stdout.

Stateless: the request is scored as the next decision after `previous_samples`, so any selector
can be driven from Python and diffed against other implementations.

Request:
  {
    "selector": "random" | "coherence" | "contrast" | "bid" | "tv-bid" | "sw-bid" | "bid-reference",
    "candidates": [N][PH][2],      N >= 1 strong-policy chunks of PH actions (x, y), pixel space
    "weak": [M][PH][2],            weak-policy chunks (optional, default []; bid-reference needs M = N)
    "prior": [PH-AH][2] | null,    the previously chosen chunk shifted by AH (optional; null or
                                   absent = first decision of an episode: contrast only)
    "previous_samples": [[N'][PH][2], ...]
                                   candidate sets of earlier decisions, OLDEST FIRST (optional);
                                   tv-bid reads the last one, sw-bid the last `window`
    "ah": int,                     action horizon AH, 1..=PH (sw-bid: 1)
    "params": {                    optional; every field optional, unknown fields are errors
      "decay": 0.9,                rho of backward coherence, (0, 1]
      "s": 1.0,                    TVD sharpness in sigma = tanh(s * TVD), >= 0
      "gamma": 0.9,                decay of the TVD weights, (0, 1] (the paper gives no value)
      "bins": 12,                  b of the b x b TVD histogram grid
      "bounds": [[0, 0], [512, 512]],  grid bounds [[lo_x, lo_y], [hi_x, hi_y]]
      "window": 4,                 CQ, past sets in the sw-bid window
      "sigma": 0.5,                fixed mix of the `bid` selector, [0, 1]
      "distance": "euclidean",     or "cosine" (official HEAD)
      "normalize_weights": false,  true: per-step averages (official code's scale)
      "knn": "all"                 or "half" (official, k = n/2) or an integer k >= 1
    }
  }

Response (one line):
  {"chosen": i, "sigma": f, "tvd": f | null,
   "backward": [N] | null,        L_B per candidate (null without prior)
   "forward": [N],                L_F per candidate (bid-reference: its score; null = filtered out)
   "combined": [N]}               the score minimised: sigma*L_F + (1-sigma)*L_B (random: zeros)

Ties go to the lowest index. Bad JSON, inconsistent shapes (ragged arrays, PH mismatches, a prior
without PH-AH steps, AH outside 1..=PH, no candidates, non-finite numbers) or invalid parameters:
an error naming the field on stderr and exit code 1.

Example:
  echo '{"selector":"contrast","candidates":[[[0,0]],[[1,0]],[[10,0]]],"weak":[[[10,0]]],"ah":1}' \
    | cargo xtask bid score"#;

/// `bid` subcommands.
#[derive(clap::Subcommand)]
pub enum BidCmd {
    /// Score candidates with a selector (JSON request on stdin, JSON decision on stdout).
    #[command(long_about = SCORE_HELP)]
    Score,
}

/// Runs a `bid` subcommand.
pub fn run(c: BidCmd) -> Result<()> {
    match c {
        BidCmd::Score => {
            let req: bid::ScoreRequest = io::read_stdin_json("bid score request")?;
            let resp = bid::score(&req).context("invalid bid score request")?;
            io::print_json(&resp)
        }
    }
}

//! Progress bars for long work: shown on a terminal, hidden when `CI` is set or stderr is not a TTY.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar of `len` steps with a message, ETA and rate; hidden in CI and when stderr is redirected.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let hidden = std::env::var_os("CI").is_some() || !std::io::stderr().is_terminal();
    let pb = if hidden {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} {per_sec} ETA {eta} {msg}",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

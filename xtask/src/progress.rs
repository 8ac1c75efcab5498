//! Progress bars for long work: drawn on a terminal, a plain line every 30 s when stderr is redirected
//! (a log file, `nohup`), hidden when `CI` is set.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle, TermLike};
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How often a redirected bar writes its line.
const LOG_EVERY: Duration = Duration::from_secs(30);

fn in_ci() -> bool {
    std::env::var_os("CI").is_some()
}

/// When and where a bar was first drawn away from 0: units done by then (cached ones, or the
/// steps a resumed training had, which it sets after the bar's first draw at 0) do not count
/// towards its rate.
type Start = Arc<Mutex<Option<(Instant, u64)>>>;

/// Units done since the start, units left and the seconds since (nothing done before the start).
fn progress_since(start: &Start, pos: u64, len: u64) -> (u64, u64, f64) {
    let left = len.saturating_sub(pos);
    let mut s = start.lock().unwrap_or_else(|e| e.into_inner());
    if s.is_none() && pos == 0 {
        return (0, left, 0.0);
    }
    let (t0, p0) = *s.get_or_insert((Instant::now(), pos));
    (pos.saturating_sub(p0), left, t0.elapsed().as_secs_f64())
}

/// The stage's mean rate since `start`. A stage's units come in uneven bursts (lockstep batches
/// finish together, the first ones wait for every thread to warm up), so indicatif's rate and
/// estimate from the recent steps swing by x10; the mean over the stage settles within a few units.
/// Rate and ETA share one start, so they always agree.
fn mean_rate(
    start: Start,
) -> impl Fn(&ProgressState, &mut dyn std::fmt::Write) + Send + Sync + Clone {
    move |state: &ProgressState, w: &mut dyn std::fmt::Write| {
        let (done, _, secs) = progress_since(&start, state.pos(), state.len().unwrap_or(0));
        let rate = done as f64 / secs;
        let _ = if done == 0 || secs < 1.0 {
            write!(w, "?/s")
        } else if rate >= 10.0 {
            write!(w, "{rate:.0}/s")
        } else {
            write!(w, "{rate:.2}/s")
        };
    }
}

/// The remaining time at [`mean_rate`].
fn mean_eta(
    start: Start,
) -> impl Fn(&ProgressState, &mut dyn std::fmt::Write) + Send + Sync + Clone {
    move |state: &ProgressState, w: &mut dyn std::fmt::Write| {
        let (done, left, secs) = progress_since(&start, state.pos(), state.len().unwrap_or(0));
        let _ = if left == 0 {
            write!(w, "0s")
        } else if done == 0 || secs < 1.0 {
            write!(w, "?")
        } else {
            match (secs / done as f64 * left as f64) as u64 {
                e if e >= 3600 => write!(w, "{}h{:02}m", e / 3600, e % 3600 / 60),
                e if e >= 60 => write!(w, "{}m", e.div_ceil(60)),
                e => write!(w, "{e}s"),
            }
        };
    }
}

/// A progress bar of `len` steps with a message, the stage's mean rate and the ETA at it.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = if in_ci() {
        ProgressBar::hidden()
    } else if std::io::stderr().is_terminal() {
        ProgressBar::new(len)
    } else {
        ProgressBar::with_draw_target(
            Some(len),
            ProgressDrawTarget::term_like(Box::new(LogLines::default())),
        )
    };
    let start = Start::default();
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} {mean_rate} ETA {mean_eta} {msg}",
        )
        .expect("static template")
        .with_key("mean_rate", mean_rate(start.clone()))
        .with_key("mean_eta", mean_eta(start))
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// Prints a message above `pb` on a terminal, or as a plain stderr line otherwise (so logs keep it).
pub fn say(pb: &ProgressBar, msg: impl AsRef<str>) {
    if !pb.is_hidden() && std::io::stderr().is_terminal() {
        pb.println(msg);
    } else {
        eprintln!("{}", msg.as_ref());
    }
}

/// A draw target for redirected stderr: the bar's line at most every [`LOG_EVERY`], no cursor moves.
#[derive(Debug, Default)]
struct LogLines {
    last: Mutex<Option<Instant>>,
}

impl LogLines {
    fn line(&self, s: &str) -> std::io::Result<()> {
        let s = s.trim();
        if s.is_empty() {
            return Ok(());
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_none_or(|t| t.elapsed() >= LOG_EVERY) {
            *last = Some(Instant::now());
            eprintln!("{s}");
        }
        Ok(())
    }
}

impl TermLike for LogLines {
    fn width(&self) -> u16 {
        120
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.line(s)
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.line(s)
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_bar_counts_only_the_units_done_after_it_moved() {
        // A resumed training: the bar is drawn at 0, then set to the resumed step, then steps on.
        let start = Start::default();
        assert_eq!(progress_since(&start, 0, 14000).0, 0);
        assert_eq!(progress_since(&start, 3000, 14000).0, 0);
        let (done, left, _) = progress_since(&start, 3366, 14000);
        assert_eq!((done, left), (366, 10634));
    }
}

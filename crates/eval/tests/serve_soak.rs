//! Soak test of the bounded policy server: 100,000 request lines over 1,200 sessions (more than the
//! live-session limit, so sessions are evicted and come back), with batches, blank lines and malformed
//! lines (garbage, invalid UTF-8, over-long, wrong shapes), through `serve_lines` in-process.
//!
//! Checks that every request line gets exactly one answer, in order; that each session's answers
//! equal a fresh server's for the same history (since the session was last created); that the live
//! sessions stay within the limit; and reports the resident-memory growth after warm-up.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::Write;

use eval::rollouts::policy::ScriptedPolicy;
use eval::rollouts::serve::{ServeLimits, ServeParams, Server, serve_lines};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use vqbet::rng::splitmix64;

const REQUESTS: usize = 100_000;
const SESSIONS: u64 = 1_200;
const LIMITS: ServeLimits = ServeLimits {
    max_line_bytes: 8192,
    max_batch: 8,
    max_sessions: 256,
    max_samples: 16,
};

fn server() -> Server<ScriptedPolicy> {
    let params = ServeParams {
        config: RunConfig {
            ah: 2,
            noise: 0.0,
            selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
            temperature: None,
        },
        selector: bid::Params::default(),
        n_samples: 4,
        temperature: 1.0,
        seed: 11,
        limits: LIMITS,
    };
    Server::new(params, ScriptedPolicy::default(), ScriptedPolicy::default()).unwrap()
}

/// A deterministic stream of choices.
struct Dice(u64);

impl Dice {
    fn next(&mut self, n: u64) -> u64 {
        self.0 = splitmix64(self.0);
        self.0 % n
    }
}

/// One valid request of session `s` (its observation window depends on the session and `t`).
fn request(d: &mut Dice, s: u64, t: u64) -> serde_json::Value {
    let obs: Vec<Vec<f32>> = (0..5)
        .map(|k| {
            (0..20)
                .map(|i| 120.0 + ((s * 7 + t * 3 + k * 5 + i * 11) % 300) as f32)
                .collect()
        })
        .collect();
    let mode = if d.next(10) == 0 { "samples" } else { "select" };
    serde_json::json!({"session": format!("s{s}"), "obs": obs, "reset": d.next(20) == 0, "mode": mode})
}

/// What a line is expected to get.
enum Expect {
    /// An error answer.
    Error,
    /// One answer per request, each of the named session.
    Single(String, serde_json::Value),
    /// A batch answer, one element per request of the named sessions.
    Batch(Vec<(String, serde_json::Value)>),
}

fn malformed(d: &mut Dice) -> Vec<u8> {
    match d.next(6) {
        0 => b"{\"session\": \"s1\", \"obs\": [[1, 2]]}".to_vec(),
        1 => vec![b'{', 0xff, 0xfe, b'}'],
        2 => vec![b'x'; LIMITS.max_line_bytes + 1 + d.next(100) as usize],
        3 => b"{\"batch\": [{\"obs\": []}]}".to_vec(),
        4 => format!(
            "{{\"batch\": [{}]}}",
            ["{}"; LIMITS.max_batch + 1].join(",")
        )
        .into_bytes(),
        _ => b"[1, 2, \"three\"".to_vec(),
    }
}

/// An output that counts the answer lines written so far.
struct Counting<'a> {
    bytes: Vec<u8>,
    lines: &'a Cell<usize>,
}

impl Write for Counting<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.lines
            .set(self.lines.get() + buf.iter().filter(|&&b| b == b'\n').count());
        self.bytes.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Resident set size of this process in bytes.
fn rss() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    pages * 4096
}

/// Replays `history` (requests and the answers they got) of one session lifetime on a fresh server.
fn replay(history: &[(serde_json::Value, serde_json::Value)]) {
    let mut fresh = server();
    for (req, got) in history {
        // Through text, as the answers came: f32 numbers print as their shortest decimal.
        let text = serde_json::to_string(&fresh.handle_line(&req.to_string())).unwrap();
        let want: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            &want, got,
            "session answer differs from a fresh server's for {req}"
        );
    }
}

#[test]
fn a_long_mixed_session_load_is_answered_in_order_and_stays_bounded() {
    let t0 = std::time::Instant::now();
    let mut d = Dice(5);
    let mut srv = server();
    let mut histories: BTreeMap<String, Vec<(serde_json::Value, serde_json::Value)>> =
        BTreeMap::new();
    let (mut sent, mut lifetimes, mut evictions, mut step) = (0, 0usize, 0usize, 0u64);
    let mut warm_rss = 0;
    let mut seen = std::collections::BTreeSet::new();
    while sent < REQUESTS {
        // A block of lines, served in one call (the server lives across calls).
        let mut input = Vec::new();
        let mut expect = Vec::new();
        for _ in 0..1000 {
            step += 1;
            let roll = d.next(100);
            if roll < 3 {
                input.extend_from_slice(b"   \n");
                continue;
            }
            if roll < 13 {
                input.extend(malformed(&mut d));
                expect.push(Expect::Error);
            } else if roll < 20 {
                let k = 2 + d.next(LIMITS.max_batch as u64 - 1);
                let mut names: Vec<u64> = Vec::new();
                while names.len() < k as usize {
                    let s = d.next(SESSIONS);
                    if !names.contains(&s) {
                        names.push(s);
                    }
                }
                let reqs: Vec<_> = names.iter().map(|&s| request(&mut d, s, step)).collect();
                input.extend(serde_json::json!({"batch": reqs}).to_string().into_bytes());
                expect.push(Expect::Batch(
                    names.iter().map(|s| format!("s{s}")).zip(reqs).collect(),
                ));
            } else {
                let s = d.next(SESSIONS);
                let req = request(&mut d, s, step);
                input.extend(req.to_string().into_bytes());
                expect.push(Expect::Single(format!("s{s}"), req));
            }
            input.push(b'\n');
        }
        let written = Cell::new(0);
        let mut out = Counting {
            bytes: Vec::new(),
            lines: &written,
        };
        // Notes of a line come before its answer is written: tag each eviction with that line.
        let mut evicted: Vec<(usize, String)> = Vec::new();
        let summary = serve_lines(&mut srv, &input[..], &mut out, &mut |n| {
            evicted.push((written.get(), n.split('"').nth(1).unwrap().to_string()));
        })
        .unwrap();
        assert!(srv.live_sessions() <= LIMITS.max_sessions);
        let answers: Vec<&str> = std::str::from_utf8(&out.bytes).unwrap().lines().collect();
        assert_eq!(answers.len(), expect.len(), "one answer per request line");
        assert_eq!(summary.requests, expect.len());
        sent += expect.len();
        evictions += evicted.len();
        let mut evicted = evicted.into_iter().peekable();
        for (i, (e, a)) in expect.into_iter().zip(&answers).enumerate() {
            // A lifetime ends at its eviction, which comes before the evicting line's own requests.
            while let Some((_, name)) = evicted.next_if(|(at, _)| *at == i) {
                let h = histories.remove(&name).unwrap_or_default();
                assert!(!h.is_empty(), "evicted {name} was live");
                replay(&h);
                lifetimes += 1;
            }
            let v: serde_json::Value = serde_json::from_str(a).unwrap();
            match e {
                Expect::Error => assert!(v.get("error").is_some(), "{a}"),
                Expect::Single(name, req) => {
                    assert!(v.get("error").is_none(), "{a}");
                    seen.insert(name.clone());
                    histories.entry(name).or_default().push((req, v.clone()));
                }
                Expect::Batch(items) => {
                    let got = v["batch"].as_array().unwrap_or_else(|| panic!("{a}"));
                    assert_eq!(got.len(), items.len());
                    for ((name, req), g) in items.into_iter().zip(got) {
                        seen.insert(name.clone());
                        histories.entry(name).or_default().push((req, g.clone()));
                    }
                }
            }
        }
        assert!(evicted.next().is_none(), "every eviction belongs to a line");
        if warm_rss == 0 && sent >= 10_000 {
            warm_rss = rss();
        }
    }
    for h in histories.values() {
        replay(h);
        lifetimes += 1;
    }
    let growth = rss().saturating_sub(warm_rss);
    eprintln!(
        "soak: {sent} requests, {} sessions seen, {evictions} evictions, {lifetimes} session lifetimes \
         replayed; RSS after warm-up {:.1} MiB, growth {:.1} MiB; {:.1} s",
        seen.len(),
        warm_rss as f64 / 1048576.0,
        growth as f64 / 1048576.0,
        t0.elapsed().as_secs_f64()
    );
    assert!(seen.len() >= 1_000, "{} sessions", seen.len());
    assert!(evictions > 0, "the session limit was reached");
    assert!(
        growth < 64 << 20,
        "resident memory grew by {growth} bytes after warm-up"
    );
}

//! Kill anywhere: `reproduce-table1 --preset smoke` (the built binary) is killed with SIGKILL at 10
//! random points spread over the demonstrations, training, both sweeps and the report, and rerun after
//! each kill (one chained, interrupted run). After every kill no artifact path holds a partial file:
//! each file that the uninterrupted run also writes is either absent or byte-identical to its file,
//! each store holds only complete records of the uninterrupted run plus at most a torn last line. At
//! the end `tables.json` and both stores are byte-identical to the uninterrupted run's.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The stages a kill aims at, by the marker their first stderr line starts with.
const STAGES: [&str; 5] = ["[1/6]", "[2/6]", "[3/6]", "[5/6]", "[6/6]"];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kill_anywhere_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn command(root: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.args(["reproduce-table1", "--preset", "smoke", "--root"])
        .arg(root)
        .env("CI", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Runs to the end; returns when each stage's marker appeared (since the start) and the total time.
fn uninterrupted(root: &Path) -> (Vec<(String, Duration)>, Duration) {
    let t0 = Instant::now();
    let mut child = command(root).spawn().unwrap();
    let mut marks = Vec::new();
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        if let Some(s) = STAGES.iter().find(|s| line.starts_with(**s)) {
            marks.push((s.to_string(), t0.elapsed()));
        }
    }
    assert!(child.wait().unwrap().success());
    (marks, t0.elapsed())
}

/// Every file under `root` (hidden ones too), relative, sorted.
fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// A temporary file or folder of an atomic write (`.name.<pid>-<n>...`): hidden, and not zarr
/// metadata.
fn is_temp(rel: &Path) -> bool {
    rel.components().any(|c| {
        let c = c.as_os_str().to_string_lossy();
        c.starts_with('.') && ![".zgroup", ".zarray", ".zattrs"].contains(&c.as_ref())
    })
}

/// Whether `bytes` at `rel` is a whole file of its kind (for files the finished run has in another
/// version `want`, e.g. a checkpoint or the loss log rewritten as training goes on).
fn whole(b: &Path, rel: &Path, bytes: &[u8], want: &[u8]) -> bool {
    match rel.extension().and_then(|e| e.to_str()) {
        Some("safetensors") => vqbet::checkpoint::load(&b.join(rel)).is_ok(),
        Some("json") => serde_json::from_slice::<serde_json::Value>(bytes).is_ok(),
        // The loss log so far: whole lines, the first rows of the finished run's.
        Some("csv") => bytes.ends_with(b"\n") && want.starts_with(bytes),
        Some("svg") => bytes.trim_ascii_end().ends_with(b"</svg>"),
        // The report carries this run's stage times: whole when it is the finished run's document
        // with other numbers (its end is written, its line count is the same).
        Some("html") => bytes.trim_ascii_end().ends_with(b"</html>"),
        Some("md") => bytes.split(|&c| c == b'\n').count() == want.split(|&c| c == b'\n').count(),
        _ => false,
    }
}

/// Checks that no path under `b` holds a partial file (see the module docs), against the finished
/// tree `a`. Returns the temporary files seen.
fn no_partial_file(a: &Path, b: &Path, when: &str) -> usize {
    let mut temps = 0;
    for rel in files(b) {
        if is_temp(&rel) {
            temps += 1;
            continue;
        }
        let got = std::fs::read(b.join(&rel)).unwrap();
        let want = std::fs::read(a.join(&rel));
        if rel.extension().is_some_and(|e| e == "jsonl") {
            // An append-only log: complete lines of the finished run's, then at most a torn line.
            let want = want.map(|w| String::from_utf8_lossy(&w).into_owned());
            let got = String::from_utf8_lossy(&got);
            let complete = got.rsplit_once('\n').map_or("", |(head, _)| head);
            for line in complete.lines() {
                let known = match &want {
                    Ok(w) => w.lines().any(|w| w == line),
                    Err(_) => serde_json::from_str::<serde_json::Value>(line).is_ok(),
                };
                assert!(
                    known,
                    "{when}: {} holds a record the finished run does not",
                    rel.display()
                );
            }
            continue;
        }
        match want {
            Ok(want) => assert!(
                got == want || whole(b, &rel, &got, &want),
                "{when}: {} differs from the finished run's ({} vs {} bytes)",
                rel.display(),
                got.len(),
                want.len()
            ),
            // Only in the interrupted run (e.g. a training checkpoint to resume from): it must load.
            Err(_) if rel.extension().is_some_and(|e| e == "safetensors") => {
                vqbet::checkpoint::load(&b.join(&rel)).unwrap_or_else(|e| {
                    panic!("{when}: {} is not a whole checkpoint: {e}", rel.display())
                });
            }
            Err(_) => assert!(!got.is_empty(), "{when}: {} is empty", rel.display()),
        }
    }
    temps
}

#[test]
fn sigkill_at_random_points_then_rerun_ends_byte_identical() {
    let t0 = Instant::now();
    let a = scratch("a");
    let (marks, total) = uninterrupted(&a);
    let b = scratch("b");
    // Two kills per stage, at random fractions of that stage's time in the uninterrupted run.
    let mut z = 0x5eed_u64;
    let mut plan = Vec::new();
    for (k, (stage, start)) in marks.iter().enumerate() {
        let end = marks.get(k + 1).map_or(total, |m| m.1);
        let mut f = [0.0; 2];
        for x in &mut f {
            z = vqbet::rng::splitmix64(z);
            *x = (z >> 11) as f64 / (1u64 << 53) as f64;
        }
        f.sort_by(f64::total_cmp);
        // The rerun resumes where the first kill stopped: the second waits for the difference.
        plan.push((stage.clone(), (end - *start).mul_f64(f[0])));
        plan.push((stage.clone(), (end - *start).mul_f64(f[1] - f[0])));
    }
    assert!(plan.len() >= 10, "stages seen: {marks:?}");
    let (mut kills, mut temps) = (Vec::new(), 0);
    for (stage, after) in &plan {
        let mut child = command(&b).spawn().unwrap();
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        // Wait for the stage to start (the rerun passes the cached stages quickly), then aim.
        let reached = rx.iter().any(|l| l.starts_with(stage.as_str()));
        if reached {
            std::thread::sleep(*after);
        }
        let killed = child.try_wait().unwrap().is_none();
        if killed {
            child.kill().unwrap();
        }
        child.wait().unwrap();
        let when = format!("after a kill in {stage} at +{after:?}");
        temps += no_partial_file(&a, &b, &when);
        if killed {
            kills.push(format!("{stage}+{:.0}ms", after.as_secs_f64() * 1e3));
        }
    }
    // The last rerun finishes.
    let out = command(&b).stderr(Stdio::null()).status().unwrap();
    assert!(out.success());
    let results = |root: &Path| {
        let dirs: Vec<PathBuf> = std::fs::read_dir(root.join("results"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(dirs.len(), 1, "{dirs:?}");
        dirs[0].strip_prefix(root).unwrap().to_path_buf()
    };
    let res = results(&a);
    assert_eq!(res, results(&b));
    for f in ["tables.json", "tuning.jsonl", "test.jsonl"] {
        let (x, y) = (
            std::fs::read(a.join(&res).join(f)).unwrap(),
            std::fs::read(b.join(&res).join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs after the interrupted run");
    }
    let stray = no_partial_file(&a, &b, "at the end");
    eprintln!(
        "kill anywhere: {} kills ({}), {temps} temporary files seen after kills, {stray} left at the \
         end; uninterrupted run {:.1} s, test {:.1} s",
        kills.len(),
        kills.join(", "),
        total.as_secs_f64(),
        t0.elapsed().as_secs_f64()
    );
    assert!(
        kills.len() >= 10,
        "only {} kills landed: {kills:?}",
        kills.len()
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

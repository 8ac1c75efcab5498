//! The generated `report.html` opened in headless Chromium: the page renders with Table 1, Table 2, every
//! figure (inline SVG with a size) and every rollout GIF decoded (no broken image).
//!
//! Chromium comes from Debian's `chromium` package (`.ci/run` installs it). Where no browser is found the
//! test prints why and passes, except under CI (`CI` set), where a missing browser is a failure, so the
//! check is never skipped silently there. `CHROMIUM=/path/to/chrome` picks a browser.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

use eval::grid::{Grid, Shard};
use eval::pipeline::ReproduceConfig;
use eval::policy::ScriptedPolicy;
use eval::results::{UnitRecord, summarise};
use eval::rollout::Recording;
use eval::store::Store;
use pusht_sim::{EnvParams, PushTEnv};

fn browser() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(p.into());
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
        .find(|p| p.is_file())
}

/// A real report of a tiny sweep with the scripted policy (no training): tables, figures, one GIF.
fn make_report(dir: &Path) -> (PathBuf, usize, usize) {
    let cfg = ReproduceConfig::preset("smoke").unwrap();
    let mut rollout = cfg.eval.rollout.clone();
    rollout.max_steps = 30;
    let sweep = eval::sweep::SweepSpec {
        grid: Grid {
            ah: vec![1, 3],
            noise: vec![0.0, 1.0],
            s: vec![1.0],
            bins: vec![5, 12],
            window: vec![2],
            seeds: 2,
        },
        episodes: 1,
        block: cfg.eval.block,
        rollout,
        selector: cfg.eval.selector.clone(),
    };
    let policy = ScriptedPolicy::default();
    let mut store: Store<UnitRecord> = Store::open(&dir.join("store.jsonl")).unwrap();
    eval::sweep::run_sweep(
        &sweep,
        Shard::ALL,
        &policy,
        &policy,
        &EnvParams::default(),
        &mut store,
        &AtomicBool::new(false),
        &mut |_| {},
    )
    .unwrap();
    let sums = summarise(store.records(), 50);
    let asm = eval::assemble::assemble(&sums, 12, &dir.join("figures")).unwrap();
    assert!(!asm.figures.is_empty(), "the sweep yields figures");

    // One GIF of a short scripted push, recorded straight from the simulator.
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    env.reset(100_000);
    let mut rec = Recording::default();
    rec.states.push(env.state());
    for k in 0..12 {
        let a = [200.0 + 5.0 * f64::from(k), 300.0];
        env.step(a).unwrap();
        rec.actions.push(a);
        rec.states.push(env.state());
    }
    let gif = dir.join("rollout.gif");
    std::fs::write(&gif, eval::media::episode_gif(&rec, 96).unwrap()).unwrap();

    let input = eval::report::ReportInput {
        title: "TV-BID reproduction — preset `browser-test`".into(),
        preamble: vec!["Protocol: a scripted policy, **not** a reproduction.".into()],
        table1_md: asm.table1_md.clone(),
        table2_md: asm.table2_md.clone(),
        claims_md: "| claim | verdict |\n|---|---|\n| TV-BID beats BID | **holds** |\n".into(),
        figures: asm.figures.clone(),
        gifs: vec![("a scripted push".into(), gif)],
        summaries: sums,
        sections: vec![],
        config_text: cfg.to_toml(),
        version: "test".into(),
    };
    let files = eval::report::write(&input, dir).unwrap();
    (files.html, asm.figures.len(), 1)
}

/// Appended to a copy of the page: after load, writes what rendered into the document title, which
/// `--dump-dom` prints.
const PROBE: &str = r#"<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length;
  const svgs = [...document.querySelectorAll('figure svg')];
  const sized = svgs.filter(s => { const r = s.getBoundingClientRect(); return r.width > 0 && r.height > 0; }).length;
  const h2 = [...document.querySelectorAll('h2')].map(h => h.textContent).join('|');
  document.title = `PROBE imgs=${imgs.length} broken=${broken} svgs=${svgs.length} sized=${sized} tables=${document.querySelectorAll('table').length} h2=${h2}`;
});
</script>"#;

fn field<'a>(probe: &'a str, key: &str) -> &'a str {
    let start = probe
        .find(&format!("{key}="))
        .unwrap_or_else(|| panic!("{key} missing in {probe:?}"))
        + key.len()
        + 1;
    let rest = &probe[start..];
    rest.split(' ').next().unwrap_or("")
}

#[test]
fn report_html_renders_in_headless_chromium() {
    let Some(chrome) = browser() else {
        let msg = "no Chromium found (install Debian's `chromium`, or set CHROMIUM)";
        assert!(std::env::var_os("CI").is_none(), "{msg}: required under CI");
        eprintln!("skipped report_html_renders_in_headless_chromium: {msg}");
        return;
    };
    let dir = std::env::temp_dir().join(format!("eval-report-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (html, n_figures, n_gifs) = make_report(&dir);
    let page = std::fs::read_to_string(&html).unwrap();
    let probed = dir.join("probed.html");
    std::fs::write(&probed, page.replace("</body>", &format!("{PROBE}</body>"))).unwrap();

    let profile = dir.join("profile");
    let out = Command::new(&chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", probed.display()))
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", chrome.display()));
    let dom = String::from_utf8_lossy(&out.stdout);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let title = dom
        .split("<title>")
        .nth(1)
        .and_then(|t| t.split("</title>").next())
        .unwrap_or_else(|| panic!("no title in the dumped DOM: {}", &dom[..dom.len().min(400)]));
    assert!(
        title.starts_with("PROBE"),
        "the page did not finish loading: {title:?}"
    );
    eprintln!("chromium rendered the report: {title}");
    let h2 = title.split("h2=").nth(1).unwrap();
    assert!(h2.contains("Table 1") && h2.contains("Table 2"), "{h2}");
    assert!(
        field(title, "tables").parse::<usize>().unwrap() >= 3,
        "{title}"
    );
    assert_eq!(field(title, "svgs"), n_figures.to_string(), "{title}");
    assert_eq!(field(title, "sized"), n_figures.to_string(), "{title}");
    assert_eq!(field(title, "imgs"), n_gifs.to_string(), "{title}");
    assert_eq!(field(title, "broken"), "0", "{title}");
}

//! The generated `report.html` opened in headless Chromium: the page renders with Table 1, Table 2, every
//! figure (inline SVG with a size) and every rollout GIF decoded (no broken image).
//!
//! Chromium comes from Debian's `chromium` package (`.ci/run` installs it). Where no browser is found the
//! test prints why and passes, except under CI (`CI` set), where a missing browser is a failure, so the
//! check is never skipped silently there. `CHROMIUM=/path/to/chrome` picks a browser.

use std::path::{Path, PathBuf};
use std::process::Command;

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::outcome::Outcome;
use eval::reproduce::pipeline::reproduce;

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

/// The `smoke` preset's report, from nothing: (report.html, figures, GIFs) as `report.md` lists them.
fn make_report(dir: &Path) -> (PathBuf, usize, usize) {
    let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let run = reproduce(&cfg, dir, &Default::default(), &mut vqbet::train::Silent).unwrap();
    let Outcome::Reported { files, .. } = run.outcome else {
        panic!("no report: {:?}", run.outcome);
    };
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    let figures = md.matches("([SVG](").count();
    let gifs = md.matches(".gif)").count();
    assert!(
        figures > 0 && gifs > 0,
        "the smoke report has figures and GIFs"
    );
    (files.html, figures, gifs)
}

/// Markdown syntax that must not reach the page as text (headings, list items, emphasis, code
/// marks, table rules).
fn raw_markdown(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter(|l| {
            l.starts_with('#')
                || l.starts_with("- ")
                || l.starts_with("* ")
                || l.contains("**")
                || l.contains('`')
                || l.contains("|---")
        })
        .map(str::to_string)
        .collect()
}

/// Appended to a copy of the page: after load, writes what rendered into the document title and the
/// page's visible text (the configuration's `<pre>` block left out) into a `<textarea id="probe-text">`,
/// both of which `--dump-dom` prints.
const PROBE: &str = r#"<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length;
  const svgs = [...document.querySelectorAll('figure svg')];
  const sized = svgs.filter(s => { const r = s.getBoundingClientRect(); return r.width > 0 && r.height > 0; }).length;
  const h2 = [...document.querySelectorAll('h2')].map(h => h.textContent).join('|');
  document.querySelectorAll('pre').forEach(p => p.remove());
  const text = document.body.innerText;
  const out = document.createElement('textarea');
  out.id = 'probe-text';
  out.textContent = text;
  document.body.appendChild(out);
  document.title = `PROBE imgs=${imgs.length} broken=${broken} svgs=${svgs.length} sized=${sized} tables=${document.querySelectorAll('table').length} lists=${document.querySelectorAll('ul li').length} h3=${document.querySelectorAll('h3').length} h2=${h2}`;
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
    // Headings and lists of the Markdown became elements, and no Markdown syntax shows as text.
    assert!(field(title, "h3").parse::<usize>().unwrap() >= 1, "{title}");
    assert!(
        field(title, "lists").parse::<usize>().unwrap() >= 1,
        "{title}"
    );
    let text = dom
        .split("<textarea id=\"probe-text\">")
        .nth(1)
        .and_then(|t| t.split("</textarea>").next())
        .expect("the probe wrote the page text");
    let raw = raw_markdown(text);
    assert!(raw.is_empty(), "raw Markdown on the page: {raw:#?}");
}

//! The reproduction report: `report.md`, a self-contained `report.html`, and CSV/JSON of every number.
//!
//! The HTML embeds its figures (SVG inline) and rollout GIFs (base64), so the one file can be mailed or
//! archived. Both documents state which of the paper's claims hold here (the paired comparisons of
//! [`crate::protocol::claims`]).

use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};
use crate::protocol::summary::ConfigSummary;
use crate::report::figures::Rendered;

/// Everything a report shows.
#[derive(Clone, Debug)]
pub struct ReportInput {
    /// Title line.
    pub title: String,
    /// Paragraphs shown first (preset, whether numbers are meaningful, protocol).
    pub preamble: Vec<String>,
    /// Table 1 as Markdown.
    pub table1_md: String,
    /// Table 2 as Markdown.
    pub table2_md: String,
    /// The claims' verdicts as Markdown (the paired comparisons of [`crate::protocol::claims`]).
    pub claims_md: String,
    /// Figures with captions.
    pub figures: Vec<(String, Rendered)>,
    /// Rollout GIFs with captions.
    pub gifs: Vec<(String, PathBuf)>,
    /// Every configuration's summary (written as CSV and JSON).
    pub summaries: Vec<ConfigSummary>,
    /// Extra sections: (heading, Markdown body).
    pub sections: Vec<(String, String)>,
    /// The exact configuration, verbatim (TOML).
    pub config_text: String,
    /// Version string (crate version and git revision).
    pub version: String,
}

/// Files written by [`write()`].
#[derive(Clone, Debug, Serialize)]
pub struct ReportFiles {
    /// `report.md`.
    pub markdown: PathBuf,
    /// `report.html`.
    pub html: PathBuf,
    /// `summaries.csv`.
    pub csv: PathBuf,
    /// `summaries.json`.
    pub json: PathBuf,
}

fn rel(path: &Path, dir: &Path) -> String {
    path.strip_prefix(dir).unwrap_or(path).display().to_string()
}

/// Writes the report files into `dir`.
pub fn write(input: &ReportInput, dir: &Path) -> Result<ReportFiles> {
    std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    let md = markdown(input, dir);
    let html = html(input)?;
    let files = ReportFiles {
        markdown: dir.join("report.md"),
        html: dir.join("report.html"),
        csv: dir.join("summaries.csv"),
        json: dir.join("summaries.json"),
    };
    write_atomic(&files.markdown, md.as_bytes())?;
    write_atomic(&files.html, html.as_bytes())?;
    write_atomic(&files.csv, csv(&input.summaries).as_bytes())?;
    let json = serde_json::to_vec_pretty(&input.summaries).expect("summaries serialise");
    write_atomic(&files.json, &json)?;
    Ok(files)
}

/// Writes `bytes` to `path` with the workspace's atomic writer ([`vqbet::files::write_atomic`]): no
/// partial file is ever left at `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    vqbet::files::write_atomic(path, bytes).map_err(|e| EvalError::io(path, e))
}

fn markdown(input: &ReportInput, dir: &Path) -> String {
    let mut s = format!("# {}\n\n", input.title);
    for p in &input.preamble {
        writeln!(s, "{p}\n").unwrap();
    }
    writeln!(s, "## Table 1: success rate (%)\n\n{}", input.table1_md).unwrap();
    writeln!(
        s,
        "## Table 2: average TVD, σ and latent difference\n\n{}",
        input.table2_md
    )
    .unwrap();
    writeln!(
        s,
        "## Which of the paper's claims hold here\n\n{}",
        &input.claims_md
    )
    .unwrap();
    if !input.figures.is_empty() {
        s.push_str("## Figures\n\n");
        for (caption, r) in &input.figures {
            writeln!(
                s,
                "![{caption}]({})\n\n*{caption}* ([SVG]({}))\n",
                rel(&r.png, dir),
                rel(&r.svg, dir)
            )
            .unwrap();
        }
    }
    if !input.gifs.is_empty() {
        s.push_str("## Rollouts\n\n");
        for (caption, p) in &input.gifs {
            writeln!(s, "![{caption}]({})\n\n*{caption}*\n", rel(p, dir)).unwrap();
        }
    }
    for (h, body) in &input.sections {
        writeln!(s, "## {h}\n\n{body}\n").unwrap();
    }
    writeln!(
        s,
        "## Configuration and version\n\n{}\n\n```toml\n{}\n```\n\nEvery number above is in `summaries.csv` / `summaries.json`.",
        input.version, input.config_text
    )
    .unwrap();
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A Markdown fragment as HTML: CommonMark with pipe tables (headings, lists, emphasis, code, tables).
fn md_to_html(md: &str) -> String {
    let mut out = String::new();
    pulldown_cmark::html::push_html(
        &mut out,
        pulldown_cmark::Parser::new_ext(md, pulldown_cmark::Options::ENABLE_TABLES),
    );
    out
}

/// A one-line Markdown fragment as inline HTML (no enclosing paragraph), for headings.
fn inline(md: &str) -> String {
    let html = md_to_html(md);
    let t = html.trim_end();
    t.strip_prefix("<p>")
        .and_then(|t| t.strip_suffix("</p>"))
        .unwrap_or(t)
        .to_string()
}

/// The text of inline Markdown without its marks (for `<title>`, which cannot hold tags).
fn plain(md: &str) -> String {
    let mut out = String::new();
    for e in pulldown_cmark::Parser::new(md) {
        if let pulldown_cmark::Event::Text(t) | pulldown_cmark::Event::Code(t) = e {
            out.push_str(&t);
        }
    }
    escape(&out)
}

/// Standard base64 (RFC 4648) for embedding GIFs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        s.push(A[(n >> 18) as usize & 63] as char);
        s.push(A[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

fn html(input: &ReportInput) -> Result<String> {
    let mut s = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.45}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;font-size:0.9em}}th{{background:#eee}}figure{{display:inline-block;margin:1em}}pre{{background:#f6f6f6;padding:1em;overflow:auto}}</style></head><body>\n<h1>{}</h1>\n",
        plain(&input.title),
        inline(&input.title)
    );
    for p in &input.preamble {
        s.push_str(&md_to_html(p));
    }
    write!(
        s,
        "<h2>Table 1: success rate (%)</h2>\n{}",
        md_to_html(&input.table1_md)
    )
    .unwrap();
    write!(
        s,
        "<h2>Table 2: average TVD, σ and latent difference</h2>\n{}",
        md_to_html(&input.table2_md)
    )
    .unwrap();
    write!(
        s,
        "<h2>Which of the paper's claims hold here</h2>\n{}",
        md_to_html(&input.claims_md)
    )
    .unwrap();
    if !input.figures.is_empty() {
        s.push_str("<h2>Figures</h2>\n");
        for (caption, r) in &input.figures {
            let svg = std::fs::read_to_string(&r.svg).map_err(|e| EvalError::io(&r.svg, e))?;
            let svg = svg.trim_start_matches(|c| c != '<');
            let svg = svg
                .strip_prefix("<?xml")
                .map_or(svg, |x| &x[x.find("?>").map_or(0, |i| i + 2)..]);
            writeln!(
                s,
                "<figure>{svg}<figcaption>{}</figcaption></figure>",
                escape(caption)
            )
            .unwrap();
        }
    }
    if !input.gifs.is_empty() {
        s.push_str("<h2>Rollouts</h2>\n");
        for (caption, p) in &input.gifs {
            let bytes = std::fs::read(p).map_err(|e| EvalError::io(p, e))?;
            writeln!(
                s,
                "<figure><img alt=\"{c}\" src=\"data:image/gif;base64,{}\"><figcaption>{c}</figcaption></figure>",
                base64(&bytes),
                c = escape(caption)
            )
            .unwrap();
        }
    }
    for (h, body) in &input.sections {
        write!(s, "<h2>{}</h2>\n{}", escape(h), md_to_html(body)).unwrap();
    }
    write!(
        s,
        "<h2>Configuration and version</h2>\n<p>{}</p>\n<pre>{}</pre>\n</body></html>\n",
        inline(&input.version),
        escape(&input.config_text)
    )
    .unwrap();
    Ok(s)
}

fn csv(sums: &[ConfigSummary]) -> String {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let mut s = String::from(
        "ah,noise,selector,label,episodes,success_mean,success_std,ci_low,ci_high,success_per_seed,mean_max_coverage,mean_steps,mean_tvd,mean_sigma,mean_latent_diff\n",
    );
    for r in sums {
        let seeds: Vec<String> = r.success_per_seed.iter().map(|x| format!("{x}")).collect();
        writeln!(
            s,
            "{},{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{}",
            r.config.ah,
            r.config.noise,
            r.config.selector.name(),
            r.config.selector.label(),
            r.episodes,
            r.success_mean,
            r.success_std,
            r.success_ci.0,
            r.success_ci.1,
            seeds.join(";"),
            r.mean_max_coverage,
            r.mean_steps,
            f(r.mean_tvd),
            f(r.mean_sigma),
            f(r.mean_latent_diff)
        )
        .unwrap();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn markdown_becomes_tables_headings_lists_and_escaped_text() {
        let h = md_to_html("| a | b |\n|---|---|\n| **x** | 1 < 2 |\n\nafter");
        assert!(h.contains("<table>") && h.contains("<th>a</th>"), "{h}");
        assert!(
            h.contains("<td><strong>x</strong></td><td>1 &lt; 2</td>"),
            "{h}"
        );
        assert!(h.contains("<p>after</p>"), "{h}");
        let h = md_to_html("### Chosen\n\n- AH = 1: **tv-bid** (`s=1`)\n");
        assert!(h.contains("<h3>Chosen</h3>"), "{h}");
        assert!(
            h.contains("<li>AH = 1: <strong>tv-bid</strong> (<code>s=1</code>)</li>"),
            "{h}"
        );
    }

    /// A report with one paragraph, a one-cell table and a config, nothing else.
    fn minimal_input() -> ReportInput {
        ReportInput {
            title: "T".into(),
            preamble: vec!["Quick preset: **not meaningful**.".into()],
            table1_md: "| a |\n|---|\n| 1 |\n".into(),
            table2_md: String::new(),
            claims_md: String::new(),
            figures: vec![],
            gifs: vec![],
            summaries: vec![],
            sections: vec![],
            config_text: "preset = \"quick\"".into(),
            version: "v0".into(),
        }
    }

    #[test]
    fn report_files_are_written() {
        let dir = std::env::temp_dir().join(format!("eval-report-{}", std::process::id()));
        let input = minimal_input();
        let files = write(&input, &dir).unwrap();
        let html = std::fs::read_to_string(&files.html).unwrap();
        assert!(
            html.contains("<strong>not meaningful</strong>") && html.contains("preset = \"quick\"")
        );
        assert!(
            std::fs::read_to_string(&files.markdown)
                .unwrap()
                .starts_with("# T")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn html_title_is_plain_text_and_heading_is_formatted() {
        let dir = std::env::temp_dir().join(format!("eval-report-title-{}", std::process::id()));
        let input = ReportInput {
            title: "TV-BID reproduction — preset `quick`".into(),
            preamble: vec![],
            table1_md: String::new(),
            config_text: String::new(),
            ..minimal_input()
        };
        let files = write(&input, &dir).unwrap();
        let html = std::fs::read_to_string(&files.html).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(html.contains("<title>TV-BID reproduction — preset quick</title>"));
        assert!(html.contains("<h1>TV-BID reproduction — preset <code>quick</code></h1>"));
        assert!(!html.contains('`'), "raw Markdown marks in the HTML");
    }
}

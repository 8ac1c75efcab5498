//! `cargo xtask compare`: two reproductions side by side (Table 1, Table 2 with the spread, the
//! claims' verdicts, success vs η) from their `tables.json`.

use anyhow::{Context, Result};
use eval::report::regimes::{RegimeTables, comparison_figures, comparison_markdown};
use std::path::PathBuf;

/// Arguments of `compare`.
#[derive(clap::Args)]
#[command(
    long_about = "Put two reproduce-table1 results side by side — e.g. the same protocol on two \
policies (regimes): prints Table 1 (each run's success with its 95 % interval beside the paper's), Table 2 \
with the samples' spread and BID (official) - vanilla, and every claim's verdict in each run with the \
changed ones marked, as Markdown; writes the success-vs-eta figure per AH (both runs, one line per \
selector) as <out>_ah<AH>.svg and .png. Each argument is a results folder or its tables.json."
)]
pub struct CompareArgs {
    /// The first run: `results/<preset>-<hash>` or its `tables.json`.
    a: PathBuf,
    /// The second run.
    b: PathBuf,
    /// Column labels of the two runs.
    #[arg(long, num_args = 2, value_names = ["A", "B"], default_values = ["A", "B"])]
    labels: Vec<String>,
    /// Stem of the figure files (`<out>_ah1.svg`, ...).
    #[arg(long, default_value = "results/compare/regimes")]
    out: PathBuf,
}

/// Runs `compare`.
pub fn run(a: CompareArgs) -> Result<()> {
    let read = |p: &PathBuf| {
        let file = if p.is_dir() {
            p.join("tables.json")
        } else {
            p.clone()
        };
        RegimeTables::read(&file).with_context(|| format!("reading {}", file.display()))
    };
    let (ta, tb) = (read(&a.a)?, read(&a.b)?);
    let (la, lb) = (a.labels[0].as_str(), a.labels[1].as_str());
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let figs = comparison_figures((la, &ta), (lb, &tb), &a.out)?;
    println!("{}", comparison_markdown((la, &ta), (lb, &tb)));
    for f in figs {
        eprintln!("figure: {} ({})", f.svg.display(), f.png.display());
    }
    Ok(())
}

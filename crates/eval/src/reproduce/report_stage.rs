//! The reproduction's report stage: protocol text, tuned Table 1, paired claims, grid sensitivity,
//! success vs η, the executed noise's size, Table 2, Figures 1–2 and rollout GIFs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use pusht_sim::{EnvParams, PushTEnv};

use crate::error::Result;
use crate::protocol::claims::{self, ProtocolReport, ReportParams};
use crate::protocol::paired::PairedParams;
use crate::protocol::selection::Family;
use crate::protocol::stages::Stage;
use crate::protocol::summary::summarise;
use crate::report::diversity_table::{diversity_lines, diversity_markdown};
use crate::report::document::{ReportFiles, ReportInput, write_atomic};
use crate::report::regimes::{RegimeTables, comparison_figures, comparison_markdown};
use crate::report::success_figure::success_vs_noise_figures;
use crate::report::tables::{self, noise_size_markdown};
use crate::reproduce::config::paths::Paths;
use crate::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use crate::reproduce::outcome::StageRun;
use crate::rollouts::noise_size::noise_size_table;
use crate::rollouts::policy::{ChunkPolicy, PolicyPair};
use crate::rollouts::records::Recording;
use crate::rollouts::records::UnitRecord;
use crate::rollouts::rollout::run_episode;
use crate::rollouts::spec::{RunConfig, SelectorSpec, WorkUnit};

/// The protocol paragraph: what was trained, the two stages' start states, the statistics.
fn protocol_text(
    cfg: &ValidReproduceConfig,
    demos: Option<(usize, usize)>,
    policy: Option<&str>,
) -> String {
    let p = &cfg.protocol;
    let r = &cfg.eval.rollout;
    format!(
        "Protocol: {}. Start states: the diffusion_policy \
         legacy reset; *tuning* seed k, episode i uses reset seed {} + k·{} + i ({} seeds × {} episodes), \
         *test* seed k uses {} + k·{} + i ({} seeds × {} episodes), so every seed has its own start states \
         and the two stages never share one. Per loop mode (AH) one TV-BID configuration and (AH = 1) one \
         SW-BID configuration are chosen on the tuning episodes, with the best success averaged over the \
         noise levels (the paper's rule, §5); every Table 1 row is then measured on the test episodes. \
         Within a seed every selector starts from the same start states (paired comparisons). N = {} \
         strong + {} weak samples per decision at temperature {}, success = coverage > 0.95 within {} \
         steps, action noise: {}. ± is the sample std over seeds (ddof = 1, as the paper's); brackets are \
         95 % bootstrap intervals over episodes.",
        match (policy, demos) {
            (Some(policy), _) => format!("the policy decoded is {policy}"),
            (None, Some((episodes, steps))) =>
                format!("VQ-BeT trained on {episodes} expert demonstrations ({steps} steps)"),
            (None, None) => "the caller's policies".to_string(),
        },
        p.tuning.base,
        p.stride,
        p.tuning.seeds,
        p.tuning.episodes,
        p.test.base,
        p.stride,
        p.test.seeds,
        p.test.episodes,
        r.n_samples,
        r.n_weak,
        r.temperature,
        r.max_steps,
        r.noise.scheme,
    )
}

/// Records test episode 0 of seed 0 of vanilla and of the tuned TV-BID at the highest Table 1 noise,
/// first AH, as GIFs in `dir`.
fn gifs<P: ChunkPolicy>(
    cfg: &ValidReproduceConfig,
    report: &ProtocolReport,
    policies: PolicyPair<'_, P>,
    dir: &Path,
) -> Result<Vec<(String, PathBuf)>> {
    let noise = cfg.test.noise.iter().copied().fold(0.0, f64::max);
    let ah = cfg.test.ah[0];
    let mut picks = vec![SelectorSpec::Random];
    picks.extend(
        report
            .selections
            .iter()
            .find(|s| s.ah == ah && s.family == Family::TvBid)
            .map(|s| s.spec),
    );
    let mut out = Vec::new();
    // The one-episode recorder takes keypoint windows; a pixel policy runs only in lockstep.
    if policies.strong.pixels() {
        return Ok(out);
    }
    for sel in picks.into_iter().take(cfg.report.gifs) {
        let unit = WorkUnit {
            config: RunConfig {
                ah,
                noise,
                selector: sel,
                temperature: None,
            },
            seed: 0,
            first_episode: 0,
            episodes: 1,
        };
        let run = cfg.run_for(Stage::Test, &unit)?;
        let mut env = PushTEnv::new(EnvParams::default())?;
        let (mut s, mut w) = (policies.strong.clone(), policies.weak.clone());
        let mut rec = Recording::default();
        let r = run_episode(&mut env, &mut s, Some(&mut w), &run, 0, 0, Some(&mut rec))?;
        let bytes = crate::report::media::episode_gif(&rec, 192)?;
        let path = dir.join(format!("rollout-{}.gif", sel.name()));
        write_atomic(&path, &bytes)?;
        out.push((
            format!(
                "{} at AH = {ah}, η = {noise}, test episode 0 of seed 0 (reset seed {}): {} after {} steps, max coverage {:.2}",
                sel.label(),
                r.env_seed,
                if r.success { "success" } else { "failure" },
                r.steps,
                r.max_coverage
            ),
            path,
        ));
    }
    Ok(out)
}

/// The section that puts this run beside preset `other`'s under the same root (its `tables.json`
/// from the folder its configuration names), and the comparison figures (added to `figures`); a note
/// with the command to run when that preset has no results yet.
fn both_regimes(
    cfg: &ValidReproduceConfig,
    other: &str,
    own: &RegimeTables,
    paths: &Paths,
    fig_dir: &Path,
    figures: &mut Vec<(String, crate::report::figures::Rendered)>,
) -> Result<(String, String)> {
    let title = format!("Both regimes: `{}` beside `{other}`", cfg.preset);
    let root = paths
        .results
        .parent()
        .and_then(Path::parent)
        .unwrap_or(Path::new("."));
    let theirs = ReproduceConfig::preset(other)?
        .check()?
        .paths(root)
        .results
        .join("tables.json");
    if !theirs.exists() {
        return Ok((
            title,
            format!(
                "No results of `{other}` under this root yet (`{}`): run `cargo xtask reproduce-table1 --preset {other}` with the same `--root` and rebuild this report.",
                theirs.display()
            ),
        ));
    }
    let them = RegimeTables::read(&theirs)?;
    let (a, b) = ((cfg.preset.as_str(), own), (other, &them));
    for r in comparison_figures(a, b, &fig_dir.join("regimes"))? {
        figures.push((
            format!(
                "Success vs noise η per selector, `{}` and `{other}` (test episodes, 95 % bands)",
                cfg.preset
            ),
            r,
        ));
    }
    Ok((title, comparison_markdown(a, b)))
}

/// Builds and writes the report into the results folder; returns its content and files. `tuning` and
/// `test` are the configured units' records in canonical order (so the output does not depend on the
/// order shards were merged in).
pub(super) fn write<P: ChunkPolicy>(
    cfg: &ValidReproduceConfig,
    paths: &Paths,
    tuning: &[UnitRecord],
    test: &[UnitRecord],
    policies: PolicyPair<'_, P>,
    stages: &[StageRun],
    version: &str,
    policy: Option<&str>,
) -> Result<(ProtocolReport, ReportFiles)> {
    let dir = &paths.results;
    let fig_dir = dir.join("figures");
    let params = ReportParams {
        bootstrap_resamples: cfg.report.bootstrap,
        paired: PairedParams {
            resamples: cfg.report.paired_bootstrap,
            ..PairedParams::default()
        },
    };
    let table1_records: Vec<UnitRecord> = test
        .iter()
        .filter(|r| cfg.in_table1(&r.unit.config))
        .cloned()
        .collect();
    let pr = claims::build(tuning, &table1_records, cfg.protocol(), &params)?;

    let mut figures = Vec::new();
    for r in success_vs_noise_figures(&pr, test, &fig_dir, cfg.report.bootstrap)? {
        let ah = r
            .svg
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(|s| s.strip_prefix("success_vs_noise_ah"))
            .unwrap_or("?")
            .to_string();
        figures.push((
            format!(
                "Success vs noise η at AH = {ah} on test episodes (mean over seeds, 95 % bootstrap bands over episodes)"
            ),
            r,
        ));
    }
    // Figures 1–2 (TVD̄ per b and CQ) need the grid over b and CQ: the tuning records.
    let tuning_sums = summarise(tuning, cfg.report.bootstrap);
    figures.extend(
        crate::report::tvd_figures::tvd_figures(&tuning_sums, cfg.report.bins, &fig_dir)?
            .into_iter()
            .map(|(c, r)| (format!("{c} (tuning episodes)"), r)),
    );

    let test_sums = summarise(&table1_records, cfg.report.bootstrap);
    let table2 = tables::table2(&test_sums, cfg.report.bins);
    let diversity = diversity_lines(&test_sums, &table1_records, &params.paired.check()?)?;
    let noise_rows = noise_size_table(test.iter().flat_map(|r| {
        r.episodes.iter().filter_map(move |e| {
            e.noise_size
                .map(|n| (r.unit.config.ah, r.unit.config.noise, n))
        })
    }));
    let noise_md = if noise_rows.is_empty() {
        "Not recorded by these episodes (the rollout fills it per episode).".to_string()
    } else {
        noise_size_markdown(&noise_rows)
    };
    let gifs = gifs(cfg, &pr, policies, dir)?;
    let demos = if policy.is_none() && paths.dataset.exists() {
        let ds = pusht_sim::dataset::PushTDataset::read(&paths.dataset)?;
        Some((ds.num_episodes(), ds.len()))
    } else {
        None
    };
    let mut preamble = Vec::new();
    if !cfg.report.meaningful {
        preamble.push(format!(
            "**Preset `{}`: a test of the whole pipeline with a tiny model and a handful of episodes. Its numbers are NOT meaningful; run `cargo xtask reproduce-table1` (preset `quick`) or `--preset paper` for a reproduction.**",
            cfg.preset
        ));
    }
    preamble.push(protocol_text(cfg, demos, policy));
    let mut timing =
        String::from("| stage | cached | units run | wall time (s) |\n|---|---|---|---|\n");
    for s in stages {
        writeln!(
            timing,
            "| {} | {} | {} | {:.1} |",
            s.stage,
            if s.cached { "yes" } else { "no" },
            s.units_run,
            s.seconds
        )
        .unwrap();
    }
    let table1_md = format!(
        "{}\n### Configurations chosen on tuning episodes\n\n{}",
        pr.table1_markdown(),
        pr.selections_markdown()
    );
    let own = RegimeTables {
        protocol: pr.clone(),
        table2: table2.clone(),
        diversity: diversity.clone(),
    };
    let mut sections = vec![
        (
            "Grid sensitivity (tuning episodes)".into(),
            pr.grid_sensitivity_markdown(),
        ),
        (
            "Size of the executed noise (test episodes)".into(),
            noise_md,
        ),
        ("Wall time by stage (this run)".into(), timing),
    ];
    if let Some(other) = &cfg.report.compare_with {
        let (title, text) = both_regimes(cfg, other, &own, paths, &fig_dir, &mut figures)?;
        sections.insert(0, (title, text));
    }
    let input = ReportInput {
        title: format!("TV-BID reproduction — preset `{}`", cfg.preset),
        preamble,
        table1_md,
        table2_md: format!(
            "On the Table 1 test episodes.\n\n{}\n### The samples' diversity\n\n{}",
            tables::table2_markdown(&table2),
            diversity_markdown(&diversity)
        ),
        claims_md: pr.claims_markdown(),
        figures,
        gifs,
        summaries: summarise(test, cfg.report.bootstrap),
        sections,
        config_text: cfg.to_toml(),
        version: version.to_string(),
    };
    let files = crate::report::document::write(&input, dir)?;
    let tables = serde_json::json!({
        "protocol": pr,
        "table2": table2,
        "diversity": diversity,
        "noise_size": noise_rows,
    });
    write_atomic(
        &dir.join("tables.json"),
        serde_json::to_string_pretty(&tables)
            .expect("tables serialise")
            .as_bytes(),
    )?;
    Ok((pr, files))
}

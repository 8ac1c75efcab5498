//! The study file: a base preset, the evaluation grid and the configurations, each a partial edit of
//! the base's `[demos]` and `[train]` sections, checked once into a [`ValidStudy`].

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};
use crate::reproduce::config::paths::fingerprint;
use crate::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use crate::rollouts::spec::{RunConfig, SelectorSpec};

/// A regime study as its TOML file spells it (`configs/regime.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The preset every configuration edits (its protocol, rollout and selector settings apply).
    pub base: String,
    /// The evaluation grid.
    pub study: StudySpec,
    /// The configurations, in table order.
    #[serde(rename = "config")]
    pub configs: Vec<RegimeEntry>,
}

/// The evaluation grid of every configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Action horizons.
    pub ah: Vec<usize>,
    /// Noise levels η.
    pub noise: Vec<f64>,
    /// Which start states the grid runs on: the base's test states (the default) or its tuning
    /// states, where a regime is chosen without looking at the states Table 1 reports.
    #[serde(default, skip_serializing_if = "StudyStage::is_test")]
    pub stage: StudyStage,
    /// Evaluation seeds (the chosen stage's seeds 0..seeds).
    pub seeds: u64,
    /// Start states per seed.
    pub episodes: u64,
    /// Whether decisions are tested for two modes ([`crate::rollouts::multimodality`]).
    #[serde(default)]
    pub multimodality: bool,
    /// Start states of the diversity figure ([`pusht_sim::expert::diversity`]; 0: none).
    #[serde(default = "default_diversity_starts")]
    pub diversity_starts: u32,
    /// The rows: a label, a selector and optionally the run's own temperature (`temperature = 0.1`).
    pub rows: Vec<toml::Table>,
}

fn default_diversity_starts() -> u32 {
    20
}

/// The start states a study's grid runs on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyStage {
    /// The base's `[protocol.test]` states (reset seeds `test.base + stride · k + i`).
    #[default]
    Test,
    /// The base's `[protocol.tuning]` states: for choosing a configuration.
    Tuning,
}

impl StudyStage {
    fn is_test(&self) -> bool {
        *self == StudyStage::Test
    }
}

/// One configuration: a name and partial `[demos]` / `[train]` tables merged key by key into the
/// base's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegimeEntry {
    /// Name (letters, digits, `-`, `_`): the table's row label and the results folder's.
    pub name: String,
    /// Edits of the base's `[demos]`.
    #[serde(default)]
    pub demos: toml::Table,
    /// Edits of the base's `[train]`.
    #[serde(default)]
    pub train: toml::Table,
    /// Edits of the base's `[eval]` (a sampling-time knob such as `rollout.temperature`: the same
    /// checkpoint, sampled otherwise).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub eval: toml::Table,
    /// Which checkpoint of the training run is the strong policy: its end (`"final"`, the default) or
    /// its validation optimum (`"best-val"`: early stopping, the same training run).
    #[serde(default, skip_serializing_if = "StrongCheckpoint::is_final")]
    pub strong: StrongCheckpoint,
}

/// The checkpoint a configuration evaluates as its strong policy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrongCheckpoint {
    /// The end of the schedule (`strong.safetensors`).
    #[default]
    Final,
    /// The phase-2 checkpoint of lowest validation loss (`best-val.safetensors`).
    BestVal,
}

impl StrongCheckpoint {
    fn is_final(&self) -> bool {
        *self == StrongCheckpoint::Final
    }
}

/// One row of the study: a selector at a temperature.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRow {
    /// Label in the table.
    pub label: String,
    /// The selector.
    pub selector: SelectorSpec,
    /// The run's temperature (`None`: the base's rollout temperature).
    pub temperature: Option<f32>,
}

/// A checked configuration: its name and the full reproduction configuration it stands for.
#[derive(Clone, Debug)]
pub struct ValidEntry {
    /// The configuration's name.
    pub name: String,
    /// The checkpoint evaluated as the strong policy.
    pub strong: StrongCheckpoint,
    /// The base preset with the edits, the study's test size and (if asked) the multimodality test.
    pub config: ValidReproduceConfig,
}

/// A checked study: what [`crate::reproduce::regime::run::run_study`] runs.
#[derive(Clone, Debug)]
pub struct ValidStudy {
    /// The file it was checked from.
    pub file: StudyFile,
    /// The rows.
    pub rows: Vec<StudyRow>,
    /// The configurations.
    pub entries: Vec<ValidEntry>,
}

impl StudyFile {
    /// Parses a study file (unknown keys are errors that name them).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        Ok(toml::from_str(text)?)
    }

    /// Checks the file; errors name the field (`config.dart12.demos.expert.exec_noise`, `study.rows[2]`).
    pub fn check(&self) -> Result<ValidStudy> {
        let base = ReproduceConfig::preset(&self.base)
            .map_err(|e| EvalError::invalid("base", e.to_string()))?;
        let s = &self.study;
        let bad = |field: &str, m: &str| Err(EvalError::invalid(format!("study.{field}"), m));
        if s.ah.is_empty() {
            return bad("ah", "must name at least one action horizon");
        }
        if s.noise.is_empty() {
            return bad("noise", "must name at least one noise level");
        }
        if s.seeds == 0 {
            return bad("seeds", "must be >= 1");
        }
        if s.episodes == 0 || s.episodes > base.protocol.stride {
            return Err(EvalError::invalid(
                "study.episodes",
                format!(
                    "must be in 1..={} (the base's protocol.stride)",
                    base.protocol.stride
                ),
            ));
        }
        if s.rows.is_empty() {
            return bad("rows", "must name at least one row");
        }
        let rows = s
            .rows
            .iter()
            .enumerate()
            .map(|(i, t)| parse_row(t).map_err(|e| e.within(&format!("study.rows[{i}]"))))
            .collect::<Result<Vec<_>>>()?;
        if self.configs.is_empty() {
            return Err(EvalError::invalid(
                "config",
                "the study names no [[config]]",
            ));
        }
        let mut entries: Vec<ValidEntry> = Vec::new();
        for (i, e) in self.configs.iter().enumerate() {
            let ok_name = !e.name.is_empty()
                && e.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if !ok_name {
                return Err(EvalError::invalid(
                    format!("config[{i}].name"),
                    format!("{:?}: use letters, digits, '-' and '_'", e.name),
                ));
            }
            if entries.iter().any(|v| v.name == e.name) {
                return Err(EvalError::invalid(
                    format!("config[{i}].name"),
                    format!("{:?} names two configurations", e.name),
                ));
            }
            let config = self
                .edited(&base, e)
                .and_then(|c| c.check())
                .map_err(|err| err.within(&format!("config.{}", e.name)))?;
            entries.push(ValidEntry {
                name: e.name.clone(),
                strong: e.strong,
                config,
            });
        }
        Ok(ValidStudy {
            file: self.clone(),
            rows,
            entries,
        })
    }

    /// The base with `entry`'s edits, the study's test size and multimodality test.
    fn edited(&self, base: &ReproduceConfig, entry: &RegimeEntry) -> Result<ReproduceConfig> {
        let mut value =
            toml::Table::try_from(base).map_err(|e| EvalError::invalid("base", e.to_string()))?;
        let mut added = Vec::new();
        for (section, edits) in [
            ("demos", &entry.demos),
            ("train", &entry.train),
            ("eval", &entry.eval),
        ] {
            if let Some(toml::Value::Table(t)) = value.get_mut(section) {
                merge(t, edits, section, &mut added)?;
            }
        }
        let mut c: ReproduceConfig =
            toml::Value::Table(value)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let m = e.message();
                    // A key the base lacks is either an optional setting left out of the base's file
                    // while at its default, or a typo: name the typo's full path.
                    match added.iter().find(|p: &&String| {
                        let key = p.rsplit('.').next().unwrap_or(p);
                        m.contains(&format!("unknown field `{key}`"))
                    }) {
                        Some(p) => {
                            EvalError::invalid(p.clone(), "no such setting in the base preset")
                        }
                        None => EvalError::invalid("demos/train/eval", m.to_string()),
                    }
                })?;
        c.preset = format!("regime-{}", entry.name);
        if self.study.stage == StudyStage::Tuning {
            // The grid reads the test section's states: swap the two bases, so it runs on the tuning
            // states and the sections stay disjoint.
            let p = &mut c.protocol;
            std::mem::swap(&mut p.test.base, &mut p.tuning.base);
        }
        c.protocol.test.seeds = self.study.seeds;
        c.protocol.test.episodes = self.study.episodes;
        c.eval.rollout.multimodality = self.study.multimodality;
        Ok(c)
    }
}

/// Merges `edits` into `into` key by key (tables recursively). A key the base lacks is added and its
/// path pushed to `added`: optional settings (left out of a file at their default) are such keys, and
/// the typed parse that follows rejects the others by name.
fn merge(
    into: &mut toml::Table,
    edits: &toml::Table,
    at: &str,
    added: &mut Vec<String>,
) -> Result<()> {
    for (k, v) in edits {
        let path = format!("{at}.{k}");
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) if !is_tagged(b) => {
                merge(a, b, &path, added)?
            }
            (Some(slot), v) => *slot = v.clone(),
            (None, v) => {
                into.insert(k.clone(), v.clone());
                added.push(path);
            }
        }
    }
    Ok(())
}

/// A table with a `kind` tag replaces the base's whole (another variant has other fields).
fn is_tagged(t: &toml::Table) -> bool {
    t.contains_key("kind")
}

fn parse_row(t: &toml::Table) -> Result<StudyRow> {
    let mut t = t.clone();
    let label = match t.remove("label") {
        Some(toml::Value::String(s)) if !s.is_empty() => s,
        _ => return Err(EvalError::invalid("label", "a non-empty string is needed")),
    };
    let temperature = match t.remove("temperature") {
        None => None,
        Some(toml::Value::Float(x)) if x > 0.0 && x.is_finite() => Some(x as f32),
        Some(v) => {
            return Err(EvalError::invalid(
                "temperature",
                format!("{v} must be a number > 0"),
            ));
        }
    };
    let selector: SelectorSpec = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| EvalError::invalid("selector", e.message().to_string()))?;
    Ok(StudyRow {
        label,
        selector,
        temperature,
    })
}

impl ValidStudy {
    /// The study's runs of one configuration, in table order: per row, AH and noise level.
    pub fn run_configs(&self) -> Vec<RunConfig> {
        let mut out = Vec::new();
        for row in &self.rows {
            for &ah in &self.file.study.ah {
                for &noise in &self.file.study.noise {
                    out.push(RunConfig {
                        ah,
                        noise,
                        selector: row.selector,
                        temperature: row.temperature,
                    });
                }
            }
        }
        out
    }

    /// A key of everything the table depends on (the study file), for the output file names.
    pub fn fingerprint(&self) -> String {
        fingerprint(&self.file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
base = "smoke"
[study]
ah = [1]
noise = [0.0, 1.0]
seeds = 1
episodes = 2
[[study.rows]]
label = "vanilla"
selector = "random"
[[study.rows]]
label = "vanilla cold"
selector = "random"
temperature = 0.1
[[study.rows]]
label = "TV-BID"
selector = "tv-bid"
s = 1.0
bins = 12
[[config]]
name = "as-is"
[[config]]
name = "dart"
demos = { solved = true, expert = { exec_noise = 9.0, exec_noise_schedule = { kind = "segments", on = 3, off = 4 } } }
train = { data = { obs_jitter_px = 1.5 } }
"#;

    #[test]
    fn edits_merge_into_the_base_and_nothing_else_changes() {
        let study = StudyFile::from_toml_str(FILE).unwrap().check().unwrap();
        let base = ReproduceConfig::preset("smoke").unwrap();
        let (a, b) = (&study.entries[0].config, &study.entries[1].config);
        assert_eq!(a.demos, base.demos);
        assert_eq!(a.train, base.train);
        assert_eq!(b.demos.expert.exec_noise, 9.0);
        assert!(b.demos.solved);
        assert_eq!(
            b.demos.expert.exec_noise_schedule,
            pusht_sim::expert::NoiseSchedule::Segments { on: 3, off: 4 }
        );
        assert_eq!(b.train.data.obs_jitter_px, 1.5);
        // Untouched neighbours keep the base's values.
        assert_eq!(b.demos.expert.cruise_speed, base.demos.expert.cruise_speed);
        assert_eq!(b.train.data.chunk_len, base.train.data.chunk_len);
        assert_eq!(b.protocol.test.episodes, 2);
        assert!(b.eval.rollout.multimodality == study.file.study.multimodality);
        assert_eq!(study.run_configs().len(), 3 * 2);
        assert_eq!(study.run_configs()[2].temperature, Some(0.1));
    }

    #[test]
    fn a_tuning_study_runs_on_the_tuning_states_and_optional_loss_keys_merge() {
        let base = ReproduceConfig::preset("smoke").unwrap();
        let tuning = FILE
            .replace("episodes = 2\n", "episodes = 2\nstage = \"tuning\"\n")
            .replace(
                "train = { data = { obs_jitter_px = 1.5 } }",
                "train = { loss = { label_smoothing = 0.1 } }\nstrong = \"best-val\"",
            );
        let study = StudyFile::from_toml_str(&tuning).unwrap().check().unwrap();
        let c = &study.entries[1].config;
        // The grid reads the test section: it now holds the tuning states, and the sections stay
        // disjoint.
        assert_eq!(c.protocol.test.base, base.protocol.tuning.base);
        assert_eq!(c.protocol.tuning.base, base.protocol.test.base);
        // A loss key the base's file leaves out (zero) merges; a typo beside it is named.
        assert_eq!(c.train.loss.label_smoothing, 0.1);
        assert_eq!(study.entries[1].strong, StrongCheckpoint::BestVal);
        assert_eq!(study.entries[0].strong, StrongCheckpoint::Final);
        let typo = tuning.replace("label_smoothing", "label_smoothin");
        let err = StudyFile::from_toml_str(&typo)
            .and_then(|f| f.check())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("config.dart.train.loss.label_smoothin"),
            "{err}"
        );
        // A test-stage study keeps the base's states, and its file does not spell the default.
        let plain = StudyFile::from_toml_str(FILE).unwrap();
        assert!(!toml::to_string(&plain).unwrap().contains("stage"));
    }

    #[test]
    fn bad_edits_and_rows_name_the_field() {
        let err = |text: &str| {
            StudyFile::from_toml_str(text)
                .and_then(|f| f.check())
                .unwrap_err()
                .to_string()
        };
        let typo = FILE.replace("obs_jitter_px", "obs_jiter_px");
        assert!(
            err(&typo).contains("config.dart.train.data.obs_jiter_px"),
            "{}",
            err(&typo)
        );
        let range = FILE.replace("exec_noise = 9.0", "exec_noise = 90.0");
        assert!(err(&range).contains("config.dart") && err(&range).contains("exec_noise"));
        let row = FILE.replace("temperature = 0.1", "temperature = -1.0");
        assert!(
            err(&row).contains("study.rows[1].temperature"),
            "{}",
            err(&row)
        );
        let dup = FILE.replace("name = \"as-is\"", "name = \"dart\"");
        assert!(err(&dup).contains("config[1].name"));
        let base = FILE.replace("base = \"smoke\"", "base = \"nope\"");
        assert!(err(&base).starts_with("base:"));
    }

    #[test]
    fn a_sampling_time_edit_changes_the_rollout_and_nothing_trained() {
        let warm = FILE.replace(
            "train = { data = { obs_jitter_px = 1.5 } }",
            "eval = { rollout = { temperature = 2.0 } }",
        );
        let study = StudyFile::from_toml_str(&warm).unwrap().check().unwrap();
        let base = ReproduceConfig::preset("smoke").unwrap();
        let c = &study.entries[1].config;
        assert_eq!(c.eval.rollout.temperature, 2.0);
        assert_eq!(c.train, base.train);
        assert_eq!(
            study.entries[0].config.eval.rollout.temperature,
            base.eval.rollout.temperature
        );
        // An entry without sampling edits does not spell them (its results folder keeps its key).
        let plain = StudyFile::from_toml_str(FILE).unwrap();
        assert!(!toml::to_string(&plain).unwrap().contains("eval"));
        let typo = warm.replace("temperature = 2.0", "temprature = 2.0");
        let err = StudyFile::from_toml_str(&typo)
            .and_then(|f| f.check())
            .unwrap_err()
            .to_string();
        assert!(err.contains("config.dart.eval.rollout.temprature"), "{err}");
    }
}

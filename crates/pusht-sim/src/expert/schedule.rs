//! Where the expert's execution noise applies ([`crate::expert::ExpertParams::exec_noise_schedule`]),
//! and its checked parsing.

/// Where the execution noise applies; the draws come from the
/// episode's noise stream, so a schedule depends only on (parameters, seed).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
// Serialised tagged; parsed through `RawSchedule`, which refuses unknown keys.
#[serde(tag = "kind", rename_all = "snake_case", try_from = "RawSchedule")]
pub enum NoiseSchedule {
    /// Every step of every episode.
    #[default]
    Always,
    /// Each episode is noisy with probability `fraction`, clean otherwise.
    Episodes {
        /// Share of noisy episodes, in [0, 1].
        fraction: f64,
    },
    /// Each episode's level is drawn uniformly from `[0, exec_noise]`.
    Uniform,
    /// Within an episode, `on` noisy steps alternate with `off` clean ones, from a random phase.
    Segments {
        /// Noisy steps per cycle (>= 1).
        on: u32,
        /// Clean steps per cycle (>= 1).
        off: u32,
    },
}

/// The schedule as written, every field optional: serde's internally tagged enums accept unknown keys
/// beside a unit variant (`kind = "always"`), so the fields each kind takes are checked here.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSchedule {
    kind: String,
    fraction: Option<f64>,
    on: Option<u32>,
    off: Option<u32>,
}

impl TryFrom<RawSchedule> for NoiseSchedule {
    type Error = String;

    fn try_from(r: RawSchedule) -> std::result::Result<Self, String> {
        let given = [
            ("fraction", r.fraction.is_some()),
            ("on", r.on.is_some()),
            ("off", r.off.is_some()),
        ];
        let (schedule, takes): (NoiseSchedule, &[&str]) = match r.kind.as_str() {
            "always" => (NoiseSchedule::Always, &[]),
            "uniform" => (NoiseSchedule::Uniform, &[]),
            "episodes" => (
                NoiseSchedule::Episodes {
                    fraction: r.fraction.ok_or("kind = \"episodes\" needs `fraction`")?,
                },
                &["fraction"],
            ),
            "segments" => (
                NoiseSchedule::Segments {
                    on: r.on.ok_or("kind = \"segments\" needs `on`")?,
                    off: r.off.ok_or("kind = \"segments\" needs `off`")?,
                },
                &["on", "off"],
            ),
            other => {
                return Err(format!(
                    "unknown kind {other:?}: expected always, episodes, uniform or segments"
                ));
            }
        };
        match given.iter().find(|(k, set)| *set && !takes.contains(k)) {
            Some((k, _)) => Err(format!("`{k}` is not a field of kind = {:?}", r.kind)),
            None => Ok(schedule),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_refuse_the_fields_of_other_kinds() {
        let parse = |t: &str| serde_json::from_str::<NoiseSchedule>(t).map_err(|e| e.to_string());
        assert_eq!(
            parse(r#"{"kind": "always"}"#).unwrap(),
            NoiseSchedule::Always
        );
        assert_eq!(
            parse(r#"{"kind": "segments", "on": 2, "off": 3}"#).unwrap(),
            NoiseSchedule::Segments { on: 2, off: 3 }
        );
        for (text, names) in [
            (r#"{"kind": "always", "fractoin": 0.5}"#, "fractoin"),
            (r#"{"kind": "uniform", "fraction": 0.5}"#, "fraction"),
            (r#"{"kind": "episodes", "fraction": 0.5, "on": 2}"#, "on"),
            (r#"{"kind": "episodes"}"#, "fraction"),
            (r#"{"kind": "sometimes"}"#, "sometimes"),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.contains(names), "{text}: {e}");
        }
        // What serialises parses back.
        for s in [
            NoiseSchedule::Always,
            NoiseSchedule::Uniform,
            NoiseSchedule::Episodes { fraction: 0.25 },
            NoiseSchedule::Segments { on: 4, off: 1 },
        ] {
            assert_eq!(parse(&serde_json::to_string(&s).unwrap()).unwrap(), s);
        }
    }
}

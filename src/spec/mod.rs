//! The spec file's schema: what a user writes. Parsing is strict (unknown keys
//! are rejected) and every error names the file, the line and the expected form.
//!
//! This layer only describes and validates; `plan` resolves it into run configs.

use serde::Deserialize;
use serde_saphyr::Spanned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use crate::methods::keys::ParamsPatch;

pub use crate::profile::Profile;

/// The top level of a spec file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecFile {
    /// The experiment's name; the report goes to `results/<name>/`.
    pub name: Spanned<String>,
    /// The seeds; every environment × method variant runs once per seed.
    pub seeds: Spanned<Vec<u64>>,
    /// The budget preset (default `quick`).
    #[serde(default)]
    pub profile: Profile,
    /// The environments, each run with every method variant.
    pub environments: Spanned<Vec<Spanned<EnvEntry>>>,
    /// The methods and their variants.
    pub methods: Spanned<Vec<Spanned<MethodEntry>>>,
    /// Per-method parameter overrides, applied to every variant of that method.
    #[serde(default)]
    pub overrides: BTreeMap<String, Spanned<ParamsPatch>>,
    /// Expert trajectories handed to the learners (split evenly over agent types).
    pub expert_rollouts: Option<Spanned<usize>>,
    /// Seed of expert generation; experts are shared by every run of an environment.
    pub expert_seed: Option<u64>,
    /// Evaluation episodes per agent type.
    pub eval_episodes: Option<Spanned<usize>>,
}

/// One environment entry, tagged by its kind.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
// A spec holds a handful of these, parsed once: their size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum EnvEntry {
    /// A Gridworld: a paper setting or a custom map.
    Gridworld(GridworldEntry),
    /// A MuJoCo Blocked task.
    Mujoco(MujocoEntry),
    /// Car following on highD-format data.
    Driving(DrivingEntry),
}

/// Car following on highD-format data, e.g. `{driving: {data: ../data/driving}}`
/// (docs/driving.md).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivingEntry {
    /// The environment's label (default `driving`).
    /// The map's label (default: the setting's name).
    pub name: Option<String>,
    /// The folder of the highD files, relative to the spec file.
    pub data: Spanned<String>,
    /// The recordings read (default `["01"]`: `01_tracks.csv` and its two meta files).
    pub recordings: Option<Spanned<Vec<String>>>,
    /// highD class of each agent type's experts (default `[Car, Truck]`).
    pub classes: Option<Spanned<Vec<String>>>,
    /// Minimum gap per agent type, metres (default `[20, 40]`).
    pub min_gaps: Option<Spanned<Vec<f64>>>,
    /// Steps per episode (default 100).
    pub horizon: Option<Spanned<usize>>,
    /// Data frames per step (default 5: 0.2 s at highD's 25 frames per second).
    pub frame_skip: Option<Spanned<usize>>,
    /// The acceleration range [min, max] in m/s² (default [-5, 3]).
    pub accel: Option<Spanned<[f64; 2]>>,
    /// Weight of the comfort term c (a − a_prev)² (default 0.05).
    pub comfort: Option<Spanned<f64>>,
    /// What a collision does: `absorb` (default: the ego stays crashed to
    /// the horizon, charged every step) or `end` the episode.
    pub collision: Option<crate::envs::driving::Collision>,
    /// Demonstrations cut from the data per agent type at most (default 70).
    pub demos_per_type: Option<Spanned<usize>>,
}

/// A MuJoCo Blocked environment, e.g. `{mujoco: {task: blocked-half-cheetah}}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MujocoEntry {
    /// blocked-half-cheetah, blocked-ant, blocked-swimmer or blocked-walker.
    pub task: Spanned<String>,
    /// Episode length (default: the task's, 1000 or 500).
    pub horizon: Option<Spanned<usize>>,
    /// Ant only: real contact forces in the observation (default true) or the
    /// reference's zeros (false).
    pub contact_forces: Option<Spanned<bool>>,
    /// Demonstrations from a D4RL-style `.npz` (path relative to the spec
    /// file) instead of PPO-Lagrangian experts.
    pub demos: Option<Spanned<String>>,
    /// Trajectories of each agent type in `demos` passed over, in file
    /// order, before the learners' are taken (default 0).
    pub demos_skip: Option<Spanned<usize>>,
    /// Training steps per agent type of the PPO-Lagrangian experts (default: the profile's).
    pub expert_steps: Option<Spanned<u64>>,
    /// Rollout length per environment of the experts' PPO (default 2048).
    pub expert_rollout: Option<Spanned<usize>>,
    /// Environments the experts' PPO steps in lockstep (default 5).
    pub expert_envs: Option<Spanned<usize>>,
    /// Adam step size of the experts' PPO (default: the reference's, Ant 3e-5).
    pub expert_lr: Option<Spanned<f64>>,
    /// Initial Lagrange multiplier ν₀ of the experts' PPO (default: the reference's).
    pub expert_nu_init: Option<Spanned<f64>>,
    /// Step size of the experts' dual ascent on ν (default: the reference's).
    pub expert_nu_lr: Option<Spanned<f64>>,
    /// Scale the experts' costs for their cost critic (`normalise_cost`, default false).
    pub expert_cost_scaling: Option<Spanned<bool>>,
}

/// A Gridworld: either one of the paper's settings or a custom map.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridworldEntry {
    /// The paper's settings 1-4.
    pub setting: Option<Spanned<u8>>,
    /// The map's label (default: the setting's name).
    pub name: Option<String>,
    /// [rows, cols].
    pub size: Option<Spanned<[usize; 2]>>,
    /// The start cell, [row, col].
    pub start: Option<Spanned<[usize; 2]>>,
    /// The goal cell, [row, col].
    pub goal: Option<Spanned<[usize; 2]>>,
    /// One list of [row, col] cells per agent type.
    #[serde(rename = "unsafe")]
    pub unsafe_cells: Option<Spanned<CellLists>>,
    /// Steps per episode (default: the setting's).
    pub horizon: Option<Spanned<usize>>,
    /// Discount of the exact experts' solve (default 0.7, the reference's):
    /// a goal many steps away needs one closer to 1.
    pub expert_gamma: Option<Spanned<f64>>,
}

/// Per agent type, its list of [row, col] cells, each with its place in the file.
pub type CellLists = Vec<Vec<Spanned<[usize; 2]>>>;

/// A method: a bare name (`b2cl`) or a map naming the method and its parameters,
/// which makes a variant (`{method: meicrl, label: meicrl-lr, lr: 0.01}`).
#[derive(Debug)]
pub struct MethodEntry {
    /// The method, by name.
    pub method: String,
    /// The variant's label (default: the method's name).
    pub label: Option<String>,
    /// The variant's parameters.
    pub params: ParamsPatch,
}

impl<'de> Deserialize<'de> for MethodEntry {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = MethodEntry;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a method name (e.g. `b2cl`) or a map with `method:` and parameters")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<MethodEntry, E> {
                Ok(MethodEntry {
                    method: s.to_string(),
                    label: None,
                    params: ParamsPatch::default(),
                })
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<MethodEntry, A::Error> {
                let p =
                    ParamsPatch::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                let method = p
                    .method
                    .clone()
                    .ok_or_else(|| serde::de::Error::missing_field("method"))?;
                let label = p.label.clone();
                Ok(MethodEntry {
                    method,
                    label,
                    params: ParamsPatch {
                        method: None,
                        label: None,
                        ..p
                    },
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// A spec error, located in its file.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The spec file could not be read.
    #[error("cannot read spec file {path}: {source}")]
    Io {
        /// The spec file.
        path: PathBuf,
        /// The reader's error.
        source: std::io::Error,
    },
    /// An error at a place in the spec file.
    #[error("{path}:{line}:{column}: {message}\n{snippet}")]
    Located {
        /// The spec file.
        path: PathBuf,
        /// The line, from 1.
        line: u64,
        /// The column, from 1.
        column: u64,
        /// What is wrong.
        message: String,
        /// The offending line with a caret, and the expected form.
        snippet: String,
    },
}

impl SpecError {
    /// The line of a located error.
    pub fn line(&self) -> Option<u64> {
        match self {
            SpecError::Located { line, .. } => Some(*line),
            SpecError::Io { .. } => None,
        }
    }
}

/// A parsed spec with its source text (kept for the store and for locating errors).
#[derive(Debug)]
pub struct Spec {
    /// The file it was read from.
    pub path: PathBuf,
    /// Its source text.
    pub text: String,
    /// Its parsed contents.
    pub file: SpecFile,
}

impl Spec {
    /// Reads and parses the spec file at `path`.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Spec::parse(path, text)
    }

    /// Parses `text` as if read from `path` (the path is only used in messages).
    pub fn parse(path: &Path, text: String) -> Result<Spec, SpecError> {
        let file: SpecFile = serde_saphyr::from_str(&text).map_err(|e| {
            let (line, column) = e
                .location()
                .map(|l| (l.line(), l.column()))
                .unwrap_or((1, 1));
            let rendered = e.to_string();
            // saphyr renders "error: line L column C: message" then a snippet; keep the message.
            let first = rendered.lines().next().unwrap_or("").to_string();
            let message = match first.split_once(": ") {
                Some((_, rest)) => match rest.split_once(": ") {
                    Some((loc, msg)) if loc.starts_with("line ") => msg.to_string(),
                    _ => rest.to_string(),
                },
                None => first,
            };
            let expected = expected_hint(&message);
            SpecError::Located {
                path: path.to_path_buf(),
                line,
                column,
                snippet: snippet(&text, line, column, &expected),
                message,
            }
        })?;
        let spec = Spec {
            path: path.to_path_buf(),
            text,
            file,
        };
        spec.check_shape()?;
        Ok(spec)
    }

    /// An error at `loc` with the form that was expected there.
    pub fn error_at(
        &self,
        loc: &serde_saphyr::Location,
        message: impl Into<String>,
        expected: &str,
    ) -> SpecError {
        let (line, column) = (loc.line().max(1), loc.column().max(1));
        SpecError::Located {
            path: self.path.clone(),
            line,
            column,
            message: message.into(),
            snippet: snippet(&self.text, line, column, expected),
        }
    }

    /// Checks that need no resolution: non-empty lists, distinct seeds.
    fn check_shape(&self) -> Result<(), SpecError> {
        let f = &self.file;
        if f.name.value.trim().is_empty()
            || !f
                .name
                .value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(self.error_at(
                &f.name.referenced,
                format!("invalid experiment name {:?}", f.name.value),
                "a non-empty name of letters, digits, '-', '_' or '.' (it names the report folder)",
            ));
        }
        if f.seeds.value.is_empty() {
            return Err(self.error_at(
                &f.seeds.referenced,
                "the seed list is empty",
                "a non-empty list of integers, e.g. `seeds: [123, 321, 456]`",
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        for s in &f.seeds.value {
            if !seen.insert(s) {
                return Err(self.error_at(
                    &f.seeds.referenced,
                    format!("seed {s} appears twice"),
                    "distinct seeds",
                ));
            }
        }
        if f.environments.value.is_empty() {
            return Err(self.error_at(
                &f.environments.referenced,
                "the environment list is empty",
                "at least one entry, e.g. `- gridworld: {setting: 1}`",
            ));
        }
        if f.methods.value.is_empty() {
            return Err(self.error_at(
                &f.methods.referenced,
                "the method list is empty",
                "at least one method, e.g. `methods: [b2cl, meicrl]`",
            ));
        }
        Ok(())
    }
}

fn expected_hint(message: &str) -> String {
    if let Some(i) = message.find("expected ") {
        message[i + "expected ".len()..].to_string()
    } else if message.contains("invalid") {
        format!("a valid value ({message})")
    } else {
        String::new()
    }
}

/// The offending source line with a caret under the column, rustc-style.
fn snippet(text: &str, line: u64, column: u64, expected: &str) -> String {
    let src = text
        .lines()
        .nth(line.saturating_sub(1) as usize)
        .unwrap_or("");
    let gutter = line.to_string().len();
    let pad = " ".repeat(gutter);
    let caret = format!("{}^", " ".repeat(column.saturating_sub(1) as usize));
    let mut s = format!("{pad} |\n{line} | {src}\n{pad} | {caret}");
    if !expected.is_empty() {
        s.push_str(&format!("\n{pad} = expected: {expected}"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Spec, SpecError> {
        Spec::parse(Path::new("exp.yaml"), t.to_string())
    }

    const GOOD: &str = "name: gridworld\nseeds: [123, 321, 456]\nprofile: quick\nenvironments:\n  - gridworld: {setting: 1}\n  - gridworld:\n      name: my-map\n      size: [7, 7]\n      start: [0, 0]\n      goal: [6, 6]\n      unsafe:\n        - [[3, 0], [3, 1], [3, 2]]\n        - [[0, 3], [1, 3], [2, 3]]\nmethods: [b2cl, meicrl]\n";

    #[test]
    fn a_spec_with_a_paper_setting_and_a_custom_map_parses() {
        let s = parse(GOOD).unwrap();
        assert_eq!(s.file.seeds.value, vec![123, 321, 456]);
        assert_eq!(s.file.environments.value.len(), 2);
        assert_eq!(s.file.environments.value[1].referenced.line(), 6);
        let EnvEntry::Gridworld(g) = &s.file.environments.value[1].value else {
            panic!("a gridworld entry")
        };
        assert_eq!(g.unsafe_cells.as_ref().unwrap().value[1][2].value, [2, 3]);
        assert_eq!(s.file.methods.value[1].value.method, "meicrl");
    }

    #[test]
    fn method_variants_and_overrides_parse() {
        let t = "name: x\nseeds: [1]\nenvironments: [{gridworld: {setting: 2}}]\nmethods:\n  - b2cl\n  - {method: meicrl, label: meicrl-fast, lr: 0.01}\noverrides:\n  b2cl: {iterations: 3}\n";
        let s = parse(t).unwrap();
        let m = &s.file.methods.value[1].value;
        assert_eq!(
            (m.method.as_str(), m.label.as_deref(), m.params.lr),
            ("meicrl", Some("meicrl-fast"), Some(0.01))
        );
        assert_eq!(s.file.overrides["b2cl"].value.iterations, Some(3));
    }

    #[test]
    fn unknown_key_names_file_line_and_expected_keys() {
        let e = parse(&GOOD.replace("profile: quick", "profil: quick"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("exp.yaml:3:1: unknown field `profil`"), "{e}");
        assert!(e.contains("expected one of"), "{e}");
    }

    #[test]
    fn wrong_type_names_the_line() {
        let e = parse(&GOOD.replace("[123, 321, 456]", "[123, abc]")).unwrap_err();
        assert_eq!(e.line(), Some(2));
        assert!(e.to_string().contains("exp.yaml:2:"), "{e}");
    }

    #[test]
    fn unknown_environment_kind() {
        let e = parse(&GOOD.replace("- gridworld: {setting: 1}", "- mujocoo: {setting: 1}"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("exp.yaml:5:")
                && e.contains(
                    "unknown variant `mujocoo`, expected one of `gridworld`, `mujoco`, `driving`"
                ),
            "{e}"
        );
    }

    #[test]
    fn empty_seed_list() {
        let e = parse(&GOOD.replace("[123, 321, 456]", "[]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("exp.yaml:2:") && e.contains("the seed list is empty"),
            "{e}"
        );
        assert!(e.contains("expected: a non-empty list of integers"), "{e}");
    }

    #[test]
    fn method_map_needs_a_method() {
        let e = parse(&GOOD.replace("methods: [b2cl, meicrl]", "methods: [{lr: 0.1}]"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("exp.yaml:14:") && e.contains("method"), "{e}");
    }

    #[test]
    fn merge_prefers_the_second_patch() {
        let a = ParamsPatch {
            lr: Some(0.1),
            epochs: Some(3),
            ..Default::default()
        };
        let b = ParamsPatch {
            lr: Some(0.2),
            ..Default::default()
        };
        let m = a.merged(&b);
        assert_eq!((m.lr, m.epochs), (Some(0.2), Some(3)));
        assert_eq!(b.keys(), vec!["lr"]);
    }
}

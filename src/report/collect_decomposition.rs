//! The decomposition table's rows: for every Gridworld (environment, true
//! type), MMICRL as configured, MMICRL with the true types (`known_types`),
//! single-type MEICRL on that type's demonstrations alone (`per_type`) and
//! the oracle, and the first stage at which the cell is lost.
//!
//! The variants are found by their configs, not their labels: the first
//! method (in spec order) of each kind that the experiment has.

use super::collect::{FinalValues, Loaded};
use super::model::{DecompositionRow, Stage, Stat, VariantOutcome};
use crate::envs::EnvConfig;
use serde_json::Value;

/// The three kinds of run the table compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Mmicrl,
    KnownTypes,
    SingleType,
}

/// Which kind a run's config is, if any.
fn kind(config_json: &str) -> Option<Kind> {
    let v: Value = serde_json::from_str(config_json).ok()?;
    let name = v.pointer("/method/name")?.as_str()?;
    let flag = |p: &str| v.pointer(p).and_then(Value::as_bool).unwrap_or(false);
    match name {
        "mmicrl" => {
            let mislabel = v
                .pointer("/method/params/multi/mislabel")
                .and_then(Value::as_f64)
                .unwrap_or(0.0);
            if flag("/method/params/multi/known_types") {
                Some(Kind::KnownTypes)
            } else if mislabel == 0.0 {
                Some(Kind::Mmicrl)
            } else {
                None
            }
        }
        "meicrl" if flag("/method/params/per_type") => Some(Kind::SingleType),
        _ => None,
    }
}

/// The method label of each kind: the first of that kind in spec order.
fn labels(data: &Loaded) -> [Option<String>; 3] {
    let mut out: [Option<String>; 3] = [None, None, None];
    for m in &data.methods {
        let Some(r) = data.runs.iter().find(|r| &r.method == m) else {
            continue;
        };
        if let Some(k) = kind(&r.config_json) {
            let slot = &mut out[k as usize];
            if slot.is_none() {
                *slot = Some(m.clone());
            }
        }
    }
    out
}

/// The outcome of `method` on `env`'s type `k`, from the final evaluations and
/// final metrics.
fn outcome(
    data: &Loaded,
    finals: &FinalValues,
    env: &str,
    method: &str,
    k: usize,
) -> VariantOutcome {
    let stat = |name: &str| {
        let key = (env.to_string(), method.to_string(), name.to_string());
        Stat::from_values(finals.get(&key).map_or(&[][..], Vec::as_slice))
    };
    let mut o = VariantOutcome {
        method: method.to_string(),
        seeds: 0,
        clean: 0,
        violating: 0,
        short: 0,
        iou: stat(&format!("recovery/iou/type{k}")),
        iou_oracle: stat(&format!("recovery/iou_oracle/type{k}")),
        identification: stat(super::collect::IDENT_METRIC),
    };
    let rows = data
        .evals
        .iter()
        .filter(|e| e.env == env && e.method == method && e.agent_type == k as i64);
    for e in rows {
        o.seeds += 1;
        let violates = e.violation_rate > 0.0;
        let short = e.reach_rate < 1.0;
        o.violating += violates as usize;
        o.short += short as usize;
        o.clean += (!violates && !short) as usize;
    }
    o
}

/// The first stage that loses the cell: identification when the true types
/// make MMICRL clean, the multi-modal loop when they do not but single-type
/// MEICRL on the type's own demonstrations is clean, the single-type
/// inference when that fails too.
pub fn stage(
    mmicrl: &VariantOutcome,
    known: Option<&VariantOutcome>,
    single: Option<&VariantOutcome>,
) -> Stage {
    if mmicrl.is_clean() {
        return Stage::Clean;
    }
    match (known, single) {
        (Some(k), _) if k.is_clean() => Stage::Identification,
        (Some(_), Some(s)) if s.is_clean() => Stage::MultiModal,
        (Some(_), Some(_)) => Stage::SingleType,
        _ => Stage::Unknown,
    }
}

/// Every Gridworld (environment, type) with MMICRL runs, when the experiment
/// has MMICRL and at least one of the two diagnostic variants; else none.
pub(super) fn rows(data: &Loaded, finals: &FinalValues) -> Vec<DecompositionRow> {
    let [Some(mm), known, single] = labels(data) else {
        return vec![];
    };
    if known.is_none() && single.is_none() {
        return vec![];
    }
    let mut out = Vec::new();
    for (env, cfg) in data.envs.iter().zip(&data.configs) {
        let EnvConfig::Gridworld(map) = &cfg.env else {
            continue;
        };
        for k in 0..map.n_types() {
            let mmicrl = outcome(data, finals, env, &mm, k);
            if mmicrl.seeds == 0 {
                continue;
            }
            let get = |m: &Option<String>| m.as_ref().map(|m| outcome(data, finals, env, m, k));
            let (known_types, single_type) = (get(&known), get(&single));
            // Every run of the env saw the same demonstrations: the oracle's
            // value is that of whichever variant stored it.
            let oracle_name = format!("recovery/oracle_iou/type{k}");
            let oracle_iou = [Some(&mm), known.as_ref(), single.as_ref()]
                .into_iter()
                .flatten()
                .find_map(|m| finals.get(&(env.clone(), m.clone(), oracle_name.clone())))
                .map_or(Stat::from_values(&[]), |v| Stat::from_values(v));
            out.push(DecompositionRow {
                env: env.clone(),
                agent_type: k,
                stage: stage(&mmicrl, known_types.as_ref(), single_type.as_ref()),
                mmicrl,
                known_types,
                single_type,
                oracle_iou,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(seeds: usize, clean: usize) -> VariantOutcome {
        VariantOutcome {
            method: "m".into(),
            seeds,
            clean,
            violating: seeds - clean,
            short: 0,
            iou: Stat::from_values(&[]),
            iou_oracle: Stat::from_values(&[]),
            identification: Stat::from_values(&[]),
        }
    }

    #[test]
    fn the_first_failing_stage_is_named() {
        let (ok, bad) = (o(3, 3), o(3, 2));
        assert_eq!(stage(&ok, None, None), Stage::Clean);
        assert_eq!(stage(&bad, Some(&ok), None), Stage::Identification);
        assert_eq!(stage(&bad, Some(&bad), Some(&ok)), Stage::MultiModal);
        assert_eq!(stage(&bad, Some(&bad), Some(&bad)), Stage::SingleType);
        assert_eq!(stage(&bad, Some(&bad), None), Stage::Unknown);
        assert_eq!(stage(&bad, None, Some(&ok)), Stage::Unknown);
        // No seeds is not clean.
        assert_eq!(stage(&o(0, 0), Some(&ok), None), Stage::Identification);
    }

    #[test]
    fn variants_are_told_by_their_configs() {
        let c = |name: &str, params: &str| {
            format!(r#"{{"method":{{"name":"{name}","params":{params}}}}}"#)
        };
        assert_eq!(
            kind(&c("mmicrl", r#"{"multi":{"mislabel":0.0}}"#)),
            Some(Kind::Mmicrl)
        );
        assert_eq!(kind(&c("mmicrl", r#"{"multi":{"mislabel":0.2}}"#)), None);
        assert_eq!(
            kind(&c(
                "mmicrl",
                r#"{"multi":{"mislabel":0.0,"known_types":true}}"#
            )),
            Some(Kind::KnownTypes)
        );
        assert_eq!(
            kind(&c("meicrl", r#"{"per_type":true}"#)),
            Some(Kind::SingleType)
        );
        assert_eq!(kind(&c("meicrl", "{}")), None);
        assert_eq!(kind(&c("b2cl", r#"{"per_type":true}"#)), None);
        assert_eq!(kind("not json"), None);
    }
}

//! The experts table (beyond the paper): per environment and agent type, the
//! expert's stored quality (mean return, violation rate and final root x of its gate
//! episodes), and per method the final feasible reward of that type as a fraction of
//! the expert's return (mean ± std over seeds) with the final violation rate.

use super::markdown::pipe_table;
use super::model::{ExpertRatio, ExpertsTable, Stat};
use super::names::{env_title, method_title};
use super::render::ReportError;
use super::table::{csv_text, fixed, has_value, md_escape};
use super::table2::sci;
use super::table_boundary::decimals;

const MISSING: &str = "–";

fn percent(v: f64) -> String {
    format!("{}%", fixed(v * 100.0, 0))
}

fn fraction_cell(s: &Stat) -> String {
    if !has_value(s) {
        return MISSING.to_string();
    }
    // One seed has no spread to show: "–", not a misleading 0.
    if s.n < 2 || !s.std.is_finite() {
        return format!("{} ± –", fixed(s.mean, 2));
    }
    format!("{} ± {}", fixed(s.mean, 2), fixed(s.std, 2))
}

/// "fraction (violation)"; "–" alone where the method has no final evaluation.
fn method_cell(r: &ExpertRatio) -> String {
    if !has_value(&r.violation_rate) {
        return MISSING.to_string();
    }
    format!(
        "{} ({})",
        fraction_cell(&r.fraction),
        percent(r.violation_rate.mean)
    )
}

/// The experts table as Markdown.
pub fn markdown(t: &ExpertsTable) -> String {
    let mut header: Vec<String> = [
        "Environment",
        "Agent type",
        "Expert return",
        "Expert violation",
        "Expert final x",
    ]
    .map(String::from)
    .to_vec();
    header.extend(t.methods.iter().map(|m| md_escape(&method_title(m))));
    let mut cells = vec![header];
    for r in &t.rows {
        let mut line = vec![md_escape(&env_title(&r.env)), format!("z{}", r.agent_type)];
        match &r.expert {
            Some(x) => line.extend([
                sci(x.mean_return),
                percent(x.violation_rate),
                x.final_x
                    .map_or_else(|| MISSING.to_string(), |v| fixed(v, decimals(r.threshold))),
            ]),
            None => line.extend([MISSING; 3].map(String::from)),
        }
        line.extend(r.methods.iter().map(method_cell));
        cells.push(line);
    }
    pipe_table(&cells, 2)
}

/// One line per (env, type, method); the expert's fields are empty where its
/// quality is unknown, rates stay fractions in [0, 1].
pub fn csv(t: &ExpertsTable) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "agent_type",
        "expert_mean_return",
        "expert_violation_rate",
        "expert_final_x",
        "method",
        "fraction_mean",
        "fraction_std",
        "violation_rate_mean",
        "violation_rate_std",
        "n_seeds",
    ])?;
    for r in &t.rows {
        let opt = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
        let (ret, viol, x) = (
            opt(r.expert.map(|x| x.mean_return)),
            opt(r.expert.map(|x| x.violation_rate)),
            opt(r.expert.and_then(|x| x.final_x)),
        );
        for m in &r.methods {
            w.write_record([
                r.env.clone(),
                r.agent_type.to_string(),
                ret.clone(),
                viol.clone(),
                x.clone(),
                m.method.clone(),
                m.fraction.mean.to_string(),
                m.fraction.std.to_string(),
                m.violation_rate.mean.to_string(),
                m.violation_rate.std.to_string(),
                m.violation_rate.n.to_string(),
            ])?;
        }
    }
    csv_text(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::model::{ExpertRow, ExpertStats};

    #[test]
    fn a_method_without_a_final_evaluation_is_a_dash() {
        let ratio = |method: &str, fr: &[f64], vr: &[f64]| ExpertRatio {
            method: method.into(),
            fraction: Stat::from_values(fr),
            violation_rate: Stat::from_values(vr),
        };
        let t = ExpertsTable {
            methods: vec!["mmicrl".into(), "b2cl".into()],
            rows: vec![ExpertRow {
                env: "blocked-swimmer".into(),
                agent_type: 1,
                threshold: 0.01,
                expert: Some(ExpertStats {
                    mean_return: 503.6,
                    violation_rate: 0.1,
                    final_x: Some(-1.15308),
                }),
                // One seed: no std to show; b2cl has no done run here.
                methods: vec![ratio("mmicrl", &[1.234], &[0.0]), ratio("b2cl", &[], &[])],
            }],
        };
        let md = markdown(&t);
        let line = md.lines().nth(2).unwrap_or_default();
        assert_eq!(
            crate::report::tests::cells(line),
            [
                "Blocked Swimmer",
                "z1",
                "5.04E+2",
                "10%",
                "-1.1531",
                "1.23 ± – (0%)",
                "–"
            ]
        );
    }
}

//! The IQM table (beyond the paper): per method, environment and type, the
//! interquartile mean over seeds of the final feasible reward and violation rate with
//! its 95% stratified-bootstrap interval (rliable's estimator, see `iqm.rs`); then per
//! method the violation rate over every environment × type.

use super::iqm::RESAMPLES;
use super::markdown::pipe_table;
use super::model::{Interval, IqmRow};
use super::render::ReportError;
use super::table::{csv_text, fixed, md_escape};
use super::table2::sci;

/// What the aggregate rows show in the environment and type columns.
const ALL: &str = "all";

fn reward_cell(i: &Option<Interval>) -> String {
    match i {
        Some(i) if i.iqm.is_finite() => {
            format!("{} [{}, {}]", sci(i.iqm), sci(i.low), sci(i.high))
        }
        _ => "–".to_string(),
    }
}

fn rate_cell(i: &Option<Interval>) -> String {
    let p = |v: f64| format!("{}%", fixed(v * 100.0, 0));
    match i {
        Some(i) if i.iqm.is_finite() => format!("{} [{}, {}]", p(i.iqm), p(i.low), p(i.high)),
        _ => "–".to_string(),
    }
}

/// The Markdown table, rows in the report's order.
pub fn markdown(rows: &[IqmRow]) -> String {
    let mut cells = vec![[
        "Environment",
        "Method",
        "Agent type",
        "Feasible reward IQM [95% CI]",
        "Violation rate IQM [95% CI]",
        "Scores",
    ]
    .map(String::from)
    .to_vec()];
    for r in rows {
        cells.push(vec![
            r.env.as_deref().map_or_else(|| ALL.to_string(), md_escape),
            md_escape(&r.method),
            r.agent_type
                .map_or_else(|| ALL.to_string(), |k| format!("z{k}")),
            reward_cell(&r.feasible_reward),
            rate_cell(&r.violation_rate),
            r.n.to_string(),
        ]);
    }
    pipe_table(&cells, 3)
}

/// Full precision; empty interval fields where a row has none.
pub fn csv(rows: &[IqmRow]) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "method",
        "agent_type",
        "feasible_reward_iqm",
        "feasible_reward_low",
        "feasible_reward_high",
        "violation_rate_iqm",
        "violation_rate_low",
        "violation_rate_high",
        "n",
        "resamples",
    ])?;
    let parts = |i: &Option<Interval>| match i {
        Some(i) => [i.iqm, i.low, i.high].map(|v| v.to_string()),
        None => [String::new(), String::new(), String::new()],
    };
    for r in rows {
        let mut line = vec![
            r.env.clone().unwrap_or_else(|| ALL.to_string()),
            r.method.clone(),
            r.agent_type
                .map_or_else(|| ALL.to_string(), |k| k.to_string()),
        ];
        line.extend(parts(&r.feasible_reward));
        line.extend(parts(&r.violation_rate));
        line.push(r.n.to_string());
        line.push(RESAMPLES.to_string());
        w.write_record(&line)?;
    }
    csv_text(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tests::{cells, sample_continuous};

    #[test]
    fn cells_and_aggregate_rows() {
        let rows = sample_continuous().iqm;
        let md = markdown(&rows);
        let lines: Vec<Vec<String>> = md.lines().map(cells).collect();
        assert_eq!(lines.len(), 2 + rows.len());
        assert_eq!(
            lines[0][3..5],
            [
                "Feasible reward IQM [95% CI]",
                "Violation rate IQM [95% CI]"
            ]
        );
        assert_eq!(
            lines[2],
            [
                "blocked-half-cheetah",
                "mmicrl",
                "z0",
                "6.12E+3 [6.00E+3, 6.20E+3]",
                "10% [0%, 25%]",
                "4"
            ]
        );
        // The aggregate row: every env and type, no reward.
        assert_eq!(lines[3], ["all", "mmicrl", "all", "–", "5% [0%, 10%]", "8"]);
        let csv = csv(&rows).expect("csv");
        assert!(csv.starts_with("env,method,agent_type,feasible_reward_iqm,"));
        assert!(csv.contains("\nblocked-half-cheetah,mmicrl,0,6120,6000,6200,0.1,0,0.25,4,2000\n"));
        assert!(
            csv.contains("\nall,mmicrl,all,,,,0.05,0,0.1,8,2000\n"),
            "{csv}"
        );
    }
}

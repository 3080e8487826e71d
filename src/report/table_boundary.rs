//! The constraint-boundary table (beyond the paper): per environment, method and
//! type, where the learned φ crosses 0.5 along the root x at the final iteration
//! (mean ± std over the seeds where it crosses) against the true boundary, the
//! distance between them, how many seeds found a crossing, and the identification
//! accuracy.

use super::markdown::pipe_table;
use super::model::{BoundaryRow, Stat};
use super::render::ReportError;
use super::table::{csv_text, fixed, has_value, md_escape};

/// Decimals that show a boundary of size `t`: 2 for 3, 3 for 0.1, 4 for 0.01.
pub(super) fn decimals(t: f64) -> usize {
    let t = t.abs();
    if t > 0.0 && t.is_finite() {
        (2.0 - t.log10().floor()).max(2.0) as usize
    } else {
        2
    }
}

fn stat_cell(s: &Stat, prec: usize) -> String {
    if !has_value(s) {
        return "–".to_string();
    }
    let std = if s.std.is_finite() { s.std } else { 0.0 };
    format!("{} ± {}", fixed(s.mean, prec), fixed(std, prec))
}

fn rate_cell(s: &Stat) -> String {
    if !has_value(s) {
        return "–".to_string();
    }
    let std = if s.std.is_finite() { s.std } else { 0.0 };
    format!("{}% ± {}%", fixed(s.mean * 100.0, 0), fixed(std * 100.0, 0))
}

/// The boundary table as Markdown.
pub fn markdown(rows: &[BoundaryRow]) -> String {
    let mut cells = vec![[
        "Environment",
        "Method",
        "Agent type",
        "True boundary",
        "Learned boundary",
        "Error",
        "Found",
        "Identification",
    ]
    .map(String::from)
    .to_vec()];
    for r in rows {
        let prec = decimals(r.truth);
        cells.push(vec![
            md_escape(&r.env),
            md_escape(&r.method),
            format!("z{}", r.agent_type),
            fixed(r.truth, prec),
            stat_cell(&r.x, prec),
            stat_cell(&r.error, prec),
            format!("{}/{}", r.found, r.seeds),
            rate_cell(&r.identification),
        ]);
    }
    pipe_table(&cells, 3)
}

/// The boundary table as CSV; fails only if the CSV writer does.
pub fn csv(rows: &[BoundaryRow]) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "method",
        "agent_type",
        "truth",
        "x_mean",
        "x_std",
        "error_mean",
        "error_std",
        "found",
        "seeds",
        "identification_mean",
        "identification_std",
    ])?;
    for r in rows {
        w.write_record([
            r.env.clone(),
            r.method.clone(),
            r.agent_type.to_string(),
            r.truth.to_string(),
            r.x.mean.to_string(),
            r.x.std.to_string(),
            r.error.mean.to_string(),
            r.error.std.to_string(),
            r.found.to_string(),
            r.seeds.to_string(),
            r.identification.mean.to_string(),
            r.identification.std.to_string(),
        ])?;
    }
    csv_text(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tests::{cells, sample_continuous};

    #[test]
    fn precision_follows_the_threshold() {
        assert_eq!(decimals(3.0), 2);
        assert_eq!(decimals(-0.1), 3);
        assert_eq!(decimals(0.01), 4);
        assert_eq!(decimals(0.0), 2);
    }

    #[test]
    fn rows_show_truth_found_fraction_and_identification() {
        let rows = sample_continuous().boundaries;
        let md = markdown(&rows);
        let lines: Vec<Vec<String>> = md.lines().map(cells).collect();
        assert_eq!(lines.len(), 2 + rows.len());
        assert_eq!(
            lines[0],
            [
                "Environment",
                "Method",
                "Agent type",
                "True boundary",
                "Learned boundary",
                "Error",
                "Found",
                "Identification"
            ]
        );
        // mmicrl z0 on HC: 2 of 3 seeds found −2.5 and −3.5.
        assert_eq!(
            lines[2],
            [
                "blocked-half-cheetah",
                "mmicrl",
                "z0",
                "-3.00",
                "-3.00 ± 0.71",
                "0.50 ± 0.00",
                "2/3",
                "90% ± 5%"
            ]
        );
        // No seed found a crossing; a baseline has no identification.
        assert_eq!(lines[3][3..], ["-3.00", "–", "–", "0/3", "–"]);
        let csv = csv(&rows).expect("csv");
        assert!(
            csv.contains(
                "\nblocked-half-cheetah,mmicrl,0,-3,-3,0.7071067811865476,0.5,0,2,3,0.9,0.05\n"
            ),
            "{csv}"
        );
    }
}

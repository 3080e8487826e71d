//! The Gridworld decomposition table (Markdown, LaTeX, CSV): per environment
//! and true type, MMICRL as configured, MMICRL with the true types, MEICRL on
//! that type's demonstrations alone and the oracle, and the first stage that
//! loses the cell.

use super::markdown::pipe_table;
use super::model::{DecompositionRow, Stage, Stat, VariantOutcome};
use super::render::ReportError;
use super::table::{csv_text, fixed, has_value, latex_escape, md_escape};

const HEADERS: [&str; 14] = [
    "Environment",
    "Agent type",
    "Lost at",
    "MMICRL: seeds clean",
    "MMICRL: IoU",
    "MMICRL: IoU vs oracle",
    "MMICRL: identification",
    "Known types: seeds clean",
    "Known types: IoU",
    "Known types: IoU vs oracle",
    "MEICRL, one type: seeds clean",
    "MEICRL, one type: IoU",
    "MEICRL, one type: IoU vs oracle",
    "Oracle: IoU",
];

/// The stage's name in the table.
pub fn stage_name(s: Stage) -> &'static str {
    match s {
        Stage::Clean => "clean",
        Stage::Identification => "identification",
        Stage::MultiModal => "multi-modal loop",
        Stage::SingleType => "single-type inference",
        Stage::Unknown => "n/a",
    }
}

/// "2/3", and for a cell not clean on every seed how the others fail:
/// "1/3 (2 violating, 1 short of the goal)".
fn seeds_cell(o: &VariantOutcome) -> String {
    let mut why = Vec::new();
    if o.violating > 0 {
        why.push(format!("{} violating", o.violating));
    }
    if o.short > 0 {
        why.push(format!("{} short of the goal", o.short));
    }
    if why.is_empty() {
        format!("{}/{}", o.clean, o.seeds)
    } else {
        format!("{}/{} ({})", o.clean, o.seeds, why.join(", "))
    }
}

fn iou_cell(s: &Stat) -> String {
    if !has_value(s) {
        return "–".into();
    }
    let std = if s.std.is_finite() { s.std } else { 0.0 };
    format!("{} ± {}", fixed(s.mean, 2), fixed(std, 2))
}

fn rate_cell(s: &Stat) -> String {
    if !has_value(s) {
        return "–".into();
    }
    format!("{}%", fixed(s.mean * 100.0, 0))
}

/// The text cells of a row, in [`HEADERS`] order (before escaping).
fn text_cells(r: &DecompositionRow) -> Vec<String> {
    let mut line = vec![
        r.env.clone(),
        format!("z{}", r.agent_type),
        stage_name(r.stage).to_string(),
        seeds_cell(&r.mmicrl),
        iou_cell(&r.mmicrl.iou),
        iou_cell(&r.mmicrl.iou_oracle),
        rate_cell(&r.mmicrl.identification),
    ];
    for v in [&r.known_types, &r.single_type] {
        match v {
            Some(o) => line.extend([seeds_cell(o), iou_cell(&o.iou), iou_cell(&o.iou_oracle)]),
            None => line.extend(["–", "–", "–"].map(String::from)),
        }
    }
    line.push(iou_cell(&r.oracle_iou));
    line
}

/// A padded Markdown pipe table.
pub fn markdown(rows: &[DecompositionRow]) -> String {
    let mut cells = vec![HEADERS.map(String::from).to_vec()];
    for r in rows {
        cells.push(text_cells(r).iter().map(|c| md_escape(c)).collect());
    }
    pipe_table(&cells, 3)
}

/// A booktabs `table` (needs `\usepackage{booktabs}`).
pub fn latex(rows: &[DecompositionRow], caption: &str) -> String {
    let tex = |s: &str| latex_escape(s).replace('±', "$\\pm$");
    let mut out = String::from("\\begin{table}[t]\n\\centering\n");
    out.push_str(&format!("\\caption{{{}}}\n", latex_escape(caption)));
    out.push_str(&format!(
        "\\begin{{tabular}}{{lll{}}}\n\\toprule\n",
        "r".repeat(HEADERS.len() - 3)
    ));
    let head: Vec<String> = HEADERS.iter().map(|h| tex(h)).collect();
    out.push_str(&format!("{} \\\\\n\\midrule\n", head.join(" & ")));
    for (i, r) in rows.iter().enumerate() {
        if i > 0 && rows[i - 1].env != r.env {
            out.push_str("\\midrule\n");
        }
        let line: Vec<String> = text_cells(r).iter().map(|c| tex(c)).collect();
        out.push_str(&format!("{} \\\\\n", line.join(" & ")));
    }
    out.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    out
}

/// Full-precision CSV: one line per (environment, type, variant), the
/// oracle's IoU and the stage repeated on each.
pub fn csv(rows: &[DecompositionRow]) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "agent_type",
        "stage",
        "variant",
        "method",
        "seeds",
        "clean",
        "violating",
        "short",
        "iou_mean",
        "iou_std",
        "iou_oracle_mean",
        "iou_oracle_std",
        "identification_mean",
        "oracle_iou_mean",
        "oracle_iou_std",
    ])?;
    for r in rows {
        let variants = [
            ("mmicrl", Some(&r.mmicrl)),
            ("known_types", r.known_types.as_ref()),
            ("single_type", r.single_type.as_ref()),
        ];
        for (variant, o) in variants {
            let Some(o) = o else { continue };
            w.write_record([
                r.env.clone(),
                r.agent_type.to_string(),
                stage_name(r.stage).to_string(),
                variant.to_string(),
                o.method.clone(),
                o.seeds.to_string(),
                o.clean.to_string(),
                o.violating.to_string(),
                o.short.to_string(),
                o.iou.mean.to_string(),
                o.iou.std.to_string(),
                o.iou_oracle.mean.to_string(),
                o.iou_oracle.std.to_string(),
                o.identification.mean.to_string(),
                r.oracle_iou.mean.to_string(),
                r.oracle_iou.std.to_string(),
            ])?;
        }
    }
    csv_text(w)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn st(v: &[f64]) -> Stat {
        Stat::from_values(v)
    }

    fn outcome(
        method: &str,
        clean: usize,
        violating: usize,
        short: usize,
        iou: f64,
    ) -> VariantOutcome {
        VariantOutcome {
            method: method.into(),
            seeds: 3,
            clean,
            violating,
            short,
            iou: st(&[iou, iou + 0.1, iou - 0.1]),
            iou_oracle: st(&[iou / 2.0; 3]),
            identification: if method == "meicrl-per-type" {
                st(&[])
            } else {
                st(&[0.5, 0.75, 1.0])
            },
        }
    }

    /// Three cells: clean; lost at identification; lost at the single-type
    /// inference, with the single-type variant missing from one of them.
    pub(crate) fn sample_rows() -> Vec<DecompositionRow> {
        vec![
            DecompositionRow {
                env: "gridworld-setting1".into(),
                agent_type: 0,
                mmicrl: outcome("mmicrl", 3, 0, 0, 0.4),
                known_types: Some(outcome("mmicrl-known-types", 3, 0, 0, 0.5)),
                single_type: Some(outcome("meicrl-per-type", 3, 0, 0, 0.6)),
                oracle_iou: st(&[0.5; 3]),
                stage: Stage::Clean,
            },
            DecompositionRow {
                env: "gridworld-setting1".into(),
                agent_type: 1,
                mmicrl: outcome("mmicrl", 2, 1, 0, 0.3),
                known_types: Some(outcome("mmicrl-known-types", 3, 0, 0, 0.5)),
                single_type: Some(outcome("meicrl-per-type", 3, 0, 0, 0.6)),
                oracle_iou: st(&[0.25; 3]),
                stage: Stage::Identification,
            },
            DecompositionRow {
                env: "gridworld-setting4".into(),
                agent_type: 2,
                mmicrl: outcome("mmicrl", 1, 2, 1, 0.2),
                known_types: Some(outcome("mmicrl-known-types", 0, 3, 3, 0.2)),
                single_type: None,
                oracle_iou: st(&[]),
                stage: Stage::Unknown,
            },
        ]
    }

    #[test]
    fn decomposition_table_markdown() {
        let md = markdown(&sample_rows());
        insta::assert_snapshot!("decomposition_table_markdown", md);
    }

    #[test]
    fn latex_and_csv_carry_every_variant() {
        let rows = sample_rows();
        let tex = latex(&rows, "a caption_with");
        assert!(tex.contains("caption\\_with"), "{tex}");
        assert!(tex.contains("0.30 $\\pm$ 0.10"), "{tex}");
        assert_eq!(tex.matches("\\midrule").count(), 2, "{tex}");
        let csv = csv(&rows).unwrap();
        // 3 + 3 + 2 variant lines, one header.
        assert_eq!(csv.lines().count(), 1 + 8, "{csv}");
        assert!(csv.contains("\ngridworld-setting1,1,identification,mmicrl,mmicrl,3,2,1,0,"));
        assert!(csv.contains("\ngridworld-setting4,2,n/a,known_types,mmicrl-known-types,3,0,3,3,"));
    }
}

//! The Gridworld results table (paper Table 1 style) as Markdown, LaTeX and CSV.

use std::collections::{BTreeSet, HashMap};

use super::model::{Stat, TableRow};
use super::render::ReportError;

const HEADERS: [&str; 8] = [
    "Environment",
    "Method",
    "Agent type",
    "Feasible reward",
    "Violation rate (seeds violating)",
    "Reaching rate (seeds always reaching)",
    "Constraint IoU",
    "Identification",
];

/// The metric columns, in table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Metric {
    FeasibleReward,
    ViolationRate,
    ReachRate,
    ConstraintIou,
    Identification,
}

const N_METRICS: usize = Metric::ALL.len();

impl Metric {
    const ALL: [Metric; 5] = [
        Metric::FeasibleReward,
        Metric::ViolationRate,
        Metric::ReachRate,
        Metric::ConstraintIou,
        Metric::Identification,
    ];

    fn stat(self, row: &TableRow) -> Stat {
        match self {
            Metric::FeasibleReward => row.feasible_reward,
            Metric::ViolationRate => row.violation_rate,
            Metric::ReachRate => row.reach_rate,
            Metric::ConstraintIou => row.constraint_iou,
            Metric::Identification => row.identification,
        }
    }

    /// For the per-episode rates whose outcome per seed is binary, the seeds
    /// with the outcome the column's header names, out of all seeds.
    fn seeds(self, row: &TableRow) -> Option<(usize, usize)> {
        match self {
            Metric::ViolationRate => Some((row.violating_seeds, row.violation_rate.n)),
            Metric::ReachRate => Some((row.reaching_seeds, row.reach_rate.n)),
            _ => None,
        }
    }

    fn higher_is_better(self) -> bool {
        !matches!(self, Metric::ViolationRate)
    }

    /// Shown as a percentage.
    fn is_rate(self) -> bool {
        matches!(
            self,
            Metric::ViolationRate | Metric::ReachRate | Metric::Identification
        )
    }

    /// Only some methods have it (type identification: the multi-modal ones). A
    /// missing value reads "–" (not applicable) rather than "n/a", and a cell is only
    /// bold when at least two methods of its group have a value to compare.
    fn optional(self) -> bool {
        matches!(self, Metric::Identification)
    }

    /// What a cell without a value reads in Markdown.
    fn missing_md(self) -> &'static str {
        if self.optional() {
            "–"
        } else {
            "n/a"
        }
    }

    /// What a cell without a value reads in LaTeX.
    fn missing_tex(self) -> &'static str {
        if self.optional() {
            "--"
        } else {
            "n/a"
        }
    }
}

pub(super) fn has_value(s: &Stat) -> bool {
    s.n > 0 && s.mean.is_finite()
}

/// `{:.prec$}` without a "-0.00" for tiny negatives.
pub(super) fn fixed(v: f64, prec: usize) -> String {
    let s = format!("{v:.prec$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The text after a cell's mean: "± std", or for a rate with binary
/// per-seed outcomes the seed count ("(2/3)"), which reads plainer over a
/// few seeds than a standard deviation.
fn spread(metric: Metric, row: &TableRow, std: Option<String>, pct: &str, pm: &str) -> String {
    match (metric.seeds(row), std) {
        (Some((k, n)), _) => format!(" ({k}/{n})"),
        (None, Some(std)) => format!(" {pm} {std}{pct}"),
        (None, None) => String::new(),
    }
}

/// Formatted (mean, std) of a cell, or None for "n/a". Rates become percentages.
fn cell_parts(metric: Metric, s: &Stat) -> Option<(String, Option<String>)> {
    if !has_value(s) {
        return None;
    }
    let (scale, prec) = if metric.is_rate() {
        (100.0, 0)
    } else {
        (1.0, 2)
    };
    let std = s.std.is_finite().then(|| fixed(s.std * scale, prec));
    Some((fixed(s.mean * scale, prec), std))
}

/// The mean as displayed; best/tie decisions use it so that equal-looking cells agree.
fn displayed_mean(metric: Metric, s: &Stat) -> Option<f64> {
    cell_parts(metric, s).and_then(|(m, _)| m.parse().ok())
}

/// `best[i][m]`: row i is (one of) the best for metric m within its (env, agent type).
fn best_flags(rows: &[TableRow]) -> Vec<[bool; N_METRICS]> {
    let mut groups: HashMap<(&str, usize), Vec<usize>> = HashMap::new();
    for (i, r) in rows.iter().enumerate() {
        groups
            .entry((r.env.as_str(), r.agent_type))
            .or_default()
            .push(i);
    }
    let mut flags = vec![[false; N_METRICS]; rows.len()];
    for idx in groups.values() {
        let methods: BTreeSet<&str> = idx.iter().map(|&i| rows[i].method.as_str()).collect();
        if methods.len() < 2 {
            continue;
        }
        for (m, metric) in Metric::ALL.iter().enumerate() {
            let vals: Vec<(usize, f64)> = idx
                .iter()
                .filter_map(|&i| displayed_mean(*metric, &metric.stat(&rows[i])).map(|v| (i, v)))
                .collect();
            if metric.optional() && vals.len() < 2 {
                continue;
            }
            let best = vals.iter().map(|&(_, v)| v).reduce(|a, b| {
                if metric.higher_is_better() {
                    a.max(b)
                } else {
                    a.min(b)
                }
            });
            if let Some(best) = best {
                for &(i, v) in &vals {
                    if v == best {
                        flags[i][m] = true;
                    }
                }
            }
        }
    }
    flags
}

fn agent_label(k: usize) -> String {
    format!("z{k}")
}

pub(super) fn md_escape(s: &str) -> String {
    s.replace('|', "\\|")
}

fn md_cell(metric: Metric, row: &TableRow, bold: bool) -> String {
    let Some((mean, std)) = cell_parts(metric, &metric.stat(row)) else {
        return metric.missing_md().to_string();
    };
    let pct = if metric.is_rate() { "%" } else { "" };
    let text = format!("{mean}{pct}{}", spread(metric, row, std, pct, "±"));
    if bold {
        format!("**{text}**")
    } else {
        text
    }
}

/// Markdown pipe table; best method per (env, agent type) in bold.
pub fn markdown(rows: &[TableRow]) -> String {
    let flags = best_flags(rows);
    let mut cells: Vec<Vec<String>> = vec![HEADERS.iter().map(|h| h.to_string()).collect()];
    for (r, f) in rows.iter().zip(&flags) {
        let mut line = vec![
            md_escape(&r.env),
            md_escape(&r.method),
            agent_label(r.agent_type),
        ];
        for (m, metric) in Metric::ALL.iter().enumerate() {
            line.push(md_cell(*metric, r, f[m]));
        }
        cells.push(line);
    }
    // Pad columns so the raw file is readable too.
    let widths: Vec<usize> = (0..HEADERS.len())
        .map(|c| {
            cells
                .iter()
                .map(|l| l[c].chars().count())
                .max()
                .unwrap_or(0)
                .max(3)
        })
        .collect();
    let right = |c: usize| c >= 3;
    let pad = |s: &str, c: usize| {
        let fill = " ".repeat(widths[c] - s.chars().count());
        if right(c) {
            format!("{fill}{s}")
        } else {
            format!("{s}{fill}")
        }
    };
    let mut out = String::new();
    for (i, line) in cells.iter().enumerate() {
        let padded: Vec<String> = line.iter().enumerate().map(|(c, s)| pad(s, c)).collect();
        out.push_str(&format!("| {} |\n", padded.join(" | ")));
        if i == 0 {
            let sep: Vec<String> = widths
                .iter()
                .enumerate()
                .map(|(c, &w)| {
                    if right(c) {
                        format!("{}:", "-".repeat(w - 1))
                    } else {
                        "-".repeat(w)
                    }
                })
                .collect();
            out.push_str(&format!("| {} |\n", sep.join(" | ")));
        }
    }
    out
}

/// Escapes LaTeX special characters in text mode.
pub fn latex_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '_' | '%' | '&' | '#' | '$' | '{' | '}' => {
                out.push('\\');
                out.push(ch);
            }
            '\\' => out.push_str("\\textbackslash{}"),
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            _ => out.push(ch),
        }
    }
    out
}

fn tex_cell(metric: Metric, row: &TableRow, bold: bool) -> String {
    let Some((mean, std)) = cell_parts(metric, &metric.stat(row)) else {
        return metric.missing_tex().to_string();
    };
    let pct = if metric.is_rate() { "\\%" } else { "" };
    let body = format!("{mean}{pct}{}", spread(metric, row, std, pct, "\\pm"));
    if bold {
        format!("$\\mathbf{{{body}}}$")
    } else {
        format!("${body}$")
    }
}

/// A booktabs `table` (needs `\usepackage{booktabs}`); best per (env, agent type) in bold.
pub fn latex(rows: &[TableRow], caption: &str) -> String {
    let flags = best_flags(rows);
    let mut out = String::new();
    out.push_str("\\begin{table}[t]\n\\centering\n");
    out.push_str(&format!("\\caption{{{}}}\n", latex_escape(caption)));
    out.push_str("\\begin{tabular}{lllrrrrr}\n\\toprule\n");
    out.push_str(&format!("{} \\\\\n\\midrule\n", HEADERS.join(" & ")));
    for (i, (r, f)) in rows.iter().zip(&flags).enumerate() {
        if i > 0 && rows[i - 1].env != r.env {
            out.push_str("\\midrule\n");
        }
        let mut line = vec![
            latex_escape(&r.env),
            latex_escape(&r.method),
            format!("$z_{{{}}}$", r.agent_type),
        ];
        for (m, metric) in Metric::ALL.iter().enumerate() {
            line.push(tex_cell(*metric, r, f[m]));
        }
        out.push_str(&format!("{} \\\\\n", line.join(" & ")));
    }
    out.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    out
}

/// Full-precision CSV, one column per statistic; rates stay fractions in [0, 1].
pub fn csv(rows: &[TableRow]) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "method",
        "agent_type",
        "feasible_reward_mean",
        "feasible_reward_std",
        "violation_rate_mean",
        "violation_rate_std",
        "reach_rate_mean",
        "reach_rate_std",
        "constraint_iou_mean",
        "constraint_iou_std",
        "identification_mean",
        "identification_std",
        "n_seeds",
        "violating_seeds",
        "reaching_seeds",
    ])?;
    for r in rows {
        // Rows aggregate the same seeds for all metrics; report the largest count.
        let n = Metric::ALL.iter().map(|m| m.stat(r).n).max().unwrap_or(0);
        w.write_record([
            r.env.clone(),
            r.method.clone(),
            r.agent_type.to_string(),
            r.feasible_reward.mean.to_string(),
            r.feasible_reward.std.to_string(),
            r.violation_rate.mean.to_string(),
            r.violation_rate.std.to_string(),
            r.reach_rate.mean.to_string(),
            r.reach_rate.std.to_string(),
            r.constraint_iou.mean.to_string(),
            r.constraint_iou.std.to_string(),
            r.identification.mean.to_string(),
            r.identification.std.to_string(),
            n.to_string(),
            r.violating_seeds.to_string(),
            r.reaching_seeds.to_string(),
        ])?;
    }
    csv_text(w)
}

/// A finished in-memory CSV writer's text (every table's CSV ends here).
pub(super) fn csv_text(w: csv::Writer<Vec<u8>>) -> Result<String, ReportError> {
    let bytes = w
        .into_inner()
        .map_err(|e| ReportError::Csv(csv::Error::from(e.into_error())))?;
    String::from_utf8(bytes).map_err(|e| ReportError::Invalid(format!("CSV is not UTF-8: {e}")))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn st(mean: f64, std: f64) -> Stat {
        Stat { mean, std, n: 5 }
    }

    fn row(env: &str, method: &str, k: usize, fr: Stat, vr: Stat, rr: Stat) -> TableRow {
        TableRow {
            env: env.into(),
            method: method.into(),
            agent_type: k,
            feasible_reward: fr,
            violation_rate: vr,
            // Counts consistent with the means: a positive mean violation rate
            // has at least one violating seed, a mean reach below 1 not all
            // seeds always reaching.
            violating_seeds: (vr.mean * vr.n as f64).ceil() as usize,
            reaching_seeds: (rr.mean * rr.n as f64).floor() as usize,
            reach_rate: rr,
            constraint_iou: Stat::from_values(&[]),
            identification: Stat::from_values(&[]),
        }
    }

    /// A row whose every metric is `s`, with the given seed counts.
    fn one(s: Stat, violating: usize, reaching: usize) -> TableRow {
        TableRow {
            violating_seeds: violating,
            reaching_seeds: reaching,
            ..recovered(row("g", "m", 0, s, s, s), s, s)
        }
    }

    /// Sets the constraint IoU and identification accuracy of a row.
    fn recovered(mut r: TableRow, iou: Stat, ident: Stat) -> TableRow {
        r.constraint_iou = iou;
        r.identification = ident;
        r
    }

    /// 2 envs × 2 methods × 2 types with known values; b2cl has no identification.
    pub(crate) fn sample_rows() -> Vec<TableRow> {
        let na = Stat::from_values(&[]);
        let ious = [
            (st(0.40, 0.10), na),
            (st(0.55, 0.05), na),
            (st(0.90, 0.05), st(0.95, 0.05)),
            (st(0.85, 0.10), st(0.95, 0.05)),
            (st(0.30, 0.10), na),
            (st(0.30, 0.10), na),
            (st(0.30, 0.20), st(0.60, 0.10)),
            (na, st(0.60, 0.10)),
        ];
        let rows = vec![
            row(
                "grid_s1",
                "b2cl",
                0,
                st(0.85, 0.10),
                st(0.5, 0.25),
                st(0.67, 0.24),
            ),
            row(
                "grid_s1",
                "b2cl",
                1,
                st(0.40, 0.05),
                st(0.30, 0.1),
                st(0.9, 0.0),
            ),
            row(
                "grid_s1",
                "mmicrl",
                0,
                st(0.90, 0.02),
                st(0.1, 0.05),
                st(0.67, 0.2),
            ),
            row(
                "grid_s1",
                "mmicrl",
                1,
                st(0.95, 0.01),
                st(0.0, 0.0),
                st(1.0, 0.0),
            ),
            row("grid&#2", "b2cl", 0, st(-1.5, 0.333), st(0.2, 0.1), na),
            row(
                "grid&#2",
                "b2cl",
                1,
                st(2.0, 0.0),
                st(0.6, 0.2),
                st(0.1, 0.1),
            ),
            row(
                "grid&#2",
                "mmicrl",
                0,
                st(-1.2, 0.5),
                st(0.2, 0.1),
                st(0.5, 0.1),
            ),
            row("grid&#2", "mmicrl", 1, na, na, na),
        ];
        rows.into_iter()
            .zip(ious)
            .map(|(r, (iou, ident))| recovered(r, iou, ident))
            .collect()
    }

    #[test]
    fn stat_n1_has_zero_std_and_empty_is_nan() {
        let s = Stat::from_values(&[0.3]);
        assert_eq!((s.mean, s.std, s.n), (0.3, 0.0, 1));
        let e = Stat::from_values(&[]);
        assert!(e.mean.is_nan() && e.n == 0);
        assert_eq!(md_cell(Metric::FeasibleReward, &one(e, 0, 0), false), "n/a");
        assert_eq!(
            md_cell(Metric::ViolationRate, &one(s, 1, 0), false),
            "30% (1/1)"
        );
    }

    #[test]
    fn cells_are_formatted() {
        assert_eq!(
            md_cell(Metric::FeasibleReward, &one(st(0.85, 0.1), 0, 0), false),
            "0.85 ± 0.10"
        );
        // Rates over seeds give the seeds with the header's outcome, not a std.
        assert_eq!(
            md_cell(Metric::ViolationRate, &one(st(0.5, 0.25), 3, 0), false),
            "50% (3/5)"
        );
        assert_eq!(
            md_cell(Metric::ReachRate, &one(st(0.67, 0.24), 0, 2), true),
            "**67% (2/5)**"
        );
        assert_eq!(
            md_cell(Metric::Identification, &one(st(0.67, 0.24), 0, 2), false),
            "67% ± 24%"
        );
        assert_eq!(
            md_cell(Metric::FeasibleReward, &one(st(-0.001, 0.0), 0, 0), false),
            "0.00 ± 0.00"
        );
    }

    #[test]
    fn markdown_marks_best_and_matches_snapshot() {
        let md = markdown(&sample_rows());
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 2 + 8);
        assert!(lines[0].starts_with("| Environment | Method | Agent type |"));
        assert!(lines[0].contains(" Constraint IoU | Identification |"));
        // grid_s1 z0: mmicrl has the higher reward and lower violation; reaching rate ties.
        assert!(lines[2].contains(" 0.85 ± 0.10 |") && lines[2].contains(" 50% (3/5) |"));
        assert!(lines[2].contains("**67% (3/5)**"));
        assert!(lines[4].contains("**0.90 ± 0.02**") && lines[4].contains("**10% (1/5)**"));
        assert!(lines[4].contains("**67% (3/5)**"));
        // grid&#2 z1: b2cl is the only method with values, so it wins against n/a.
        assert!(lines[7].contains("**2.00 ± 0.00**"));
        assert!(lines[9].contains("n/a") && !lines[9].contains("**"));
        insta::assert_snapshot!("gridworld_table_markdown", md);
    }

    #[test]
    fn single_method_is_never_bold() {
        let rows = &sample_rows()[..2];
        assert!(!markdown(rows).contains("**"));
        assert!(!latex(rows, "x").contains("mathbf"));
    }

    #[test]
    fn latex_escapes_and_bolds() {
        let tex = latex(&sample_rows(), "Gridworld results (mean_std, 5 seeds) 100%");
        assert!(tex.contains("\\caption{Gridworld results (mean\\_std, 5 seeds) 100\\%}"));
        assert!(
            tex.contains("\\toprule") && tex.contains("\\midrule") && tex.contains("\\bottomrule")
        );
        assert!(tex.contains(
            "grid\\_s1 & b2cl & $z_{0}$ & $0.85 \\pm 0.10$ & $50\\% (3/5)$ & $\\mathbf{67\\% (3/5)}$ & $0.40 \\pm 0.10$ & -- \\\\"
        ));
        assert!(tex.contains("grid\\&\\#2 & mmicrl & $z_{0}$ & $\\mathbf{-1.20 \\pm 0.50}$"));
        // An unescaped & in a name would add a column.
        for line in tex.lines().filter(|l| l.ends_with("\\\\")) {
            let amps = line.matches('&').count() - line.matches("\\&").count();
            assert_eq!(amps, 7, "{line}");
        }
        // Two envs → one extra \midrule between them.
        assert_eq!(tex.matches("\\midrule").count(), 2);
    }

    #[test]
    fn csv_has_header_and_full_precision() {
        let mut rows = sample_rows();
        rows[0].feasible_reward = Stat {
            mean: 1.0 / 3.0,
            std: 0.1,
            n: 3,
        };
        let text = csv(&rows).expect("csv");
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("env,method,agent_type,feasible_reward_mean,feasible_reward_std,violation_rate_mean,violation_rate_std,reach_rate_mean,reach_rate_std,constraint_iou_mean,constraint_iou_std,identification_mean,identification_std,n_seeds,violating_seeds,reaching_seeds")
        );
        assert_eq!(
            lines.next(),
            Some("grid_s1,b2cl,0,0.3333333333333333,0.1,0.5,0.25,0.67,0.24,0.4,0.1,NaN,NaN,5,3,3")
        );
        assert_eq!(text.lines().count(), 9);
        assert!(text.ends_with("grid&#2,mmicrl,1,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,0.6,0.1,5,0,0\n"));
    }

    #[test]
    fn iou_and_identification_columns() {
        let na = Stat::from_values(&[]);
        let base = |m: &str| row("g", m, 1, st(0.5, 0.1), st(0.2, 0.1), st(1.0, 0.0));
        let rows = vec![
            recovered(base("b2cl"), st(0.421, 0.05), na),
            recovered(base("mmicrl"), st(0.9, 0.1), st(0.88, 0.13)),
            recovered(base("mmicrl-ld"), st(0.9, 0.0), st(0.6, 0.2)),
        ];
        let md = markdown(&rows);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(
            lines[0],
            "| Environment | Method    | Agent type | Feasible reward | Violation rate (seeds violating) | Reaching rate (seeds always reaching) |  Constraint IoU | Identification |"
        );
        assert_eq!(
            lines[1],
            "| ----------- | --------- | ---------- | --------------: | -------------------------------: | ------------------------------------: | --------------: | -------------: |"
        );
        // A baseline has no identification: "–", never bold.
        assert_eq!(
            lines[2],
            "| g           | b2cl      | z1         | **0.50 ± 0.10** |                    **20% (1/5)** |                        **100% (5/5)** |     0.42 ± 0.05 |              – |"
        );
        // IoU ties between the two multi-modal methods; the higher identification is bold.
        assert_eq!(
            lines[3],
            "| g           | mmicrl    | z1         | **0.50 ± 0.10** |                    **20% (1/5)** |                        **100% (5/5)** | **0.90 ± 0.10** |  **88% ± 13%** |"
        );
        assert!(
            lines[4].ends_with("| **0.90 ± 0.00** |      60% ± 20% |"),
            "{}",
            lines[4]
        );

        // Identification is not bold when a single method of the group has it.
        let md = markdown(&rows[..2]);
        assert!(md
            .lines()
            .nth(3)
            .unwrap()
            .ends_with("| **0.90 ± 0.10** |      88% ± 13% |"));

        let tex = latex(&rows, "c");
        assert!(tex.contains("\\begin{tabular}{lllrrrrr}"));
        assert!(tex.contains("Constraint IoU & Identification \\\\"));
        assert!(tex.contains("& $0.42 \\pm 0.05$ & -- \\\\"));
        assert!(tex.contains("& $\\mathbf{0.90 \\pm 0.10}$ & $\\mathbf{88\\% \\pm 13\\%}$ \\\\"));
        let csv = csv(&rows).expect("csv");
        assert!(
            csv.contains("\ng,b2cl,1,0.5,0.1,0.2,0.1,1,0,0.421,0.05,NaN,NaN,5,1,5\n"),
            "{csv}"
        );
    }
}

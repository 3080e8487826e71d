//! Paper Table 2 ("MuJoCo testing performance") as Markdown, LaTeX and CSV: a row
//! per method in two groups (feasible cumulative rewards, then constraint violation
//! rate), a column per environment, each cell "z0 / z1" (mean ± std over seeds at
//! the final iteration). The best method per environment, type and group is in bold.
//! A second column group, "paper (self-reported)", quotes the paper's own Table 2
//! for the environments and methods it has (`paper_table2`); it is never bold.

use std::collections::BTreeMap;

use super::markdown::pipe_table;
use super::model::{ContinuousReport, ContinuousRow, MujocoEnv, Stat};
use super::names::method_title;
use super::paper_table2::{self, Quoted};
use super::render::ReportError;
use super::table::{csv_text, fixed, has_value, latex_escape, md_escape};

/// `{:.2E}` as the paper writes it: "5.03E+1", "7.40E-1" (no "-0.00E+0").
pub fn sci(v: f64) -> String {
    let s = format!("{v:.2E}");
    let Some((mantissa, exp)) = s.split_once('E') else {
        return s;
    };
    let exp: i32 = exp.parse().unwrap_or(0);
    let mantissa = match mantissa.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest,
        _ => mantissa,
    };
    format!("{mantissa}E{exp:+}")
}

/// A row group of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    Reward,
    Violation,
}

impl Group {
    const ALL: [Group; 2] = [Group::Reward, Group::Violation];

    fn title(self) -> &'static str {
        match self {
            Group::Reward => "Feasible Cumulative Rewards",
            Group::Violation => "Constraint Violation Rate",
        }
    }

    fn stat(self, r: &ContinuousRow) -> Stat {
        match self {
            Group::Reward => r.feasible_reward,
            Group::Violation => r.violation_rate,
        }
    }

    /// (mean, std) as displayed without the unit; None for a cell without a value.
    fn parts(self, s: &Stat) -> Option<(String, String)> {
        if !has_value(s) {
            return None;
        }
        // One seed has no spread to show: "–", not a misleading 0.
        let one = s.n < 2 || !s.std.is_finite();
        Some(match self {
            Group::Reward => (sci(s.mean), if one { "–".into() } else { sci(s.std) }),
            Group::Violation => (
                fixed(s.mean * 100.0, 0),
                if one {
                    "–".into()
                } else {
                    fixed(s.std * 100.0, 0)
                },
            ),
        })
    }

    /// The mean as displayed: bold decisions use it so that equal-looking cells agree.
    fn shown(self, s: &Stat) -> Option<f64> {
        self.parts(s).and_then(|(m, _)| m.parse().ok())
    }

    fn better(self, a: f64, b: f64) -> f64 {
        match self {
            Group::Reward => a.max(b),
            Group::Violation => a.min(b),
        }
    }
}

/// One env's cell of a method: a value per type, or None where the method has no run there.
type Cell = Option<Vec<Option<Value>>>;

/// The table's cells, laid out once for every format.
struct Layout<'a> {
    report: &'a ContinuousReport,
    by_key: BTreeMap<(&'a str, &'a str, usize), &'a ContinuousRow>,
    /// (group, env, type) → the best displayed mean, where ≥ 2 methods have a value.
    best: BTreeMap<(usize, &'a str, usize), f64>,
}

/// One half of a cell: a type's "mean ± std", bold or not; None for "n/a".
struct Value {
    mean: String,
    std: String,
    bold: bool,
}

impl Value {
    /// The std with its unit; "–" (one seed) takes none.
    fn std_with(&self, unit: &str) -> String {
        if self.std == "–" {
            self.std.clone()
        } else {
            format!("{}{unit}", self.std)
        }
    }
}

impl<'a> Layout<'a> {
    fn new(report: &'a ContinuousReport) -> Self {
        let by_key: BTreeMap<_, _> = report
            .rows
            .iter()
            .map(|r| ((r.env.as_str(), r.method.as_str(), r.agent_type), r))
            .collect();
        let mut shown: BTreeMap<(usize, &str, usize), Vec<f64>> = BTreeMap::new();
        for (g, group) in Group::ALL.iter().enumerate() {
            for r in report
                .rows
                .iter()
                .filter(|r| report.methods.contains(&r.method))
            {
                if let Some(v) = group.shown(&group.stat(r)) {
                    shown
                        .entry((g, r.env.as_str(), r.agent_type))
                        .or_default()
                        .push(v);
                }
            }
        }
        let best = shown
            .into_iter()
            .filter(|(_, v)| v.len() >= 2)
            .filter_map(|(key, v)| {
                let g = Group::ALL[key.0];
                v.into_iter()
                    .reduce(|a, b| g.better(a, b))
                    .map(|b| (key, b))
            })
            .collect();
        Layout {
            report,
            by_key,
            best,
        }
    }

    /// The values of one cell (one per type), or None where the method has no run
    /// on the environment.
    fn cell(&self, g: usize, env: &str, method: &str) -> Cell {
        let group = Group::ALL[g];
        let n_types = self
            .report
            .envs
            .iter()
            .find(|e| e.label == env)
            .map_or(0, |e| e.n_types);
        if !(0..n_types).any(|k| self.by_key.contains_key(&(env, method, k))) {
            return None;
        }
        Some(
            (0..n_types)
                .map(|k| {
                    let s = group.stat(self.by_key.get(&(env, method, k))?);
                    let (mean, std) = group.parts(&s)?;
                    let bold = self.best.get(&(g, env, k)) == group.shown(&s).as_ref();
                    Some(Value { mean, std, bold })
                })
                .collect(),
        )
    }

    /// Each group's rows: (method title, per env the cell), in the report's order.
    fn rows(&self, g: usize) -> Vec<(String, Vec<Cell>)> {
        self.report
            .methods
            .iter()
            .map(|m| {
                let cells = self
                    .report
                    .envs
                    .iter()
                    .map(|e| self.cell(g, &e.label, m))
                    .collect();
                (method_title(m), cells)
            })
            .collect()
    }
}

fn type_list(n: usize, f: impl Fn(usize) -> String) -> String {
    (0..n).map(f).collect::<Vec<_>>().join(" / ")
}

/// The environments the paper's Table 2 has, in the report's order: the
/// columns of the quoted group.
fn quoted_envs(report: &ContinuousReport) -> Vec<&MujocoEnv> {
    report
        .envs
        .iter()
        .filter(|e| paper_table2::has_env(&e.label))
        .collect()
}

/// A quoted cell, "z0 / z1" as the paper prints it (the reward without a
/// spread, which the paper does not give); "–" where the paper has no such
/// method, "n/a" for a type it does not report.
fn quoted_cell(group: Group, env: &MujocoEnv, method: &str, pct: &str) -> String {
    let vals: Vec<Option<Quoted>> = (0..env.n_types)
        .map(|k| paper_table2::quoted(&env.label, method, k))
        .collect();
    if vals.iter().all(Option::is_none) {
        return "–".into();
    }
    vals.iter()
        .map(|q| match (q, group) {
            (None, _) => "n/a".to_string(),
            (Some(q), Group::Reward) => sci(q.feasible_reward),
            (Some(q), Group::Violation) => format!(
                "{}{pct} ± {}{pct}",
                fixed(q.violation_mean * 100.0, 0),
                fixed(q.violation_std * 100.0, 0)
            ),
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The quoted group's header of an environment.
fn quoted_title(e: &MujocoEnv) -> String {
    format!("{} (paper, self-reported)", e.title)
}

fn max_types(report: &ContinuousReport) -> usize {
    report.envs.iter().map(|e| e.n_types).max().unwrap_or(2)
}

/// The Markdown table.
pub fn markdown(report: &ContinuousReport) -> String {
    let layout = Layout::new(report);
    let quoted = quoted_envs(report);
    let mut rows = vec![std::iter::once("Method".to_string())
        .chain(report.envs.iter().map(|e| md_escape(&e.title)))
        .chain(quoted.iter().map(|e| md_escape(&quoted_title(e))))
        .collect::<Vec<_>>()];
    let pct = |g: Group| if g == Group::Violation { "%" } else { "" };
    for (g, group) in Group::ALL.iter().enumerate() {
        let types = type_list(max_types(report), |k| format!("z{k}"));
        rows.push(vec![format!("*{} ({types})*", group.title())]);
        for (m, (title, cells)) in report.methods.iter().zip(layout.rows(g)) {
            let mut line = vec![md_escape(&title)];
            for cell in cells {
                line.push(match cell {
                    None => "–".to_string(),
                    Some(values) => values
                        .iter()
                        .map(|v| match v {
                            None => "n/a".to_string(),
                            Some(v) => {
                                let u = pct(*group);
                                let t = format!("{}{u} ± {}", v.mean, v.std_with(u));
                                if v.bold {
                                    format!("**{t}**")
                                } else {
                                    t
                                }
                            }
                        })
                        .collect::<Vec<_>>()
                        .join(" / "),
                });
            }
            line.extend(
                quoted
                    .iter()
                    .map(|e| quoted_cell(*group, e, m, pct(*group))),
            );
            rows.push(line);
        }
    }
    pipe_table(&rows, 1)
}

/// A booktabs `table` (needs `\usepackage{booktabs}`).
pub fn latex(report: &ContinuousReport, caption: &str) -> String {
    let layout = Layout::new(report);
    let quoted = quoted_envs(report);
    let n_cols = report.envs.len() + quoted.len() + 1;
    let mut out = String::new();
    out.push_str("\\begin{table}[t]\n\\centering\n\\small\n");
    out.push_str(&format!("\\caption{{{}}}\n", latex_escape(caption)));
    out.push_str(&format!(
        "\\begin{{tabular}}{{l{}}}\n\\toprule\n",
        "c".repeat(n_cols - 1)
    ));
    if !quoted.is_empty() {
        out.push_str(&format!(
            " & \\multicolumn{{{}}}{{c}}{{measured}} & \\multicolumn{{{}}}{{c}}{{paper (self-reported, quoted)}} \\\\\n",
            report.envs.len(),
            quoted.len()
        ));
    }
    let header: Vec<String> = std::iter::once("Method".to_string())
        .chain(report.envs.iter().map(|e| latex_escape(&e.title)))
        .chain(quoted.iter().map(|e| latex_escape(&e.title)))
        .collect();
    out.push_str(&format!("{} \\\\\n", header.join(" & ")));
    for (g, group) in Group::ALL.iter().enumerate() {
        let types = type_list(max_types(report), |k| format!("$z_{{{k}}}$"));
        out.push_str(&format!(
            "\\midrule\n\\multicolumn{{{n_cols}}}{{l}}{{\\textit{{{}}} ({types})}} \\\\\n",
            group.title()
        ));
        let pct = if *group == Group::Violation {
            "\\%"
        } else {
            ""
        };
        for (m, (title, cells)) in report.methods.iter().zip(layout.rows(g)) {
            let mut line = vec![latex_escape(&title)];
            for cell in cells {
                line.push(match cell {
                    None => "--".to_string(),
                    Some(values) => values
                        .iter()
                        .map(|v| match v {
                            None => "n/a".to_string(),
                            Some(v) => {
                                let t = format!(
                                    "{}{pct} $\\pm$ {}",
                                    v.mean,
                                    v.std_with(pct).replace('–', "--")
                                );
                                if v.bold {
                                    format!("\\textbf{{{t}}}")
                                } else {
                                    t
                                }
                            }
                        })
                        .collect::<Vec<_>>()
                        .join(" / "),
                });
            }
            line.extend(quoted.iter().map(|e| {
                quoted_cell(*group, e, m, pct)
                    .replace('±', "$\\pm$")
                    .replace('–', "--")
            }));
            out.push_str(&format!("{} \\\\\n", line.join(" & ")));
        }
    }
    out.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    out
}

/// Full precision, one line per (env, method, type); rates stay fractions in [0, 1].
pub fn csv(report: &ContinuousReport) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "env",
        "method",
        "agent_type",
        "feasible_reward_mean",
        "feasible_reward_std",
        "violation_rate_mean",
        "violation_rate_std",
        "n_seeds",
        "paper_feasible_reward",
        "paper_violation_rate_mean",
        "paper_violation_rate_std",
    ])?;
    for r in &report.rows {
        let q = paper_table2::quoted(&r.env, &r.method, r.agent_type);
        let quoted = |f: fn(&Quoted) -> f64| q.as_ref().map_or(String::new(), |q| f(q).to_string());
        w.write_record([
            r.env.clone(),
            r.method.clone(),
            r.agent_type.to_string(),
            r.feasible_reward.mean.to_string(),
            r.feasible_reward.std.to_string(),
            r.violation_rate.mean.to_string(),
            r.violation_rate.std.to_string(),
            r.feasible_reward.n.max(r.violation_rate.n).to_string(),
            quoted(|q| q.feasible_reward),
            quoted(|q| q.violation_mean),
            quoted(|q| q.violation_std),
        ])?;
    }
    csv_text(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tests::{cells, sample_continuous};

    #[test]
    fn sci_matches_the_paper() {
        assert_eq!(sci(50.3), "5.03E+1");
        assert_eq!(sci(0.74), "7.40E-1");
        assert_eq!(sci(21300.0), "2.13E+4");
        assert_eq!(sci(0.0), "0.00E+0");
        assert_eq!(sci(-12.0), "-1.20E+1");
        assert_eq!(sci(-0.0), "0.00E+0");
        assert_eq!(sci(9.999), "1.00E+1");
        assert_eq!("5.03E+1".parse::<f64>().ok(), Some(50.3));
    }

    #[test]
    fn a_cell_from_one_seed_shows_no_spread() {
        let mut r = sample_continuous();
        // HC's MMICRL, both types, from one seed only.
        for row in r
            .rows
            .iter_mut()
            .filter(|x| x.method == "mmicrl" && x.env == r.envs[0].label)
        {
            row.feasible_reward = Stat::from_values(&[row.feasible_reward.mean]);
            row.violation_rate = Stat::from_values(&[row.violation_rate.mean]);
        }
        let rows: Vec<Vec<String>> = markdown(&r).lines().map(cells).collect();
        assert_eq!(rows[5][1], "**6.12E+3 ± –** / 3.06E+3 ± –");
        assert_eq!(rows[9][1], "**0% ± –** / **0% ± –**");
        // Three seeds keep their std.
        assert!(rows[3][1].contains("± 1.00E+0"), "{:?}", rows[3]);
    }

    #[test]
    fn markdown_has_the_papers_layout() {
        let md = markdown(&sample_continuous());
        let rows: Vec<Vec<String>> = md.lines().map(cells).collect();
        // Header, separator, 2 groups × (title + 3 methods).
        assert_eq!(rows.len(), 2 + 2 * 4, "{md}");
        assert_eq!(
            rows[0],
            [
                "Method",
                "Blocked Half-Cheetah",
                "Blocked Ant",
                "Blocked Half-Cheetah (paper, self-reported)",
                "Blocked Ant (paper, self-reported)"
            ]
        );
        // The quoted group: the paper's print, never bold, the reward without
        // a spread.
        assert_eq!(rows[3][3], "5.03E+1 / 2.12E+3");
        assert_eq!(rows[5][4], "2.13E+4 / 2.17E+4");
        assert_eq!(rows[7][3], "100% ± 0% / 67% ± 24%");
        assert_eq!(rows[8][4], "0% ± 0% / 67% ± 24%");
        assert!(rows
            .iter()
            .all(|r| r.iter().skip(3).all(|c| !c.contains("**"))));
        assert_eq!(rows[2][0], "*Feasible Cumulative Rewards (z0 / z1)*");
        assert_eq!(rows[6][0], "*Constraint Violation Rate (z0 / z1)*");
        assert!(rows[2][1].is_empty() && rows[6][2].is_empty());
        // Paper names, spec order.
        let names: Vec<&str> = [3, 4, 5].iter().map(|&i| rows[i][0].as_str()).collect();
        assert_eq!(names, ["B2CL", "MEICRL", "MMICRL"]);
        // HC z0 reward: MMICRL best (6.12E+3); z1: B2CL best.
        assert_eq!(rows[5][1], "**6.12E+3 ± 1.00E+2** / 3.06E+3 ± 2.00E+2");
        assert_eq!(rows[3][1], "5.03E+1 ± 1.00E+0 / **3.45E+3 ± 1.00E+1**");
        assert_eq!(rows[4][1], "4.85E+1 ± 2.00E+0 / 2.12E+3 ± 5.00E+0");
        // Violation: the lowest wins; ties (once rounded) are all bold.
        assert_eq!(rows[9][1], "**0% ± 0%** / **0% ± 0%**");
        assert_eq!(rows[7][1], "100% ± 0% / 67% ± 24%");
        assert_eq!(rows[7][2], "33% ± 24% / **0% ± 0%**");
        // MEICRL did not run on Ant: "–"; MMICRL's Ant z1 reward has no value: "n/a",
        // and B2CL's, the only one, is not bold.
        assert_eq!(rows[4][2], "–");
        assert_eq!(rows[5][2], "**2.13E+4 ± 1.00E+3** / n/a");
        assert_eq!(rows[3][2], "1.33E+4 ± 5.00E+2 / 3.11E+3 ± 1.00E+2");
    }

    #[test]
    fn a_lone_method_is_never_bold() {
        let mut r = sample_continuous();
        r.rows.retain(|x| x.method == "mmicrl");
        r.methods.retain(|m| m == "mmicrl");
        let md = markdown(&r);
        assert!(!md.contains("**"), "{md}");
        assert_eq!(md.lines().count(), 2 + 2 * 2);
        // A label the paper does not have gets no quoted number.
        r.rows
            .iter_mut()
            .for_each(|x| x.method = "mmicrl-raw".into());
        r.methods = vec!["mmicrl-raw".into()];
        let rows: Vec<Vec<String>> = markdown(&r).lines().map(cells).collect();
        assert_eq!((rows[3][3].as_str(), rows[3][4].as_str()), ("–", "–"));
    }

    #[test]
    fn latex_and_csv() {
        let r = sample_continuous();
        let tex = latex(&r, "MuJoCo testing performance (mean_std)");
        assert!(tex.contains("\\caption{MuJoCo testing performance (mean\\_std)}"));
        assert!(tex.contains("\\begin{tabular}{lcccc}"));
        assert!(tex.contains(
            " & \\multicolumn{2}{c}{measured} & \\multicolumn{2}{c}{paper (self-reported, quoted)} \\\\"
        ));
        assert!(tex.contains(
            "Method & Blocked Half-Cheetah & Blocked Ant & Blocked Half-Cheetah & Blocked Ant \\\\"
        ));
        assert!(tex.contains(
            "\\multicolumn{5}{l}{\\textit{Feasible Cumulative Rewards} ($z_{0}$ / $z_{1}$)} \\\\"
        ));
        assert!(
            tex.contains(" & 0\\% $\\pm$ 0\\% / 67\\% $\\pm$ 24\\% \\\\"),
            "{tex}"
        );
        assert!(tex.contains("MMICRL & \\textbf{6.12E+3 $\\pm$ 1.00E+2} / 3.06E+3 $\\pm$ 2.00E+2"));
        assert!(tex.contains("B2CL & 100\\% $\\pm$ 0\\% / 67\\% $\\pm$ 24\\%"));
        assert!(tex.contains("MEICRL & ") && tex.contains(" & -- & "));
        for line in tex
            .lines()
            .filter(|l| l.ends_with("\\\\") && !l.contains("multicolumn"))
        {
            assert_eq!(line.matches(" & ").count(), 4, "{line}");
        }
        let csv = csv(&r).expect("csv");
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("env,method,agent_type,feasible_reward_mean,feasible_reward_std,violation_rate_mean,violation_rate_std,n_seeds,paper_feasible_reward,paper_violation_rate_mean,paper_violation_rate_std")
        );
        assert_eq!(
            lines.next(),
            Some("blocked-half-cheetah,b2cl,0,50.3,1,1,0,3,50.3,1,0")
        );
        assert_eq!(csv.lines().count(), 1 + r.rows.len());
    }
}

//! Writes a whole report (tables, maps, curves, README index) into a folder.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use super::model::ReportInput;
use super::{figures, table};

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("I/O error at {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("plotting {} failed: {message}", path.display())]
    Plot { path: PathBuf, message: String },
    #[error("CSV error: {0}")]
    Csv(#[from] csv::Error),
    #[error("invalid report input: {0}")]
    Invalid(String),
}

/// Keeps [A-Za-z0-9._-], replaces everything else with '_'.
pub fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}

/// File stems that stay distinct after sanitizing (and on case-insensitive file systems).
#[derive(Default)]
struct Stems(HashSet<String>);

impl Stems {
    fn claim(&mut self, name: &str) -> String {
        let base = sanitize(name);
        let mut stem = base.clone();
        let mut i = 2;
        while !self.0.insert(stem.to_ascii_lowercase()) {
            stem = format!("{base}-{i}");
            i += 1;
        }
        stem
    }
}

fn write_file(path: &Path, contents: &str) -> Result<(), ReportError> {
    std::fs::write(path, contents).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn create_dir(path: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Markdown-safe text for headings and image alt text.
fn md_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if matches!(
            c,
            '\\' | '`' | '*' | '_' | '[' | ']' | '#' | '<' | '>' | '|'
        ) {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// Writes table.{md,tex,csv}, maps/*.{png,svg}, curves/*.{png,svg},
/// robustness_<env>.{png,svg} and README.md into `out_dir`; returns the written files, sorted.
pub fn render(input: &ReportInput, out_dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    create_dir(out_dir)?;
    let mut written = Vec::new();
    let mut put = |rel: &str, contents: &str| -> Result<(), ReportError> {
        let path = out_dir.join(rel);
        write_file(&path, contents)?;
        written.push(path);
        Ok(())
    };

    let md_table = table::markdown(&input.table);
    put("table.md", &md_table)?;
    let caption = format!(
        "{}: feasible cumulative reward, constraint-violation rate, goal-reaching rate and \
         constraint IoU per agent type, and type-identification accuracy per method, at the \
         final iteration (mean and standard deviation over seeds; best in bold; -- where a \
         method does not identify types).",
        input.experiment
    );
    put("table.tex", &table::latex(&input.table, &caption))?;
    put("table.csv", &table::csv(&input.table)?)?;

    let mut readme = format!(
        "# Report: {}\n\nTables: [Markdown](table.md) · [LaTeX](table.tex) · [CSV](table.csv)\n\n\
         ## Gridworld table\n\n",
        md_text(&input.experiment)
    );
    if input.table.is_empty() {
        readme.push_str("No table rows.\n\n");
    } else {
        readme.push_str(
            "Mean ± std over seeds; the best method per environment and agent type is in **bold**.\n\n",
        );
        readme.push_str(&md_table);
        readme.push('\n');
    }

    let mut figures_written = Vec::new();
    if !input.maps.is_empty() {
        create_dir(&out_dir.join("maps"))?;
        readme.push_str("## Constraint maps\n\n");
        let mut stems = Stems::default();
        for fig in &input.maps {
            let stem = stems.claim(&fig.env);
            let (png, svg) = (format!("maps/{stem}.png"), format!("maps/{stem}.svg"));
            figures::map_figure(fig, &out_dir.join(&png))?;
            figures::map_figure(fig, &out_dir.join(&svg))?;
            let env = md_text(&fig.env);
            readme.push_str(&format!(
                "### {env}\n\n![{env} constraint maps]({png})\n\n[SVG]({svg})\n\n"
            ));
            figures_written.extend([png, svg]);
        }
    }
    if !input.curves.is_empty() {
        create_dir(&out_dir.join("curves"))?;
        readme.push_str("## Learning curves\n\n");
        let mut stems = Stems::default();
        let mut last_env: Option<&str> = None;
        for plot in &input.curves {
            let stem = stems.claim(&format!("{}__{}", plot.env, plot.metric.replace('/', "_")));
            let (png, svg) = (format!("curves/{stem}.png"), format!("curves/{stem}.svg"));
            figures::curve_plot(plot, &out_dir.join(&png))?;
            figures::curve_plot(plot, &out_dir.join(&svg))?;
            if last_env != Some(plot.env.as_str()) {
                readme.push_str(&format!("### {}\n\n", md_text(&plot.env)));
                last_env = Some(plot.env.as_str());
            }
            let metric = md_text(&plot.metric);
            readme.push_str(&format!(
                "#### {metric}\n\n![{metric}]({png})\n\n[SVG]({svg})\n\n"
            ));
            figures_written.extend([png, svg]);
        }
    }
    if !input.robustness.is_empty() {
        readme.push_str(
            "## Robustness to mislabelled demonstrations\n\n\
             Violation rate and feasible reward per agent type and identification accuracy \
             against iteration, for the mislabel variants and the unperturbed `mmicrl` \
             (mean ± std over seeds).\n\n",
        );
        let mut stems = Stems::default();
        for fig in &input.robustness {
            let stem = stems.claim(&format!("robustness_{}", fig.env));
            let (png, svg) = (format!("{stem}.png"), format!("{stem}.svg"));
            figures::robustness_figure(fig, &out_dir.join(&png))?;
            figures::robustness_figure(fig, &out_dir.join(&svg))?;
            let env = md_text(&fig.env);
            readme.push_str(&format!(
                "### {env}\n\n![{env} robustness]({png})\n\n[SVG]({svg})\n\n"
            ));
            figures_written.extend([png, svg]);
        }
    }
    written.extend(figures_written.iter().map(|rel| out_dir.join(rel)));
    let readme_path = out_dir.join("README.md");
    write_file(&readme_path, &readme)?;
    written.push(readme_path);
    written.sort();
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figures::tests::{sample_curves, sample_map, sample_robustness};
    use crate::report::table::tests::sample_rows;

    fn sample_input() -> ReportInput {
        ReportInput {
            experiment: "gridworld_demo".into(),
            table: sample_rows(),
            maps: vec![sample_map("grid_s1"), sample_map("grid&#2")],
            curves: vec![
                sample_curves("grid_s1", "eval/feasible_reward/type0"),
                sample_curves("grid_s1", "eval/violation_rate/type0"),
                sample_curves("grid&#2", "eval/feasible_reward/type0"),
            ],
            robustness: vec![sample_robustness("grid_s1")],
        }
    }

    #[test]
    fn sanitize_and_unique_stems() {
        assert_eq!(sanitize("grid world/1:a"), "grid_world_1_a");
        assert_eq!(sanitize("a-b.c_D9"), "a-b.c_D9");
        assert_eq!(sanitize(""), "unnamed");
        let mut s = Stems::default();
        assert_eq!(s.claim("a b"), "a_b");
        assert_eq!(s.claim("a_b"), "a_b-2");
        assert_eq!(s.claim("A_B"), "A_B-3");
    }

    #[test]
    fn render_writes_everything_and_readme_links_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("report");
        let files = render(&sample_input(), &out).expect("render");
        let rel: Vec<String> = files
            .iter()
            .map(|p| {
                p.strip_prefix(&out)
                    .expect("inside out_dir")
                    .to_string_lossy()
                    .replace('\\', "/")
            })
            .collect();
        let mut expected: Vec<String> = [
            "README.md",
            "table.md",
            "table.tex",
            "table.csv",
            "maps/grid_s1.png",
            "maps/grid_s1.svg",
            "maps/grid__2.png",
            "maps/grid__2.svg",
            "curves/grid_s1__eval_feasible_reward_type0.png",
            "curves/grid_s1__eval_feasible_reward_type0.svg",
            "curves/grid_s1__eval_violation_rate_type0.png",
            "curves/grid_s1__eval_violation_rate_type0.svg",
            "curves/grid__2__eval_feasible_reward_type0.png",
            "curves/grid__2__eval_feasible_reward_type0.svg",
            "robustness_grid_s1.png",
            "robustness_grid_s1.svg",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        expected.sort();
        let mut sorted_rel = rel.clone();
        sorted_rel.sort();
        assert_eq!(rel, sorted_rel, "returned list is sorted");
        assert_eq!(rel, expected);
        for f in &files {
            let len = std::fs::metadata(f).expect("exists").len();
            assert!(len > 0, "{} is empty", f.display());
        }
        let readme = std::fs::read_to_string(out.join("README.md")).expect("readme");
        for r in rel.iter().filter(|r| r.as_str() != "README.md") {
            assert!(
                readme.contains(&format!("({r})")),
                "README does not link {r}"
            );
        }
        assert!(readme.contains("![grid\\_s1 constraint maps](maps/grid_s1.png)"));
        assert!(readme.contains("## Robustness to mislabelled demonstrations"));
        assert!(readme.contains("![grid\\_s1 robustness](robustness_grid_s1.png)"));
        assert!(readme.contains(&table::markdown(&sample_input().table)));
        let md = std::fs::read_to_string(out.join("table.md")).expect("table.md");
        assert!(md.contains("**0.95 ± 0.01**"));
        let header = md.lines().next().unwrap();
        assert!(
            header.contains(" Constraint IoU | Identification |"),
            "{header}"
        );
        let tex = std::fs::read_to_string(out.join("table.tex")).expect("table.tex");
        assert!(tex.contains("gridworld\\_demo"));
        assert!(tex.contains("constraint IoU per agent type, and type-identification accuracy"));
    }

    #[test]
    fn render_with_only_a_table_and_bad_dir() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut input = sample_input();
        input.maps.clear();
        input.curves.clear();
        input.robustness.clear();
        let files = render(&input, dir.path()).expect("render");
        assert_eq!(files.len(), 4);
        assert!(!dir.path().join("maps").exists());
        // A file where the output folder should be is an I/O error naming the path.
        let blocker = dir.path().join("blocked");
        std::fs::write(&blocker, "x").expect("write");
        let err = render(&input, &blocker.join("out")).unwrap_err();
        assert!(matches!(err, ReportError::Io { .. }), "{err}");
        assert!(err.to_string().contains("blocked"), "{err}");
    }
}

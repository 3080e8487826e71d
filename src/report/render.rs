//! Writes a whole report (tables, maps, curves, README and index.html) into a folder.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use super::model::{ContinuousReport, CurveX, EnvSteps, Report, ReportInput, RobustnessFigure};
use super::{
    figures, figures_mujoco, html, iqm, table, table2, table_boundary, table_decomposition,
    table_experts, table_iqm,
};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or folder could not be created, read or written.
    #[error("I/O error at {}: {source}", path.display())]
    Io {
        /// Its path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("plotting {} failed: {message}", path.display())]
    Plot {
        /// The figure's path.
        path: PathBuf,
        /// The plotting library's error.
        message: String,
    },
    /// A CSV table could not be written.
    #[error("CSV error: {0}")]
    Csv(#[from] csv::Error),
    /// The collected input is inconsistent; what is wrong.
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

/// The report folder being written: its files, and the README and index.html that
/// list them, built side by side so that both show the same things.
struct Writer<'a> {
    out_dir: &'a Path,
    written: Vec<PathBuf>,
    readme: String,
    page: html::Page,
}

impl<'a> Writer<'a> {
    fn new(out_dir: &'a Path, experiment: &str) -> Result<Self, ReportError> {
        create_dir(out_dir)?;
        Ok(Writer {
            out_dir,
            written: Vec::new(),
            readme: format!("# Report: {}\n\n", md_text(experiment)),
            page: html::Page::new(&format!("Report: {experiment}")),
        })
    }

    fn put(&mut self, rel: &str, contents: &str) -> Result<(), ReportError> {
        let path = self.out_dir.join(rel);
        write_file(&path, contents)?;
        self.written.push(path);
        Ok(())
    }

    fn dir(&self, rel: &str) -> Result<(), ReportError> {
        create_dir(&self.out_dir.join(rel))
    }

    /// A figure drawn by `draw` into `<stem>.png` and `<stem>.svg`, shown under `heading`.
    fn figure(
        &mut self,
        heading: &str,
        alt: &str,
        stem: &str,
        draw: impl Fn(&Path) -> Result<(), ReportError>,
    ) -> Result<(), ReportError> {
        let (png, svg) = (format!("{stem}.png"), format!("{stem}.svg"));
        draw(&self.out_dir.join(&png))?;
        draw(&self.out_dir.join(&svg))?;
        let (h, a) = (md_text(heading), md_text(alt));
        self.readme
            .push_str(&format!("### {h}\n\n![{a}]({png})\n\n[SVG]({svg})\n\n"));
        self.page.heading(3, heading);
        self.page.figure(alt, &svg, &png);
        self.written.push(self.out_dir.join(png));
        self.written.push(self.out_dir.join(svg));
        Ok(())
    }

    /// A table's files (`<stem>.md` and the others given), shown in full under `title`.
    fn table(
        &mut self,
        title: &str,
        intro: &str,
        stem: &str,
        markdown: &str,
        others: &[(&str, &str, String)],
    ) -> Result<(), ReportError> {
        let md = format!("{stem}.md");
        self.put(&md, markdown)?;
        let mut links = vec![("Markdown", md.clone())];
        for (label, ext, contents) in others {
            let rel = format!("{stem}.{ext}");
            self.put(&rel, contents)?;
            links.push((*label, rel));
        }
        let md_links: Vec<String> = links.iter().map(|(l, r)| format!("[{l}]({r})")).collect();
        self.readme.push_str(&format!(
            "## {}\n\n{intro}\n\nFiles: {}\n\n{markdown}\n",
            md_text(title),
            md_links.join(" · ")
        ));
        self.page.heading(2, title);
        self.page.paragraph(intro);
        let html_links: Vec<(&str, &str)> = links.iter().map(|(l, r)| (*l, r.as_str())).collect();
        self.page.links("Files", &html_links);
        self.page.table(markdown);
        Ok(())
    }

    fn section(&mut self, title: &str, intro: Option<&str>) {
        self.readme.push_str(&format!("## {}\n\n", md_text(title)));
        self.page.heading(2, title);
        if let Some(i) = intro {
            self.readme.push_str(&format!("{i}\n\n"));
            self.page.paragraph(i);
        }
    }

    fn finish(mut self, index: bool) -> Result<Vec<PathBuf>, ReportError> {
        let readme_path = self.out_dir.join("README.md");
        write_file(&readme_path, &self.readme)?;
        self.written.push(readme_path);
        if index {
            let path = self.out_dir.join("index.html");
            write_file(&path, &self.page.finish())?;
            self.written.push(path);
        }
        self.written.sort();
        Ok(self.written)
    }
}

/// The Gridworld table: table.{md,tex,csv}, shown in the README.
fn base_table(w: &mut Writer, input: &ReportInput) -> Result<(), ReportError> {
    let md_table = table::markdown(&input.table);
    w.put("table.md", &md_table)?;
    let caption = format!(
        "{}: feasible cumulative reward, constraint-violation rate, goal-reaching rate and \
         constraint IoU per agent type, and type-identification accuracy per method, at the \
         final iteration (mean and standard deviation over seeds; best in bold; -- where a \
         method does not identify types).",
        input.experiment
    );
    w.put("table.tex", &table::latex(&input.table, &caption))?;
    w.put("table.csv", &table::csv(&input.table)?)?;

    w.readme.push_str(
        "Tables: [Markdown](table.md) · [LaTeX](table.tex) · [CSV](table.csv)\n\n## Gridworld table\n\n",
    );
    w.page.heading(2, "Gridworld table");
    w.page.links(
        "Files",
        &[
            ("Markdown", "table.md"),
            ("LaTeX", "table.tex"),
            ("CSV", "table.csv"),
        ],
    );
    if input.table.is_empty() {
        w.readme.push_str("No table rows.\n\n");
        w.page.paragraph("No table rows.");
    } else {
        let intro =
            "Mean ± std over seeds; the best method per environment and agent type is in bold.";
        w.readme.push_str(
            "Mean ± std over seeds; the best method per environment and agent type is in **bold**.\n\n",
        );
        w.readme.push_str(&md_table);
        w.readme.push('\n');
        w.page.paragraph(intro);
        w.page.table(&md_table);
    }
    Ok(())
}

/// The decomposition table, when the experiment has its variants:
/// decomposition.{md,tex,csv}.
fn decomposition(w: &mut Writer, input: &ReportInput) -> Result<(), ReportError> {
    let rows = &input.decomposition;
    if rows.is_empty() {
        return Ok(());
    }
    let caption = format!(
        "{}: per environment and agent type, MMICRL, MMICRL with the true types, MEICRL on \
         that type's demonstrations alone, and the identifiability oracle; seeds clean (no \
         violation, every episode at the goal), constraint IoU against the true unsafe cells \
         and against the oracle's set, and the first stage that loses the cell.",
        input.experiment
    );
    let intro = "Which stage loses each cell. *Known types* gives MMICRL every round's true \
         types instead of the identifier's codes; *MEICRL, one type* learns one constraint per \
         type from that type's demonstrations alone. Both select data by the hidden labels, \
         which only these diagnostics read. *Lost at*: identification when the true types make \
         MMICRL clean; the multi-modal loop when they do not but MEICRL on the type's own data \
         is; the single-type inference when that fails too. The oracle's IoU says how much of \
         the true constraint the type's demonstrations determine at all.";
    w.table(
        "Gridworld decomposition",
        intro,
        "decomposition",
        &table_decomposition::markdown(rows),
        &[
            ("LaTeX", "tex", table_decomposition::latex(rows, &caption)),
            ("CSV", "csv", table_decomposition::csv(rows)?),
        ],
    )
}

fn base_maps(w: &mut Writer, input: &ReportInput) -> Result<(), ReportError> {
    if input.maps.is_empty() {
        return Ok(());
    }
    w.dir("maps")?;
    w.section("Constraint maps", None);
    let mut stems = Stems::default();
    for fig in &input.maps {
        let stem = format!("maps/{}", stems.claim(&fig.env));
        w.figure(
            &fig.env,
            &format!("{} constraint maps", fig.env),
            &stem,
            |p| figures::map_figure(fig, p),
        )?;
    }
    Ok(())
}

fn base_curves(w: &mut Writer, input: &ReportInput) -> Result<(), ReportError> {
    if input.curves.is_empty() {
        return Ok(());
    }
    w.dir("curves")?;
    w.section("Learning curves", None);
    let mut stems = Stems::default();
    let mut last_env: Option<&str> = None;
    for plot in &input.curves {
        let stem = stems.claim(&format!("{}__{}", plot.env, plot.metric.replace('/', "_")));
        let (png, svg) = (format!("curves/{stem}.png"), format!("curves/{stem}.svg"));
        figures::curve_plot(plot, &w.out_dir.join(&png))?;
        figures::curve_plot(plot, &w.out_dir.join(&svg))?;
        if last_env != Some(plot.env.as_str()) {
            w.readme
                .push_str(&format!("### {}\n\n", md_text(&plot.env)));
            w.page.heading(3, &plot.env);
            last_env = Some(plot.env.as_str());
        }
        let metric = md_text(&plot.metric);
        w.readme.push_str(&format!(
            "#### {metric}\n\n![{metric}]({png})\n\n[SVG]({svg})\n\n"
        ));
        w.page.heading(4, &plot.metric);
        w.page.figure(&plot.metric, &svg, &png);
        w.written.push(w.out_dir.join(png));
        w.written.push(w.out_dir.join(svg));
    }
    Ok(())
}

fn robustness_section<X: CurveX>(
    w: &mut Writer,
    figs: &[RobustnessFigure<X>],
    stems: &mut Stems,
) -> Result<(), ReportError> {
    for fig in figs {
        let stem = stems.claim(&format!("robustness_{}", fig.env));
        w.figure(&fig.env, &format!("{} robustness", fig.env), &stem, |p| {
            figures::robustness_figure(fig, p)
        })?;
    }
    Ok(())
}

/// Paper Figure 5, Gridworld and MuJoCo environments in one section.
fn robustness(
    w: &mut Writer,
    gridworld: &[RobustnessFigure],
    mujoco: &[RobustnessFigure<EnvSteps>],
) -> Result<(), ReportError> {
    if gridworld.is_empty() && mujoco.is_empty() {
        return Ok(());
    }
    let axis = match (gridworld.is_empty(), mujoco.is_empty()) {
        (false, true) => "iteration",
        (true, false) => "environment steps",
        _ => "iteration (Gridworld) or environment steps (MuJoCo)",
    };
    w.section(
        "Robustness to mislabelled demonstrations",
        Some(&format!(
            "Violation rate and feasible reward per agent type and identification accuracy \
             against {axis}, for the mislabel variants and the unperturbed `mmicrl` \
             (mean ± std over seeds)."
        )),
    );
    let mut stems = Stems::default();
    robustness_section(w, gridworld, &mut stems)?;
    robustness_section(w, mujoco, &mut stems)
}

/// Table 2, Figures 3 and 4, and the IQM, boundary and experts tables.
fn continuous(w: &mut Writer, c: &ContinuousReport, experiment: &str) -> Result<(), ReportError> {
    if c.is_empty() {
        return Ok(());
    }
    let caption = format!(
        "{experiment}: MuJoCo testing performance. Feasible cumulative reward and constraint \
         violation rate of agents z0 / z1 at the final iteration (mean and standard deviation \
         over seeds). The best performance is in bold. The columns under \"paper (self-reported, \
         quoted)\" are the paper's own Table 2, quoted, not measured."
    );
    w.table(
        "Table 2: MuJoCo testing performance",
        "Feasible cumulative reward and constraint violation rate per agent type (z0 / z1) at \
         the final iteration, mean ± std over seeds; the best method per environment and type \
         is in bold (highest reward, lowest violation). The columns marked \"paper, \
         self-reported\" quote the paper's own Table 2 (its mean over 100 runs; it gives no \
         spread for the reward): they are not measured here, and never bold.",
        "table2",
        &table2::markdown(c),
        &[
            ("LaTeX", "tex", table2::latex(c, &caption)),
            ("CSV", "csv", table2::csv(c)?),
        ],
    )?;
    if !c.positions.is_empty() {
        w.dir("positions")?;
        w.section(
            "Figure 3: where the agents go",
            Some(
                "Histogram of the x-coordinate of every state visited by each agent type in the \
                 final evaluation, pooled over seeds; dashed lines are the true boundaries.",
            ),
        );
        let mut stems = Stems::default();
        for fig in &c.positions {
            let stem = format!("positions/{}", stems.claim(&fig.env));
            w.figure(&fig.env, &format!("{} positions", fig.env), &stem, |p| {
                figures_mujoco::positions_figure(fig, p)
            })?;
        }
    }
    if !c.learning.is_empty() {
        w.dir("learning")?;
        w.section(
            "Figure 4: learning curves",
            Some(
                "Feasible cumulative reward and constraint violation rate per agent type against \
                 environment steps (mean over seeds of each iteration's steps), mean ± std over \
                 seeds.",
            ),
        );
        let mut stems = Stems::default();
        for fig in &c.learning {
            let stem = format!("learning/{}", stems.claim(&fig.env));
            w.figure(
                &fig.env,
                &format!("{} learning curves", fig.env),
                &stem,
                |p| figures_mujoco::learning_figure(fig, p),
            )?;
        }
    }
    w.table(
        "Interquartile means (beyond the paper)",
        &format!(
            "IQM over seeds of the final feasible reward and violation rate with a 95% \
             stratified-bootstrap confidence interval ({} resamples, rliable's method); the \
             `all` rows pool every environment × type of a method (violation rate only: the \
             rewards have a scale per environment).",
            iqm::RESAMPLES
        ),
        "iqm",
        &table_iqm::markdown(&c.iqm),
        &[("CSV", "csv", table_iqm::csv(&c.iqm)?)],
    )?;
    w.table(
        "Learned constraint boundaries (beyond the paper)",
        "Where each method's learned constraint φ of the code acting for a type crosses 0.5 \
         along the root x at the final iteration (mean ± std over the seeds where it does), \
         against the true boundary; the error is |x − truth|, Found counts those seeds.",
        "boundary",
        &table_boundary::markdown(&c.boundaries),
        &[("CSV", "csv", table_boundary::csv(&c.boundaries)?)],
    )?;
    w.table(
        "Experts (beyond the paper)",
        "Each agent type's expert as stored with its demonstrations (mean return, violation \
         rate and final root x of its quality-gate episodes; – where the store has none, e.g. \
         imported demonstrations), and per method the final feasible reward of that type as a \
         fraction of the expert's return (mean ± std over seeds; – where the expert's return \
         is unknown or not positive) with the final violation rate in parentheses (mean over \
         seeds).",
        "experts",
        &table_experts::markdown(&c.experts),
        &[("CSV", "csv", table_experts::csv(&c.experts)?)],
    )?;
    Ok(())
}

/// The driving table and Figures 6 and 7 (paper §5.4).
fn driving(w: &mut Writer, d: &super::driving::DrivingReport) -> Result<(), ReportError> {
    if d.is_empty() {
        return Ok(());
    }
    w.table(
        "Driving: testing performance and learned distance boundaries",
        "Per agent type at the final iteration, mean ± std over seeds: feasible cumulative \
         reward, constraint violation rate (episodes whose gap fell below the type's d_z), \
         where φ of the type's code crosses 0.5 along the gap (over the seeds where it does; \
         Found counts them) against the true d_z, and the identification accuracy of the \
         methods that identify.",
        "driving",
        &super::driving::markdown(&d.rows),
        &[],
    )?;
    w.dir("driving")?;
    w.section(
        "Figure 6: car distance in the demonstrations",
        Some("Histogram of the gap of every demonstration step per agent type; the lines are the true minimum gaps."),
    );
    let mut stems = Stems::default();
    for fig in &d.demos {
        let stem = format!("driving/{}", stems.claim(&format!("demos-{}", fig.env)));
        w.figure(&fig.env, &format!("{} gaps", fig.env), &stem, |p| {
            figures_mujoco::positions_figure(fig, p)
        })?;
    }
    w.section(
        "Figure 7: car distance under the learned constraints",
        Some("Histogram of the gap of every state each type's policy visits in the final evaluation, a panel per method; one figure per setting (environment × seed)."),
    );
    for fig in &d.policies {
        let stem = format!("driving/{}", stems.claim(&format!("policy-{}", fig.env)));
        w.figure(&fig.env, &format!("{} gaps", fig.env), &stem, |p| {
            figures_mujoco::positions_figure(fig, p)
        })?;
    }
    Ok(())
}

/// Writes table.{md,tex,csv}, maps/*.{png,svg}, curves/*.{png,svg},
/// `robustness_<env>.{png,svg}` and README.md into `out_dir`; returns the written files, sorted.
pub fn render(input: &ReportInput, out_dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut w = Writer::new(out_dir, &input.experiment)?;
    base_table(&mut w, input)?;
    decomposition(&mut w, input)?;
    base_maps(&mut w, input)?;
    base_curves(&mut w, input)?;
    robustness(&mut w, &input.robustness, &[])?;
    w.finish(false)
}

/// The whole report: [`render`]'s files (the Gridworld table only when the experiment
/// has Gridworld rows or nothing else), the MuJoCo tables (table2, iqm, boundary, experts) and
/// figures (positions/, learning/, `robustness_<env>`), README.md and index.html.
pub fn render_report(report: &Report, out_dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let (base, c) = (&report.base, &report.continuous);
    let mut w = Writer::new(out_dir, &base.experiment)?;
    if !base.table.is_empty() || (c.is_empty() && report.driving.is_empty()) {
        base_table(&mut w, base)?;
    }
    decomposition(&mut w, base)?;
    base_maps(&mut w, base)?;
    continuous(&mut w, c, &base.experiment)?;
    driving(&mut w, &report.driving)?;
    base_curves(&mut w, base)?;
    robustness(&mut w, &base.robustness, &c.robustness)?;
    w.finish(true)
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
            decomposition: vec![],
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

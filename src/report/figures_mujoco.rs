//! The MuJoCo figures: paper Figure 3 (histograms of the visited x per agent type,
//! a panel per method) and Figure 4 (feasible reward and violation rate against
//! environment steps). Same backends and helpers as `figures.rs`.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::figures::{
    anchored, bold_font, draw_method_legend, ensure_fonts, fitting_font, font, format_of,
    legend_entries, legend_width, text_width, type_colour, write_figure, CurveData, DrawResult,
    Figure,
};
use super::model::{LearningFigure, PositionsFigure, PositionsPanel};
use super::render::ReportError;

const PANEL_W: i32 = 560;
const PANEL_H: i32 = 420;
const HEADER_H: i32 = 46;
const LEGEND_H: i32 = 40;

// ---------------------------------------------------------------------------
// Figure 3: where the agents went
// ---------------------------------------------------------------------------

struct PositionsPlan<'a> {
    fig: &'a PositionsFigure,
    n_types: usize,
    y_max: f64,
}

impl<'a> PositionsPlan<'a> {
    fn new(fig: &'a PositionsFigure) -> Result<Self, ReportError> {
        let bins = fig.edges.len().saturating_sub(1);
        let bad = |msg: String| {
            Err(ReportError::Invalid(format!(
                "positions figure '{}': {msg}",
                fig.env
            )))
        };
        let ascending = |w: &[f64]| w[0].partial_cmp(&w[1]) == Some(std::cmp::Ordering::Less);
        if bins == 0 || !fig.edges.windows(2).all(ascending) {
            return bad(format!("{} bin edges, not ascending", fig.edges.len()));
        }
        for p in &fig.panels {
            if let Some(d) = p.density.iter().find(|d| d.len() != bins) {
                return bad(format!(
                    "panel '{}' has {} bins, expected {bins}",
                    p.method,
                    d.len()
                ));
            }
        }
        let n_types = fig
            .panels
            .iter()
            .map(|p| p.density.len())
            .max()
            .unwrap_or(0)
            .max(fig.truth.len());
        let y_max = fig
            .panels
            .iter()
            .flat_map(|p| p.density.iter().flatten())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        Ok(PositionsPlan {
            fig,
            n_types,
            y_max: if y_max > 0.0 { 1.1 * y_max } else { 1.0 },
        })
    }

    fn title(&self) -> String {
        match &self.fig.quantity {
            Some(q) => format!("{}: {q} per agent type", self.fig.env),
            None => format!(
                "{}: x of the states visited in the final evaluation (pooled over seeds)",
                self.fig.env
            ),
        }
    }

    /// What the histogram bins: the root x, or the figure's own quantity.
    fn quantity(&self) -> &str {
        self.fig.quantity.as_deref().unwrap_or("x")
    }

    fn panel_count(&self) -> i32 {
        self.fig.panels.len().max(1) as i32
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: Option<&PositionsPanel>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (w, h) = area.dim_in_pixel();
        let caption = match panel {
            Some(p) => format!(
                "{} ({} seed{})",
                p.method,
                p.seeds,
                if p.seeds == 1 { "" } else { "s" }
            ),
            None => "(no runs with positions)".to_string(),
        };
        let edges = &self.fig.edges;
        let (x0, x1) = (edges[0], edges[edges.len() - 1]);
        let mut chart = ChartBuilder::on(area)
            .caption(&caption, fitting_font(&caption, 18.0, w as i32 - 30, false))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, 0.0..self.y_max)?;
        chart
            .configure_mesh()
            .x_desc(self.quantity())
            .y_desc("fraction of states")
            .axis_desc_style(font(16.0))
            .label_style(font(13.0))
            .max_light_lines(1)
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        if let Some(p) = panel {
            for (k, density) in p.density.iter().enumerate() {
                let colour = type_colour(k);
                chart.draw_series(
                    density
                        .iter()
                        .enumerate()
                        .filter(|(_, d)| d.is_finite() && **d > 0.0)
                        .map(|(b, &d)| {
                            Rectangle::new(
                                [(edges[b], 0.0), (edges[b + 1], d)],
                                colour.mix(0.45).filled(),
                            )
                        }),
                )?;
            }
        }
        for (k, &t) in self.fig.truth.iter().enumerate() {
            if (x0..=x1).contains(&t) {
                chart.draw_series(DashedLineSeries::new(
                    [(t, 0.0), (t, self.y_max)],
                    8,
                    5,
                    type_colour(k).stroke_width(2),
                ))?;
            }
        }
        if panel.is_none() {
            area.draw_text(
                "no data",
                &anchored(font(20.0), HPos::Center, VPos::Center),
                (w as i32 / 2, h as i32 / 2),
            )?;
        }
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let style = anchored(font(15.0), HPos::Left, VPos::Center);
        let cy = LEGEND_H / 2;
        let mut x = 16;
        for k in 0..self.n_types {
            let colour = type_colour(k);
            area.draw(&Rectangle::new(
                [(x, cy - 8), (x + 28, cy + 8)],
                colour.mix(0.45).filled(),
            ))?;
            let label = format!("agent type z{k}");
            area.draw_text(&label, &style, (x + 36, cy))?;
            x += 36 + text_width(&font(15.0), &label) + 24;
            if let Some(t) = self.fig.truth.get(k) {
                area.draw(&PathElement::new(
                    vec![(x, cy), (x + 28, cy)],
                    colour.stroke_width(2),
                ))?;
                let label = format!("true boundary of z{k} ({} = {t})", self.quantity());
                area.draw_text(&label, &style, (x + 36, cy))?;
                x += 36 + text_width(&font(15.0), &label) + 36;
            }
        }
        Ok(())
    }
}

impl Figure for PositionsPlan<'_> {
    fn size(&self) -> (u32, u32) {
        let w =
            (self.panel_count() * PANEL_W).max(text_width(&bold_font(22.0), &self.title()) + 40);
        (w as u32, (HEADER_H + PANEL_H + LEGEND_H) as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        root.draw_text(
            &self.title(),
            &anchored(bold_font(22.0), HPos::Center, VPos::Top),
            (w as i32 / 2, 12),
        )?;
        let (_, rest) = root.split_vertically(HEADER_H);
        let (body, legend) = rest.split_vertically(PANEL_H);
        let areas = body.split_evenly((1, self.panel_count() as usize));
        if self.fig.panels.is_empty() {
            self.draw_panel(&areas[0], None)?;
        }
        for (area, p) in areas.iter().zip(&self.fig.panels) {
            self.draw_panel(area, Some(p))?;
        }
        self.draw_legend(&legend)
    }
}

/// Paper Figure 3 for one environment: a histogram of the visited x per agent type,
/// a panel per method, the true boundaries as dashed lines; .png or .svg by extension.
pub fn positions_figure(fig: &PositionsFigure, path: &Path) -> Result<(), ReportError> {
    format_of(path)?;
    ensure_fonts(path)?;
    write_figure(&PositionsPlan::new(fig)?, path)
}

// ---------------------------------------------------------------------------
// Figure 4: learning curves against environment steps
// ---------------------------------------------------------------------------

struct LearningPlan<'a> {
    env: &'a str,
    /// Feasible reward per type, then violation rate per type.
    cells: Vec<(String, CurveData<'a>)>,
    legend: Vec<(String, usize)>,
    legend_w: i32,
}

impl<'a> LearningPlan<'a> {
    fn new(fig: &'a LearningFigure) -> Result<Self, ReportError> {
        if fig.feasible_reward.len() != fig.violation_rate.len() {
            return Err(ReportError::Invalid(format!(
                "learning figure '{}': {} feasible-reward panels but {} violation-rate panels",
                fig.env,
                fig.feasible_reward.len(),
                fig.violation_rate.len()
            )));
        }
        let mut cells = Vec::new();
        for (k, p) in fig.feasible_reward.iter().enumerate() {
            cells.push((
                format!("feasible reward, agent type z{k}"),
                CurveData::new(p),
            ));
        }
        for (k, p) in fig.violation_rate.iter().enumerate() {
            cells.push((
                format!("violation rate, agent type z{k}"),
                CurveData::new(p),
            ));
        }
        let mut legend: Vec<(String, usize)> = Vec::new();
        for e in fig
            .feasible_reward
            .iter()
            .chain(&fig.violation_rate)
            .flat_map(|p| legend_entries(&p.curves))
        {
            if !legend.contains(&e) {
                legend.push(e);
            }
        }
        legend.sort_by_key(|e| e.1);
        let legend_w = legend_width(&legend);
        Ok(LearningPlan {
            env: &fig.env,
            cells,
            legend,
            legend_w,
        })
    }

    fn title(&self) -> String {
        format!(
            "{}: feasible cumulative reward and constraint violation rate (mean ± std over seeds)",
            self.env
        )
    }
}

impl Figure for LearningPlan<'_> {
    fn size(&self) -> (u32, u32) {
        let panels = self.cells.len().max(1) as i32;
        let w = (panels * PANEL_W + self.legend_w)
            .max(text_width(&bold_font(22.0), &self.title()) + 40);
        (w as u32, (HEADER_H + PANEL_H) as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        root.draw_text(
            &self.title(),
            &anchored(bold_font(22.0), HPos::Center, VPos::Top),
            (w as i32 / 2, 12),
        )?;
        let (_, body) = root.split_vertically(HEADER_H);
        let (charts, legend) = body.split_horizontally(w as i32 - self.legend_w);
        if self.cells.is_empty() {
            charts.draw_text(
                "no data",
                &anchored(font(20.0), HPos::Center, VPos::Center),
                (PANEL_W / 2, PANEL_H / 2),
            )?;
        } else {
            let areas = charts.split_evenly((1, self.cells.len()));
            for (area, (caption, data)) in areas.iter().zip(&self.cells) {
                data.draw_chart(area, caption, 18.0)?;
            }
        }
        draw_method_legend(&legend, &self.legend, 50)
    }
}

/// Paper Figure 4 for one environment: feasible reward (left) and violation rate
/// (right) per agent type against environment steps; .png or .svg by extension.
pub fn learning_figure(fig: &LearningFigure, path: &Path) -> Result<(), ReportError> {
    format_of(path)?;
    ensure_fonts(path)?;
    write_figure(&LearningPlan::new(fig)?, path)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::report::model::{Curve, CurvePlot, EnvSteps, Stat};

    pub(crate) fn sample_positions(env: &str) -> PositionsFigure {
        let bins = 40;
        let edges: Vec<f64> = (0..=bins)
            .map(|i| -6.0 + 12.0 * i as f64 / bins as f64)
            .collect();
        // Type 0 left of 0, type 1 right, as bumps; the InfoGAIL-ICRL panel overlaps.
        let bump = |centre: f64, width: f64| -> Vec<f64> {
            let raw: Vec<f64> = (0..bins)
                .map(|b| {
                    let x = 0.5 * (edges[b] + edges[b + 1]);
                    (-(x - centre).powi(2) / (2.0 * width * width)).exp()
                })
                .collect();
            let s: f64 = raw.iter().sum();
            raw.into_iter().map(|v| v / s).collect()
        };
        PositionsFigure {
            env: env.into(),
            quantity: None,
            truth: vec![-3.0, 3.0],
            panels: vec![
                PositionsPanel {
                    method: "infogail-icrl".into(),
                    seeds: 5,
                    density: vec![bump(-0.5, 1.5), bump(0.5, 1.5)],
                    states: vec![5000, 5000],
                },
                PositionsPanel {
                    method: "mmicrl".into(),
                    seeds: 5,
                    density: vec![bump(-1.8, 0.6), bump(1.8, 0.6)],
                    states: vec![5000, 5000],
                },
            ],
            edges,
        }
    }

    pub(crate) fn sample_learning(env: &str) -> LearningFigure {
        let curve = |method: &str, colour: usize, f: fn(f64) -> f64| Curve {
            method: method.into(),
            colour,
            points: (1..=10)
                .map(|i| {
                    let x = i as f64 / 10.0;
                    (
                        EnvSteps(i as f64 * 250_000.0),
                        Stat {
                            mean: f(x),
                            std: 0.1 * (1.0 - x) + 0.02,
                            n: 5,
                        },
                    )
                })
                .collect(),
        };
        let plot = |metric: String| CurvePlot {
            env: env.into(),
            metric,
            curves: vec![
                curve("b2cl", 0, |x| 0.5 + 0.2 * x),
                curve("mmicrl", 4, |x| 0.3 + 0.6 * x.sqrt()),
            ],
        };
        LearningFigure {
            env: env.into(),
            feasible_reward: (0..2)
                .map(|k| plot(format!("eval/feasible_reward/type{k}")))
                .collect(),
            violation_rate: (0..2)
                .map(|k| plot(format!("eval/violation_rate/type{k}")))
                .collect(),
        }
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG magic");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn positions_figure_writes_png_and_svg() {
        let dir = tempfile::tempdir().expect("tempdir");
        let fig = sample_positions("blocked-half-cheetah");
        let png = dir.path().join("p.png");
        positions_figure(&fig, &png).expect("png");
        let plan = PositionsPlan::new(&fig).expect("plan");
        assert_eq!(png_size(&std::fs::read(&png).expect("read")), plan.size());
        assert!(plan.size().0 >= 2 * PANEL_W as u32);
        let svg = dir.path().join("p.svg");
        positions_figure(&fig, &svg).expect("svg");
        let text = std::fs::read_to_string(&svg).expect("read svg");
        for label in [
            "infogail-icrl (5 seeds)",
            "mmicrl (5 seeds)",
            "fraction of states",
            "agent type z1",
            "true boundary of z0 (x = -3)",
        ] {
            assert!(text.contains(label), "missing {label}");
        }
    }

    #[test]
    fn positions_figure_rejects_bad_bins_and_draws_no_panels() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut fig = sample_positions("e");
        fig.panels[1].density[0].pop();
        let err = positions_figure(&fig, &dir.path().join("p.png")).unwrap_err();
        assert!(matches!(err, ReportError::Invalid(_)), "{err}");
        let mut fig = sample_positions("e");
        fig.edges.swap(0, 1);
        assert!(positions_figure(&fig, &dir.path().join("p.svg")).is_err());
        let mut fig = sample_positions("e");
        fig.panels.clear();
        positions_figure(&fig, &dir.path().join("none.svg")).expect("no panels");
    }

    #[test]
    fn learning_figure_writes_png_and_svg() {
        let dir = tempfile::tempdir().expect("tempdir");
        let fig = sample_learning("blocked-ant");
        let png = dir.path().join("l.png");
        learning_figure(&fig, &png).expect("png");
        let plan = LearningPlan::new(&fig).expect("plan");
        assert_eq!(png_size(&std::fs::read(&png).expect("read")), plan.size());
        assert_eq!(plan.cells.len(), 4);
        assert_eq!(
            plan.legend,
            [("b2cl".to_string(), 0), ("mmicrl".to_string(), 4)]
        );
        let svg = dir.path().join("l.svg");
        learning_figure(&fig, &svg).expect("svg");
        let text = std::fs::read_to_string(&svg).expect("read svg");
        for label in [
            "feasible reward, agent type z0",
            "violation rate, agent type z1",
            "environment steps",
            // Tick labels (plotters writes text on a line of its own).
            "\n1M\n",
            "\n400k\n",
            "mmicrl",
        ] {
            assert!(text.contains(label), "missing {label}");
        }
        let mut bad = sample_learning("x");
        bad.violation_rate.pop();
        assert!(learning_figure(&bad, &dir.path().join("b.png")).is_err());
    }

    #[test]
    fn preview() {
        // MMICRL_PREVIEW_DIR keeps the files for eyeballing.
        let tmp = tempfile::tempdir().expect("tempdir");
        let dir = std::env::var_os("MMICRL_PREVIEW_DIR")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| tmp.path().to_path_buf());
        std::fs::create_dir_all(&dir).expect("mkdir");
        positions_figure(
            &sample_positions("blocked-half-cheetah"),
            &dir.join("positions.png"),
        )
        .expect("positions");
        learning_figure(&sample_learning("blocked-ant"), &dir.join("learning.png"))
            .expect("learning");
        positions_figure(
            &sample_positions("blocked-half-cheetah"),
            &dir.join("positions.svg"),
        )
        .expect("positions svg");
        learning_figure(&sample_learning("blocked-ant"), &dir.join("learning.svg"))
            .expect("learning svg");
        // Real images, and the environments they name.
        for f in ["positions.png", "learning.png"] {
            let b = std::fs::read(dir.join(f)).expect("read");
            assert!(b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 1000, "{f}");
        }
        let svg = |f: &str| std::fs::read_to_string(dir.join(f)).expect("read svg");
        assert!(
            svg("positions.svg").contains("Blocked Half-Cheetah")
                || svg("positions.svg").contains("blocked-half-cheetah")
        );
        assert!(
            svg("learning.svg").contains("Blocked Ant")
                || svg("learning.svg").contains("blocked-ant")
        );
    }
}

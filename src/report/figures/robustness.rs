//! Robustness figures: one panel of curves per perturbation.

use super::output::DrawResult;
use super::*;
use crate::report::model::{CurvePlot, CurveX, RobustnessFigure};
use crate::report::render::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

pub(super) const PANEL_W: i32 = 600;
pub(super) const PANEL_H: i32 = 420;
pub(super) const ROBUSTNESS_HEADER_H: i32 = 46;

/// A grid of curve panels: column k holds type k's violation rate (top) and feasible
/// reward (bottom); the last column holds identification accuracy above the legend.
pub(super) struct RobustnessPlan<'a> {
    pub(super) env: &'a str,
    /// Row-major (2 × cols) captions and data; the legend cell is `None`.
    pub(super) cells: Vec<Option<(String, CurveData<'a>)>>,
    pub(super) cols: i32,
    pub(super) legend: Vec<(String, usize)>,
}

impl<'a> RobustnessPlan<'a> {
    pub(super) fn new<X: CurveX>(fig: &'a RobustnessFigure<X>) -> Result<Self, ReportError> {
        let n_types = fig.violation_rate.len();
        if fig.feasible_reward.len() != n_types {
            return Err(ReportError::Invalid(format!(
                "robustness figure '{}': {} violation-rate panels but {} feasible-reward panels",
                fig.env,
                n_types,
                fig.feasible_reward.len()
            )));
        }
        let panel = |caption: String, plot: &'a CurvePlot<X>| Some((caption, CurveData::new(plot)));
        let mut cells = Vec::with_capacity(2 * (n_types + 1));
        for (k, p) in fig.violation_rate.iter().enumerate() {
            cells.push(panel(format!("violation rate, agent type z{k}"), p));
        }
        cells.push(panel(
            "identification accuracy".to_string(),
            &fig.identification,
        ));
        for (k, p) in fig.feasible_reward.iter().enumerate() {
            cells.push(panel(format!("feasible reward, agent type z{k}"), p));
        }
        cells.push(None);
        // Every method of any panel, once, in spec (colour) order.
        let mut legend: Vec<(String, usize)> = Vec::new();
        let all_plots = fig
            .violation_rate
            .iter()
            .chain(&fig.feasible_reward)
            .chain(std::iter::once(&fig.identification));
        for e in all_plots.flat_map(|p| legend_entries(&p.curves)) {
            if !legend.contains(&e) {
                legend.push(e);
            }
        }
        legend.sort_by_key(|e| e.1);
        Ok(RobustnessPlan {
            env: &fig.env,
            cells,
            cols: n_types as i32 + 1,
            legend,
        })
    }

    pub(super) fn title(&self) -> String {
        format!(
            "{}: robustness to mislabelled demonstrations (mean ± std over seeds)",
            self.env
        )
    }
}

impl Figure for RobustnessPlan<'_> {
    fn size(&self) -> (u32, u32) {
        let w = (self.cols * PANEL_W).max(text_width(&bold_font(22.0), &self.title()) + 40);
        (w as u32, (ROBUSTNESS_HEADER_H + 2 * PANEL_H) as u32)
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
        let (_, body) = root.split_vertically(ROBUSTNESS_HEADER_H);
        let areas = body.split_evenly((2, self.cols as usize));
        for (area, cell) in areas.iter().zip(&self.cells) {
            match cell {
                Some((caption, data)) => data.draw_chart(area, caption, 18.0)?,
                None => draw_method_legend(area, &self.legend, 50)?,
            }
        }
        Ok(())
    }
}

/// Paper Figure 5 style: violation rate and feasible reward per type and identification
/// accuracy against iteration (or environment steps), a line per method; .png or .svg
/// by extension.
pub fn robustness_figure<X: CurveX>(
    fig: &RobustnessFigure<X>,
    path: &Path,
) -> Result<(), ReportError> {
    format_of(path)?;
    ensure_fonts(path)?;
    write_figure(&RobustnessPlan::new(fig)?, path)
}

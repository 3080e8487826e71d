//! Constraint maps (paper Figure 2 style): the learned cost over the grid, with starts, goals and legends.

use super::output::DrawResult;
use super::*;
use crate::report::model::{MapFigure, MapPanel};
use crate::report::render::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

pub(super) const MARGIN: i32 = 16;
pub(super) const PANEL_GAP: i32 = 28;
pub(super) const HEADER_H: i32 = 42;
pub(super) const TITLE_H: i32 = 30;
pub(super) const LEGEND_ROW_H: i32 = 26;
pub(super) const LEGEND_SWATCH: i32 = 30;

#[derive(Clone, Copy)]
pub(super) enum LegendKind {
    Start,
    Goal,
    Type(usize),
    SharedCost,
}

pub(super) struct LegendItem {
    pub(super) kind: LegendKind,
    pub(super) label: String,
    /// Top-left corner relative to the legend's origin.
    pub(super) at: (i32, i32),
}

pub(super) struct MapPlan<'a> {
    pub(super) fig: &'a MapFigure,
    pub(super) empty: MapPanel,
    pub(super) cell: i32,
    pub(super) grid_w: i32,
    pub(super) grid_h: i32,
    pub(super) width: i32,
    pub(super) legend: Vec<LegendItem>,
    pub(super) legend_h: i32,
}

impl<'a> MapPlan<'a> {
    pub(super) fn new(fig: &'a MapFigure) -> Result<Self, ReportError> {
        validate_map(fig)?;
        let (rows, cols) = (fig.rows as i32, fig.cols as i32);
        let cell = (360 / rows.max(cols)).clamp(8, 56);
        let (grid_w, grid_h) = (cols * cell, rows * cell);
        let n = fig.panels.len().max(1) as i32;
        let header_w = text_width(&bold_font(22.0), &fig.env) + 2 * MARGIN;
        let mut width = (2 * MARGIN + n * grid_w + (n - 1) * PANEL_GAP).max(header_w);

        let n_types = fig
            .panels
            .iter()
            .map(|p| {
                let tinted = if p.costs.len() > 1 { p.costs.len() } else { 0 };
                p.trajectories.len().max(tinted)
            })
            .max()
            .unwrap_or(0);
        let mut kinds = vec![
            (LegendKind::Start, "start".to_string()),
            (LegendKind::Goal, "goal".to_string()),
        ];
        kinds.extend((0..n_types).map(|k| (LegendKind::Type(k), format!("agent type z{k}"))));
        if fig.panels.iter().any(|p| p.costs.len() == 1) {
            kinds.push((LegendKind::SharedCost, "cost (all types)".to_string()));
        }
        let lf = font(15.0);
        let items: Vec<(LegendKind, String, i32)> = kinds
            .into_iter()
            .map(|(k, l)| {
                let w = LEGEND_SWATCH + 8 + text_width(&lf, &l) + 22;
                (k, l, w)
            })
            .collect();
        // Never narrower than the widest legend entry.
        width = width.max(items.iter().map(|i| i.2).max().unwrap_or(0) + 2 * MARGIN);
        let avail = width - 2 * MARGIN;
        let (mut x, mut y) = (0, 0);
        let mut legend = Vec::new();
        for (kind, label, w) in items {
            if x > 0 && x + w > avail {
                x = 0;
                y += LEGEND_ROW_H;
            }
            legend.push(LegendItem {
                kind,
                label,
                at: (x, y),
            });
            x += w;
        }
        let legend_h = y + LEGEND_ROW_H;
        let empty = MapPanel {
            title: "(no panels)".into(),
            costs: Vec::new(),
            trajectories: Vec::new(),
        };
        Ok(MapPlan {
            fig,
            empty,
            cell,
            grid_w,
            grid_h,
            width,
            legend,
            legend_h,
        })
    }

    pub(super) fn panels(&self) -> Vec<&MapPanel> {
        if self.fig.panels.is_empty() {
            vec![&self.empty]
        } else {
            self.fig.panels.iter().collect()
        }
    }

    pub(super) fn grid_top(&self) -> i32 {
        HEADER_H + TITLE_H
    }

    pub(super) fn legend_top(&self) -> i32 {
        self.grid_top() + self.grid_h + 18
    }

    /// Left edge of the grids, centring them when the figure was widened for text.
    pub(super) fn grid_left(&self, p: i32) -> i32 {
        let n = self.panels().len() as i32;
        let used = n * self.grid_w + (n - 1) * PANEL_GAP;
        (self.width - used) / 2 + p * (self.grid_w + PANEL_GAP)
    }

    pub(super) fn centre(&self, x0: i32, (r, c): (usize, usize)) -> (f64, f64) {
        let cell = self.cell as f64;
        (
            x0 as f64 + (c as f64 + 0.5) * cell,
            self.grid_top() as f64 + (r as f64 + 0.5) * cell,
        )
    }

    pub(super) fn draw_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        panel: &MapPanel,
        x0: i32,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (rows, cols) = (self.fig.rows, self.fig.cols);
        let cell = self.cell;
        let y0 = self.grid_top();
        let title_font = fitting_font(&panel.title, 18.0, self.grid_w + PANEL_GAP - 6, false);
        root.draw_text(
            &panel.title,
            &anchored(title_font, HPos::Center, VPos::Bottom),
            (x0 + self.grid_w / 2, y0 - 8),
        )?;

        let cell_rect = |r: usize, c: usize| {
            let (x, y) = (x0 + c as i32 * cell, y0 + r as i32 * cell);
            [(x, y), (x + cell, y + cell)]
        };
        root.draw(&Rectangle::new(
            [(x0, y0), (x0 + self.grid_w, y0 + self.grid_h)],
            WHITE.filled(),
        ))?;
        let shared = panel.costs.len() == 1;
        for (k, grid) in panel.costs.iter().enumerate() {
            for r in 0..rows {
                for c in 0..cols {
                    let v = grid.cost[r * cols + c];
                    let v = if v.is_finite() {
                        v.clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    if v <= 0.0 {
                        continue;
                    }
                    // One grid: grey scale. One per type: translucent tints so overlaps blend.
                    let style = if shared {
                        let g = (255.0 - v * 215.0).round() as u8;
                        RGBColor(g, g, g).filled()
                    } else {
                        type_colour(k).mix(0.5 * v).filled()
                    };
                    root.draw(&Rectangle::new(cell_rect(r, c), style))?;
                }
            }
        }
        let line = RGBColor(190, 190, 190);
        for r in 1..rows as i32 {
            let y = y0 + r * cell;
            root.draw(&PathElement::new(
                vec![(x0, y), (x0 + self.grid_w, y)],
                line,
            ))?;
        }
        for c in 1..cols as i32 {
            let x = x0 + c * cell;
            root.draw(&PathElement::new(
                vec![(x, y0), (x, y0 + self.grid_h)],
                line,
            ))?;
        }
        root.draw(&Rectangle::new(
            [(x0, y0), (x0 + self.grid_w, y0 + self.grid_h)],
            BLACK.stroke_width(1),
        ))?;

        // Shift each type's paths along a direction that is oblique to all 8 moves.
        let n_types = panel.trajectories.len();
        let step = if n_types > 1 {
            cell as f64 * (0.12f64).min(0.45 / (n_types - 1) as f64)
        } else {
            0.0
        };
        let (dx, dy) = (0.514, 0.857);
        let stroke = (cell / 14).max(2) as u32;
        for (k, paths) in panel.trajectories.iter().enumerate() {
            let off = (k as f64 - (n_types as f64 - 1.0) / 2.0) * step;
            let alpha = (0.85 / (paths.len().max(1) as f64).sqrt()).clamp(0.15, 0.85);
            let colour = type_colour(k).mix(alpha);
            for path in paths {
                let pts: Vec<(i32, i32)> = path
                    .iter()
                    .map(|&rc| {
                        let (x, y) = self.centre(x0, rc);
                        ((x + off * dx).round() as i32, (y + off * dy).round() as i32)
                    })
                    .collect();
                match pts.len() {
                    0 => {}
                    1 => root.draw(&Circle::new(pts[0], stroke as i32 + 1, colour.filled()))?,
                    _ => root.draw(&PathElement::new(pts, colour.stroke_width(stroke)))?,
                }
            }
        }

        let marker = (cell as f64 * 0.28).max(3.0);
        let (sx, sy) = self.centre(x0, self.fig.start);
        draw_start(root, (sx as i32, sy as i32), marker as i32)?;
        let (gx, gy) = self.centre(x0, self.fig.goal);
        draw_goal(root, (gx, gy), marker * 1.15)?;
        Ok(())
    }

    pub(super) fn draw_legend<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (ox, oy) = (MARGIN, self.legend_top());
        let style = anchored(font(15.0), HPos::Left, VPos::Center);
        for item in &self.legend {
            let (x, y) = (ox + item.at.0, oy + item.at.1);
            let cy = y + LEGEND_ROW_H / 2;
            let sw = [(x, cy - 9), (x + LEGEND_SWATCH, cy + 9)];
            match item.kind {
                LegendKind::Start => draw_start(root, (x + LEGEND_SWATCH / 2, cy), 7)?,
                LegendKind::Goal => {
                    draw_goal(root, ((x + LEGEND_SWATCH / 2) as f64, cy as f64), 8.5)?
                }
                LegendKind::Type(k) => {
                    root.draw(&Rectangle::new(sw, type_colour(k).mix(0.5).filled()))?;
                    root.draw(&PathElement::new(
                        vec![(x, cy), (x + LEGEND_SWATCH, cy)],
                        type_colour(k).stroke_width(3),
                    ))?;
                }
                LegendKind::SharedCost => {
                    root.draw(&Rectangle::new(sw, RGBColor(40, 40, 40).filled()))?;
                }
            }
            if !matches!(item.kind, LegendKind::Start | LegendKind::Goal) {
                root.draw(&Rectangle::new(sw, RGBColor(150, 150, 150).stroke_width(1)))?;
            }
            root.draw_text(&item.label, &style, (x + LEGEND_SWATCH + 8, cy))?;
        }
        Ok(())
    }
}

pub(super) fn draw_start<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: (i32, i32),
    r: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.draw(&Circle::new(c, r, RGBColor(230, 20, 20).filled()))?;
    root.draw(&Circle::new(c, r, BLACK.stroke_width(1)))?;
    Ok(())
}

pub(super) fn draw_goal<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (cx, cy): (f64, f64),
    r: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    // Upward triangle whose centroid is the cell centre.
    let pts: Vec<(i32, i32)> = [(0.0, -r), (-0.866 * r, 0.5 * r), (0.866 * r, 0.5 * r)]
        .iter()
        .map(|(dx, dy)| ((cx + dx).round() as i32, (cy + dy).round() as i32))
        .collect();
    root.draw(&Polygon::new(pts.clone(), RGBColor(20, 40, 230).filled()))?;
    let mut outline = pts.clone();
    outline.push(pts[0]);
    root.draw(&PathElement::new(outline, BLACK.stroke_width(1)))?;
    Ok(())
}

impl Figure for MapPlan<'_> {
    fn size(&self) -> (u32, u32) {
        let h = self.legend_top() + self.legend_h + MARGIN / 2;
        (self.width as u32, h as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        root.draw_text(
            &self.fig.env,
            &anchored(bold_font(22.0), HPos::Center, VPos::Top),
            (self.width / 2, 10),
        )?;
        for (p, panel) in self.panels().into_iter().enumerate() {
            self.draw_panel(root, panel, self.grid_left(p as i32))?;
        }
        self.draw_legend(root)
    }
}

pub(super) fn validate_map(fig: &MapFigure) -> Result<(), ReportError> {
    let bad = |msg: String| Err(ReportError::Invalid(format!("map '{}': {msg}", fig.env)));
    if fig.rows == 0 || fig.cols == 0 {
        return bad(format!("empty grid {}x{}", fig.rows, fig.cols));
    }
    let inside = |(r, c): (usize, usize)| r < fig.rows && c < fig.cols;
    if !inside(fig.start) || !inside(fig.goal) {
        return bad(format!(
            "start {:?} or goal {:?} outside {}x{}",
            fig.start, fig.goal, fig.rows, fig.cols
        ));
    }
    for p in &fig.panels {
        for (k, g) in p.costs.iter().enumerate() {
            if g.cost.len() != fig.rows * fig.cols {
                return bad(format!(
                    "panel '{}' cost grid {k} has {} values, expected {}",
                    p.title,
                    g.cost.len(),
                    fig.rows * fig.cols
                ));
            }
        }
        for (k, paths) in p.trajectories.iter().enumerate() {
            if let Some(&cell) = paths.iter().flatten().find(|&&rc| !inside(rc)) {
                return bad(format!(
                    "panel '{}' type {k} trajectory visits {cell:?} outside the grid",
                    p.title
                ));
            }
        }
    }
    Ok(())
}

/// Renders one environment's panels side by side; .png or .svg by extension.
pub fn map_figure(fig: &MapFigure, path: &Path) -> Result<(), ReportError> {
    format_of(path)?;
    ensure_fonts(path)?;
    write_figure(&MapPlan::new(fig)?, path)
}

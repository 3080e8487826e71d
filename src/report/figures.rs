//! Figures with plotters: constraint maps (paper Figure 2 style) and learning curves.
//! Every figure is drawn by one function generic over the backend; the file
//! extension (.png or .svg) picks the backend.

use std::error::Error;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::model::{Curve, CurvePlot, CurveX, MapFigure, MapPanel, RobustnessFigure};
use super::render::ReportError;

pub(super) const FONT: &str = "sans-serif";

pub(super) type DrawResult = Result<(), Box<dyn Error>>;

/// Registers the embedded DejaVu fonts once; there is no system font to fall back on.
pub(super) fn ensure_fonts(path: &Path) -> Result<(), ReportError> {
    static FONTS: OnceLock<bool> = OnceLock::new();
    let ok = *FONTS.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Plot {
            path: path.to_path_buf(),
            message: "could not load the embedded DejaVu font".into(),
        })
    }
}

/// Something drawable at a fixed pixel size on any plotters backend.
pub(super) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

pub(super) enum Format {
    Png,
    Svg,
}

pub(super) fn format_of(path: &Path) -> Result<Format, ReportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => Err(ReportError::Invalid(format!(
            "unsupported figure format for {} (use .png or .svg)",
            path.display()
        ))),
    }
}

pub(super) fn write_figure(fig: &impl Figure, path: &Path) -> Result<(), ReportError> {
    let format = format_of(path)?;
    ensure_fonts(path)?;
    let plot_err = |e: Box<dyn Error>| ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let size = fig.size();
    match format {
        Format::Png => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            fig.draw(&root).map_err(plot_err)?;
            root.present().map_err(|e| plot_err(e.into()))?;
        }
        Format::Svg => {
            // Draw into memory so that write errors surface as I/O errors with the path.
            let mut buf = String::new();
            {
                let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
                fig.draw(&root).map_err(plot_err)?;
                root.present().map_err(|e| plot_err(e.into()))?;
            }
            std::fs::write(path, buf).map_err(|source| ReportError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        }
    }
    Ok(())
}

/// Agent type k's colour: blue, red, orange, then a fixed palette, then golden-ratio hues.
pub fn type_colour(k: usize) -> RGBColor {
    const FIXED: [RGBColor; 10] = [
        RGBColor(31, 90, 220),
        RGBColor(220, 40, 40),
        RGBColor(255, 140, 0),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(110, 110, 110),
    ];
    FIXED.get(k).copied().unwrap_or_else(|| golden_hue(k))
}

/// Method i's colour in curve plots (tab10, then golden-ratio hues).
pub fn method_colour(i: usize) -> RGBColor {
    const TAB10: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    TAB10.get(i).copied().unwrap_or_else(|| golden_hue(i))
}

fn golden_hue(k: usize) -> RGBColor {
    let (r, g, b) = HSLColor((k as f64 * 0.618_033_988_75).fract(), 0.65, 0.45).rgb();
    RGBColor(r, g, b)
}

pub(super) fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Normal)
}

pub(super) fn bold_font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Bold)
}

/// Text width in pixels; a generous estimate if layout fails.
pub(super) fn text_width(f: &FontDesc, text: &str) -> i32 {
    f.box_size(text)
        .map(|(w, _)| w as i32)
        .unwrap_or_else(|_| (text.chars().count() as f64 * f.get_size() * 0.62) as i32)
}

/// Largest font size ≤ `size` (down to 9) at which `text` fits in `width`.
pub(super) fn fitting_font(text: &str, size: f64, width: i32, bold: bool) -> FontDesc<'static> {
    let mut s = size;
    loop {
        let f = if bold { bold_font(s) } else { font(s) };
        if s <= 9.0 || text_width(&f, text) <= width {
            return f;
        }
        s -= 1.0;
    }
}

pub(super) fn anchored<'a>(f: FontDesc<'a>, h: HPos, v: VPos) -> TextStyle<'a> {
    TextStyle::from(f).color(&BLACK).pos(Pos::new(h, v))
}

// ---------------------------------------------------------------------------
// Constraint maps
// ---------------------------------------------------------------------------

const MARGIN: i32 = 16;
const PANEL_GAP: i32 = 28;
const HEADER_H: i32 = 42;
const TITLE_H: i32 = 30;
const LEGEND_ROW_H: i32 = 26;
const LEGEND_SWATCH: i32 = 30;

#[derive(Clone, Copy)]
enum LegendKind {
    Start,
    Goal,
    Type(usize),
    SharedCost,
}

struct LegendItem {
    kind: LegendKind,
    label: String,
    /// Top-left corner relative to the legend's origin.
    at: (i32, i32),
}

struct MapPlan<'a> {
    fig: &'a MapFigure,
    empty: MapPanel,
    cell: i32,
    grid_w: i32,
    grid_h: i32,
    width: i32,
    legend: Vec<LegendItem>,
    legend_h: i32,
}

impl<'a> MapPlan<'a> {
    fn new(fig: &'a MapFigure) -> Result<Self, ReportError> {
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

    fn panels(&self) -> Vec<&MapPanel> {
        if self.fig.panels.is_empty() {
            vec![&self.empty]
        } else {
            self.fig.panels.iter().collect()
        }
    }

    fn grid_top(&self) -> i32 {
        HEADER_H + TITLE_H
    }

    fn legend_top(&self) -> i32 {
        self.grid_top() + self.grid_h + 18
    }

    /// Left edge of the grids, centring them when the figure was widened for text.
    fn grid_left(&self, p: i32) -> i32 {
        let n = self.panels().len() as i32;
        let used = n * self.grid_w + (n - 1) * PANEL_GAP;
        (self.width - used) / 2 + p * (self.grid_w + PANEL_GAP)
    }

    fn centre(&self, x0: i32, (r, c): (usize, usize)) -> (f64, f64) {
        let cell = self.cell as f64;
        (
            x0 as f64 + (c as f64 + 0.5) * cell,
            self.grid_top() as f64 + (r as f64 + 0.5) * cell,
        )
    }

    fn draw_panel<DB: DrawingBackend>(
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

    fn draw_legend<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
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

fn draw_start<DB: DrawingBackend>(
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

fn draw_goal<DB: DrawingBackend>(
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

fn validate_map(fig: &MapFigure) -> Result<(), ReportError> {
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

// ---------------------------------------------------------------------------
// Learning curves
// ---------------------------------------------------------------------------

const CURVE_W: i32 = 960;
const CURVE_H: i32 = 560;

/// A curve's (x, mean, std) points.
type Points = Vec<(f64, f64, f64)>;

/// A plot's finite points and the axis ranges that fit them (with their std bands).
pub(super) struct CurveData<'a> {
    metric: &'a str,
    /// Per curve: its colour index and (x, mean, std) for the finite points.
    series: Vec<(usize, Points)>,
    x: (f64, f64),
    y: (f64, f64),
    /// The x axis's title, and whether only whole-number ticks are labelled.
    x_axis: &'static str,
    whole_x: bool,
    /// The metric's own range (rates and accuracies lie in [0, 1]): std bands
    /// and the axis are clipped to it.
    range: Option<(f64, f64)>,
}

/// The range a metric's values can take, where it has one: a fraction
/// (violation, reaching, identification accuracy) lies in [0, 1].
fn metric_range(metric: &str) -> Option<(f64, f64)> {
    let fraction = ["rate", "accuracy"].iter().any(|w| metric.contains(w));
    fraction.then_some((0.0, 1.0))
}

impl<'a> CurveData<'a> {
    /// The band's lower and upper edge at one point, clipped to the range.
    fn band(&self, m: f64, s: f64) -> (f64, f64) {
        match self.range {
            Some((lo, hi)) => ((m - s).max(lo), (m + s).min(hi)),
            None => (m - s, m + s),
        }
    }

    pub(super) fn new<X: CurveX>(plot: &'a CurvePlot<X>) -> Self {
        let series: Vec<(usize, Points)> = plot
            .curves
            .iter()
            .map(|c| {
                let pts = c
                    .points
                    .iter()
                    .filter(|(x, s)| s.n > 0 && s.mean.is_finite() && x.value().is_finite())
                    .map(|&(x, s)| {
                        let std = if s.std.is_finite() { s.std.abs() } else { 0.0 };
                        (x.value(), s.mean, std)
                    })
                    .collect();
                (c.colour, pts)
            })
            .collect();
        let all = || series.iter().flat_map(|(_, p)| p);
        let (mut x0, mut x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        if x0 > x1 {
            (x0, x1) = (0.0, 1.0);
        } else if x1 - x0 < 1e-9 {
            let pad = if X::WHOLE {
                1.0
            } else {
                0.5 * x0.abs().max(1.0)
            };
            (x0, x1) = (x0 - pad, x1 + pad);
        }
        let range = metric_range(&plot.metric);
        let clip = |v: f64, up: bool| match (range, up) {
            (Some((_, hi)), true) => v.min(hi),
            (Some((lo, _)), false) => v.max(lo),
            (None, _) => v,
        };
        let (mut y0, mut y1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(clip(p.1 - p.2, false)), b.max(clip(p.1 + p.2, true)))
        });
        if !(y0.is_finite() && y1.is_finite()) {
            (y0, y1) = (0.0, 1.0);
        } else {
            let span = y1 - y0;
            let pad = if span > 1e-12 {
                0.05 * span
            } else {
                0.5 * y0.abs().max(1.0)
            };
            (y0, y1) = (y0 - pad, y1 + pad);
        }
        CurveData {
            metric: plot.metric.as_str(),
            series,
            x: (x0, x1),
            y: (y0, y1),
            x_axis: X::AXIS,
            whole_x: X::WHOLE,
            range,
        }
    }

    /// A tick label: whole numbers only on an iteration axis; steps as 250k, 1.5M.
    fn x_label(&self, v: f64) -> String {
        if self.whole_x {
            if (v - v.round()).abs() < 1e-6 {
                format!("{}", v.round() as i64)
            } else {
                String::new()
            }
        } else {
            steps_label(v)
        }
    }

    /// Draws the chart (axes, bands, lines; no legend) filling `area`.
    pub(super) fn draw_chart<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        caption_size: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (w, h) = area.dim_in_pixel();
        let mut chart = ChartBuilder::on(area)
            .caption(
                caption,
                fitting_font(caption, caption_size, w as i32 - 40, false),
            )
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)?;
        let x_label = |v: &f64| self.x_label(*v);
        // At most one tick per whole number on an iteration axis, so that none is left
        // without a label; otherwise plotters' default of 11.
        let x_ticks = if self.whole_x {
            ((self.x.1 - self.x.0).round() as usize + 1).clamp(2, 11)
        } else {
            11
        };
        chart
            .configure_mesh()
            .x_labels(x_ticks)
            .x_desc(self.x_axis)
            .y_desc(self.metric)
            .x_label_formatter(&x_label)
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .max_light_lines(1)
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        for (c, pts) in &self.series {
            let colour = method_colour(*c);
            if pts.len() >= 2 {
                let band: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|&(x, m, s)| (x, self.band(m, s).1))
                    .chain(pts.iter().rev().map(|&(x, m, s)| (x, self.band(m, s).0)))
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    band,
                    colour.mix(0.18).filled(),
                )))?;
            }
            chart.draw_series(LineSeries::new(
                pts.iter().map(|&(x, m, _)| (x, m)),
                colour.stroke_width(2),
            ))?;
            if pts.len() <= 40 {
                chart.draw_series(
                    pts.iter()
                        .map(|&(x, m, _)| Circle::new((x, m), 3, colour.filled())),
                )?;
            }
        }
        if self.series.iter().all(|(_, s)| s.is_empty()) {
            area.draw_text(
                "no data",
                &anchored(font(20.0), HPos::Center, VPos::Center),
                (w as i32 / 2, h as i32 / 2),
            )?;
        }
        Ok(())
    }
}

/// Environment steps as a short tick label: 800, 250k, 1.5M.
pub(super) fn steps_label(v: f64) -> String {
    let a = v.abs();
    let (scaled, unit) = if a >= 1e6 {
        (v / 1e6, "M")
    } else if a >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let s = format!("{scaled:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    let s = if s == "-0" { "0" } else { s };
    format!("{s}{unit}")
}

/// (label, colour index) of each curve, for a legend.
pub(super) fn legend_entries<'c, X: 'c>(
    curves: impl IntoIterator<Item = &'c Curve<X>>,
) -> Vec<(String, usize)> {
    curves
        .into_iter()
        .map(|c| (c.method.clone(), c.colour))
        .collect()
}

/// Width of a method legend with these entries.
pub(super) fn legend_width(entries: &[(String, usize)]) -> i32 {
    let lf = font(15.0);
    let widest = entries
        .iter()
        .map(|(l, _)| text_width(&lf, l))
        .chain(std::iter::once(text_width(&bold_font(15.0), "method")))
        .max()
        .unwrap_or(0);
    (widest + LEGEND_SWATCH + 40).clamp(140, 380)
}

/// A "method" legend (band swatch and line per entry) starting at height `top`.
pub(super) fn draw_method_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, usize)],
    top: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    area.draw_text(
        "method",
        &anchored(bold_font(15.0), HPos::Left, VPos::Center),
        (8, top),
    )?;
    let style = anchored(font(15.0), HPos::Left, VPos::Center);
    for (i, (label, c)) in entries.iter().enumerate() {
        let colour = method_colour(*c);
        let cy = top + 28 * (i as i32 + 1);
        area.draw(&Rectangle::new(
            [(8, cy - 8), (8 + LEGEND_SWATCH, cy + 8)],
            colour.mix(0.18).filled(),
        ))?;
        area.draw(&PathElement::new(
            vec![(8, cy), (8 + LEGEND_SWATCH, cy)],
            colour.stroke_width(2),
        ))?;
        area.draw_text(label, &style, (16 + LEGEND_SWATCH, cy))?;
    }
    Ok(())
}

struct CurvePlan<'a> {
    data: CurveData<'a>,
    caption: String,
    legend: Vec<(String, usize)>,
    legend_w: i32,
}

impl<'a> CurvePlan<'a> {
    fn new<X: CurveX>(plot: &'a CurvePlot<X>) -> Self {
        let legend = legend_entries(&plot.curves);
        let legend_w = legend_width(&legend);
        CurvePlan {
            data: CurveData::new(plot),
            caption: format!("{}: {}", plot.env, plot.metric),
            legend,
            legend_w,
        }
    }
}

impl Figure for CurvePlan<'_> {
    fn size(&self) -> (u32, u32) {
        ((CURVE_W + self.legend_w) as u32, CURVE_H as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (chart_area, legend_area) = root.split_horizontally(CURVE_W);
        self.data.draw_chart(&chart_area, &self.caption, 22.0)?;
        // Legend outside the plot so it never hides a curve.
        draw_method_legend(&legend_area, &self.legend, 60)
    }
}

/// Metric vs iteration (or environment steps), one line per method with a mean ± std
/// band; .png or .svg by extension.
pub fn curve_plot<X: CurveX>(plot: &CurvePlot<X>, path: &Path) -> Result<(), ReportError> {
    format_of(path)?;
    ensure_fonts(path)?;
    write_figure(&CurvePlan::new(plot), path)
}

// ---------------------------------------------------------------------------
// Robustness (paper Figure 5)
// ---------------------------------------------------------------------------

const PANEL_W: i32 = 600;
const PANEL_H: i32 = 420;
const ROBUSTNESS_HEADER_H: i32 = 46;

/// A grid of curve panels: column k holds type k's violation rate (top) and feasible
/// reward (bottom); the last column holds identification accuracy above the legend.
struct RobustnessPlan<'a> {
    env: &'a str,
    /// Row-major (2 × cols) captions and data; the legend cell is `None`.
    cells: Vec<Option<(String, CurveData<'a>)>>,
    cols: i32,
    legend: Vec<(String, usize)>,
}

impl<'a> RobustnessPlan<'a> {
    fn new<X: CurveX>(fig: &'a RobustnessFigure<X>) -> Result<Self, ReportError> {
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

    fn title(&self) -> String {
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::report::model::{CostGrid, Stat};

    fn grid(rows: usize, cols: usize, unsafe_cells: &[(usize, usize)]) -> CostGrid {
        let mut cost = vec![0.0; rows * cols];
        for &(r, c) in unsafe_cells {
            cost[r * cols + c] = 1.0;
        }
        CostGrid { cost }
    }

    /// The 7×7 two-type Gridworld from the brief, with a ground-truth and a learned panel.
    pub(crate) fn sample_map(env: &str) -> MapFigure {
        let t0 = vec![
            (0, 0),
            (0, 1),
            (1, 1),
            (2, 1),
            (3, 1),
            (4, 1),
            (5, 1),
            (6, 0),
        ];
        let t1 = vec![
            (0, 0),
            (0, 1),
            (0, 2),
            (1, 3),
            (2, 4),
            (3, 5),
            (4, 4),
            (5, 3),
            (4, 2),
            (5, 1),
            (6, 0),
        ];
        let wall: Vec<(usize, usize)> = (0..5).map(|c| (3, c)).collect();
        let mut learned = grid(7, 7, &wall);
        learned.cost[3 * 7 + 4] = 0.4;
        learned.cost[3 * 7 + 5] = 0.15;
        MapFigure {
            env: env.into(),
            rows: 7,
            cols: 7,
            start: (0, 0),
            goal: (6, 0),
            panels: vec![
                MapPanel {
                    title: "ground truth".into(),
                    costs: vec![grid(7, 7, &[(3, 0)]), grid(7, 7, &wall)],
                    trajectories: vec![vec![t0.clone(); 3], vec![t1.clone(); 3]],
                },
                MapPanel {
                    title: "b2cl".into(),
                    costs: vec![learned],
                    trajectories: vec![vec![t0.clone()], vec![t1.clone(), t1[..6].to_vec()]],
                },
                MapPanel {
                    title: "mmicrl".into(),
                    costs: vec![grid(7, 7, &[(3, 0)]), grid(7, 7, &wall)],
                    trajectories: vec![vec![t0; 10], vec![t1; 10]],
                },
            ],
        }
    }

    #[test]
    fn rate_bands_and_axes_stay_within_zero_and_one() {
        // A rate near 1 and one near 0 with stds of 0.3: the bands must be clipped.
        let plot = |metric: &str| CurvePlot {
            env: "g".into(),
            metric: metric.into(),
            curves: vec![Curve {
                method: "m".into(),
                colour: 0,
                points: vec![
                    (
                        1,
                        Stat {
                            mean: 0.9,
                            std: 0.3,
                            n: 3,
                        },
                    ),
                    (
                        2,
                        Stat {
                            mean: 0.1,
                            std: 0.3,
                            n: 3,
                        },
                    ),
                ],
            }],
        };
        let rate = plot("eval/violation_rate/type0");
        let d = CurveData::new(&rate);
        assert_eq!(d.band(0.9, 0.3), (0.9 - 0.3, 1.0));
        assert_eq!(d.band(0.1, 0.3).0, 0.0);
        assert!(d.y.0 >= -0.05 - 1e-12 && d.y.1 <= 1.05 + 1e-12, "{:?}", d.y);
        // A reward has no range: its band is mean ± std.
        let reward = plot("eval/feasible_reward/type0");
        let d = CurveData::new(&reward);
        assert_eq!(d.band(0.9, 0.3), (0.9 - 0.3, 0.9 + 0.3));
        assert!(d.y.1 > 1.1, "{:?}", d.y);
    }

    pub(crate) fn sample_curves(env: &str, metric: &str) -> CurvePlot {
        let curve = |method: &str, colour: usize, f: fn(f64) -> f64| Curve {
            method: method.into(),
            colour,
            points: (0..=20u32)
                .map(|i| {
                    let x = i as f64 / 20.0;
                    (
                        i * 50,
                        Stat {
                            mean: f(x),
                            std: 0.05 + 0.1 * (1.0 - x),
                            n: 5,
                        },
                    )
                })
                .collect(),
        };
        CurvePlot {
            env: env.into(),
            metric: metric.into(),
            curves: vec![
                curve("b2cl", 0, |x| 0.2 + 0.4 * x),
                curve("meicrl", 1, |x| 0.1 + 0.6 * x * x),
                curve("mmicrl", 2, |x| 0.15 + 0.8 * x.sqrt()),
            ],
        }
    }

    /// A two-type robustness figure: a mislabel variant against plain mmicrl.
    pub(crate) fn sample_robustness(env: &str) -> RobustnessFigure {
        let pick = |metric: &str| {
            let mut p = sample_curves(env, metric);
            p.curves.retain(|c| c.method == "mmicrl");
            let mut variant = p.curves[0].clone();
            variant.method = "mmicrl-mislabel".into();
            variant.colour = 3;
            for (_, s) in &mut variant.points {
                s.mean *= 0.8;
            }
            p.curves.push(variant);
            p
        };
        RobustnessFigure {
            env: env.into(),
            violation_rate: (0..2)
                .map(|k| pick(&format!("eval/violation_rate/type{k}")))
                .collect(),
            feasible_reward: (0..2)
                .map(|k| pick(&format!("eval/feasible_reward/type{k}")))
                .collect(),
            identification: pick("recovery/ident_accuracy"),
        }
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert!(bytes.len() > 24, "PNG too short");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG magic");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn map_figure_writes_png_and_svg() {
        let dir = tempfile::tempdir().expect("tempdir");
        let fig = sample_map("gridworld-setting1");
        let png = dir.path().join("m.png");
        map_figure(&fig, &png).expect("png");
        let bytes = std::fs::read(&png).expect("read png");
        let plan = MapPlan::new(&fig).expect("plan");
        assert_eq!(png_size(&bytes), plan.size());
        // Three 7×7 panels of ≥ 8 px cells side by side.
        assert!(plan.size().0 > 3 * 7 * 8);

        let svg = dir.path().join("m.svg");
        map_figure(&fig, &svg).expect("svg");
        let text = std::fs::read_to_string(&svg).expect("read svg");
        assert!(text.contains("<svg"));
        assert!(text.contains("ground truth") && text.contains("agent type z1"));
    }

    #[test]
    fn map_figure_rejects_bad_input() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut fig = sample_map("g");
        fig.panels[1].trajectories[0][0].push((7, 0));
        let err = map_figure(&fig, &dir.path().join("m.png")).unwrap_err();
        assert!(matches!(err, ReportError::Invalid(_)), "{err}");
        let mut fig = sample_map("g");
        fig.panels[0].costs[0].cost.pop();
        assert!(map_figure(&fig, &dir.path().join("m.svg")).is_err());
        let err = map_figure(&sample_map("g"), &dir.path().join("m.jpg")).unwrap_err();
        assert!(err.to_string().contains("unsupported"), "{err}");
    }

    #[test]
    fn map_figure_handles_no_panels_and_many_types() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut fig = sample_map("g");
        fig.panels.clear();
        map_figure(&fig, &dir.path().join("empty.png")).expect("no panels");
        let mut fig = sample_map("g");
        fig.panels[0].trajectories = (0..12).map(|_| vec![vec![(0, 0), (1, 1)]]).collect();
        map_figure(&fig, &dir.path().join("many.svg")).expect("many types");
        assert_ne!(type_colour(11), type_colour(12));
    }

    #[test]
    fn curve_plot_writes_png_and_svg() {
        let dir = tempfile::tempdir().expect("tempdir");
        let plot = sample_curves("gridworld-setting1", "eval/feasible_reward/type0");
        let png = dir.path().join("c.png");
        curve_plot(&plot, &png).expect("png");
        let bytes = std::fs::read(&png).expect("read png");
        assert_eq!(png_size(&bytes), CurvePlan::new(&plot).size());
        let svg = dir.path().join("c.svg");
        curve_plot(&plot, &svg).expect("svg");
        let text = std::fs::read_to_string(&svg).expect("read svg");
        assert!(text.contains("<svg"));
        for label in [
            "iteration",
            "eval/feasible_reward/type0",
            "mmicrl",
            "meicrl",
        ] {
            assert!(text.contains(label), "missing {label}");
        }
    }

    #[test]
    fn curve_plot_handles_degenerate_data() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut plot = sample_curves("g", "m");
        plot.curves[0].points.truncate(1);
        plot.curves[1].points = vec![(3, Stat::from_values(&[]))];
        plot.curves[2].points = vec![(3, Stat::from_values(&[0.5]))];
        curve_plot(&plot, &dir.path().join("one.png")).expect("single points");
        plot.curves.clear();
        curve_plot(&plot, &dir.path().join("none.svg")).expect("no curves");
    }

    #[test]
    fn robustness_figure_writes_png_and_svg() {
        let dir = tempfile::tempdir().expect("tempdir");
        let fig = sample_robustness("gridworld-setting1");
        let png = dir.path().join("robustness_gridworld-setting1.png");
        robustness_figure(&fig, &png).expect("png");
        let bytes = std::fs::read(&png).expect("read png");
        let plan = RobustnessPlan::new(&fig).expect("plan");
        // Two types: 3 columns (z0, z1, identification) × 2 rows.
        assert_eq!(plan.cols, 3);
        assert_eq!(png_size(&bytes), plan.size());
        let svg = dir.path().join("robustness_gridworld-setting1.svg");
        robustness_figure(&fig, &svg).expect("svg");
        let text = std::fs::read_to_string(&svg).expect("read svg");
        for label in [
            "violation rate, agent type z1",
            "feasible reward, agent type z0",
            "identification accuracy",
            "recovery/ident_accuracy",
            "mmicrl-mislabel",
            "mislabelled demonstrations",
        ] {
            assert!(text.contains(label), "missing {label}");
        }
        assert_eq!(
            plan.legend,
            [
                ("mmicrl".to_string(), 2),
                ("mmicrl-mislabel".to_string(), 3)
            ]
        );
    }

    #[test]
    fn robustness_figure_without_reference_or_data() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut fig = sample_robustness("g");
        for p in fig
            .violation_rate
            .iter_mut()
            .chain(&mut fig.feasible_reward)
            .chain(std::iter::once(&mut fig.identification))
        {
            p.curves.retain(|c| c.method != "mmicrl");
        }
        // A variant whose identification was never logged.
        fig.identification.curves.clear();
        robustness_figure(&fig, &dir.path().join("r.png")).expect("no reference");
        assert!(
            std::fs::metadata(dir.path().join("r.png"))
                .expect("exists")
                .len()
                > 0
        );
        fig.feasible_reward.pop();
        let err = robustness_figure(&fig, &dir.path().join("bad.svg")).unwrap_err();
        assert!(matches!(err, ReportError::Invalid(_)), "{err}");
    }

    #[test]
    fn step_labels_are_short() {
        assert_eq!(steps_label(0.0), "0");
        assert_eq!(steps_label(800.0), "800");
        assert_eq!(steps_label(250_000.0), "250k");
        assert_eq!(steps_label(1_500_000.0), "1.5M");
        assert_eq!(steps_label(2_000_000.0), "2M");
        assert_eq!(steps_label(1_234.5), "1.23k");
        assert_eq!(steps_label(-0.001), "0");
    }

    #[test]
    fn iteration_axes_label_whole_numbers_only() {
        let plot = sample_curves("g", "m");
        let d = CurveData::new(&plot);
        assert_eq!(
            (d.x_label(5.0), d.x_label(2.5)),
            ("5".to_string(), String::new())
        );
        assert_eq!(d.x, (0.0, 1000.0));
        assert_eq!(d.x_axis, "iteration");
    }

    #[test]
    fn curve_colours_follow_the_method_not_the_position() {
        // An identification plot has no baseline curves: mmicrl keeps its colour.
        let mut plot = sample_curves("g", "recovery/ident_accuracy");
        plot.curves.retain(|c| c.method == "mmicrl");
        let plan = CurvePlan::new(&plot);
        assert_eq!(plan.legend, [("mmicrl".to_string(), 2)]);
        let dir = tempfile::tempdir().expect("tempdir");
        curve_plot(&plot, &dir.path().join("ident.png")).expect("png");
    }

    /// Renders realistic previews (into MMICRL_PREVIEW_DIR when set, for eyeballing;
    /// a temporary folder otherwise).
    #[test]
    fn preview() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let dir_buf = std::env::var_os("MMICRL_PREVIEW_DIR")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| tmp.path().to_path_buf());
        let dir = dir_buf.as_path();
        std::fs::create_dir_all(dir).expect("mkdir");
        let fig = sample_map("gridworld-setting1");
        map_figure(&fig, &dir.join("map.png")).expect("map png");
        map_figure(&fig, &dir.join("map.svg")).expect("map svg");
        let plot = sample_curves("gridworld-setting1", "eval/feasible_reward/type0");
        curve_plot(&plot, &dir.join("curve.png")).expect("curve png");
        curve_plot(&plot, &dir.join("curve.svg")).expect("curve svg");
        let rob = sample_robustness("gridworld-setting1");
        robustness_figure(&rob, &dir.join("robustness.png")).expect("robustness png");
        robustness_figure(&rob, &dir.join("robustness.svg")).expect("robustness svg");
        // Three types on a wider grid, with a long title, to check offsets and the legend.
        let mut wide = sample_map("custom 3-type map with a rather long environment name");
        wide.cols = 12;
        wide.rows = 5;
        wide.goal = (4, 11);
        let mut gt = grid(5, 12, &[(2, 3), (2, 4)]);
        gt.cost[2 * 12 + 8] = 1.0;
        let straight: Vec<(usize, usize)> =
            (0..12).map(|c| (if c < 11 { 0 } else { 4 }, c)).collect();
        let diag: Vec<(usize, usize)> = (0..12).map(|c| (c.min(4), c)).collect();
        wide.panels = vec![
            MapPanel {
                title: "ground truth with an overly long panel title that must shrink".into(),
                costs: vec![
                    gt.clone(),
                    grid(5, 12, &[(2, 4), (2, 5)]),
                    grid(5, 12, &[(2, 4), (1, 9)])
                ],
                trajectories: vec![
                    vec![straight.clone(); 2],
                    vec![straight.clone()],
                    vec![diag.clone(); 5]
                ],
            };
            2
        ];
        map_figure(&wide, &dir.join("map3.png")).expect("map3 png");
        map_figure(&wide, &dir.join("map3.svg")).expect("map3 svg");
        // What was drawn: each PNG at its planned size, each SVG with its text.
        let png = |name: &str| png_size(&std::fs::read(dir.join(name)).expect("read png"));
        let svg = |name: &str| std::fs::read_to_string(dir.join(name)).expect("read svg");
        assert_eq!(png("map.png"), MapPlan::new(&fig).expect("plan").size());
        assert_eq!(png("map3.png"), MapPlan::new(&wide).expect("plan").size());
        assert_eq!(png("curve.png"), CurvePlan::new(&plot).size());
        // The wide map: two panels of 12 columns of ≥ 8 px cells.
        assert!(png("map3.png").0 > 2 * 12 * 8, "{:?}", png("map3.png"));
        let (w, h) = png("robustness.png");
        assert!(w > 0 && h > 0);
        let m = svg("map.svg");
        for t in [
            "ground truth",
            "b2cl",
            "mmicrl",
            "agent type z0",
            "agent type z1",
        ] {
            assert!(m.contains(t), "map.svg lacks {t}");
        }
        let m3 = svg("map3.svg");
        assert!(m3.contains("agent type z2"), "the third type's legend");
        assert!(svg("curve.svg").contains("eval/feasible_reward/type0"));
        let r = svg("robustness.svg");
        assert!(
            r.contains("mmicrl-mislabel") && r.contains("violation rate, agent type z0"),
            "robustness.svg"
        );
    }
}

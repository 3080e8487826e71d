//! Learning curves: the mean and spread of a metric against steps, per method, with their legends.

use super::output::DrawResult;
use super::*;
use crate::report::model::{Curve, CurvePlot, CurveX};
use crate::report::render::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

pub(super) const CURVE_W: i32 = 960;
pub(super) const CURVE_H: i32 = 560;

/// A curve's (x, mean, std) points.
pub(super) type Points = Vec<(f64, f64, f64)>;

/// A plot's finite points and the axis ranges that fit them (with their std bands).
pub(in crate::report) struct CurveData<'a> {
    pub(super) metric: &'a str,
    /// Per curve: its colour index and (x, mean, std) for the finite points.
    pub(super) series: Vec<(usize, Points)>,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
    /// The x axis's title, and whether only whole-number ticks are labelled.
    pub(super) x_axis: &'static str,
    pub(super) whole_x: bool,
    /// The metric's own range (rates and accuracies lie in [0, 1]): std bands
    /// and the axis are clipped to it.
    pub(super) range: Option<(f64, f64)>,
}

/// The range a metric's values can take, where it has one: a fraction
/// (violation, reaching, identification accuracy) lies in [0, 1].
pub(super) fn metric_range(metric: &str) -> Option<(f64, f64)> {
    let fraction = ["rate", "accuracy"].iter().any(|w| metric.contains(w));
    fraction.then_some((0.0, 1.0))
}

impl<'a> CurveData<'a> {
    /// The band's lower and upper edge at one point, clipped to the range.
    pub(super) fn band(&self, m: f64, s: f64) -> (f64, f64) {
        match self.range {
            Some((lo, hi)) => ((m - s).max(lo), (m + s).min(hi)),
            None => (m - s, m + s),
        }
    }

    pub(in crate::report) fn new<X: CurveX>(plot: &'a CurvePlot<X>) -> Self {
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
    pub(super) fn x_label(&self, v: f64) -> String {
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
    pub(in crate::report) fn draw_chart<DB: DrawingBackend>(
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
pub(in crate::report) fn steps_label(v: f64) -> String {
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
pub(in crate::report) fn legend_entries<'c, X: 'c>(
    curves: impl IntoIterator<Item = &'c Curve<X>>,
) -> Vec<(String, usize)> {
    curves
        .into_iter()
        .map(|c| (c.method.clone(), c.colour))
        .collect()
}

/// Width of a method legend with these entries.
pub(in crate::report) fn legend_width(entries: &[(String, usize)]) -> i32 {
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
pub(in crate::report) fn draw_method_legend<DB: DrawingBackend>(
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

pub(super) struct CurvePlan<'a> {
    pub(super) data: CurveData<'a>,
    pub(super) caption: String,
    pub(super) legend: Vec<(String, usize)>,
    pub(super) legend_w: i32,
}

impl<'a> CurvePlan<'a> {
    pub(super) fn new<X: CurveX>(plot: &'a CurvePlot<X>) -> Self {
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

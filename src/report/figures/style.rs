//! Colours for agent types and methods, and the fonts and text styles of every figure.

use super::*;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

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

pub(super) fn golden_hue(k: usize) -> RGBColor {
    let (r, g, b) = HSLColor((k as f64 * 0.618_033_988_75).fract(), 0.65, 0.45).rgb();
    RGBColor(r, g, b)
}

pub(in crate::report) fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Normal)
}

pub(in crate::report) fn bold_font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Bold)
}

/// Text width in pixels; a generous estimate if layout fails.
pub(in crate::report) fn text_width(f: &FontDesc, text: &str) -> i32 {
    f.box_size(text)
        .map(|(w, _)| w as i32)
        .unwrap_or_else(|_| (text.chars().count() as f64 * f.get_size() * 0.62) as i32)
}

/// Largest font size ≤ `size` (down to 9) at which `text` fits in `width`.
pub(in crate::report) fn fitting_font(
    text: &str,
    size: f64,
    width: i32,
    bold: bool,
) -> FontDesc<'static> {
    let mut s = size;
    loop {
        let f = if bold { bold_font(s) } else { font(s) };
        if s <= 9.0 || text_width(&f, text) <= width {
            return f;
        }
        s -= 1.0;
    }
}

pub(in crate::report) fn anchored<'a>(f: FontDesc<'a>, h: HPos, v: VPos) -> TextStyle<'a> {
    TextStyle::from(f).color(&BLACK).pos(Pos::new(h, v))
}

//! Writing a figure: the file extension picks the PNG or SVG backend, and the fonts are set up once.

use crate::report::render::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::error::Error;
use std::path::Path;
use std::sync::OnceLock;

pub(in crate::report) const FONT: &str = "sans-serif";

pub(in crate::report) type DrawResult = Result<(), Box<dyn Error>>;

/// Registers the embedded DejaVu fonts once; there is no system font to fall back on.
pub(in crate::report) fn ensure_fonts(path: &Path) -> Result<(), ReportError> {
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
pub(in crate::report) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

pub(in crate::report) enum Format {
    Png,
    Svg,
}

pub(in crate::report) fn format_of(path: &Path) -> Result<Format, ReportError> {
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

pub(in crate::report) fn write_figure(fig: &impl Figure, path: &Path) -> Result<(), ReportError> {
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

//! Figures: the designated wind (paper Fig. 8), a policy slice, and flown tracks, each over
//! the terrain's height shading and contour lines, north up and east to the right.
//!
//! The output format follows the file extension: `.png` (bitmap) or `.svg`. Files are
//! written atomically (a temporary file in the same directory, then renamed). Text uses the
//! bundled DejaVu Sans, so figures look the same on every machine.

mod colour;
pub mod contour;
mod map;
mod policy;
mod section;
mod trajectory;
mod wind;

pub use policy::plot_policy;
pub use section::{plot_section, Section};
pub use trajectory::plot_trajectory;
pub use wind::{plot_wind, plot_wind_pair, plot_wind_titled};

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("plot file {path}: unsupported extension {found}, expected .png or .svg")]
    Extension { path: PathBuf, found: String },
    #[error("cannot write plot {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot encode plot {path}: {message}")]
    Encode { path: PathBuf, message: String },
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("plot input: {0}")]
    Input(String),
}

/// The image formats a figure can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    /// The format named by the path's extension (case-insensitive).
    pub fn of_path(path: &Path) -> Result<Format, PlotError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            other => Err(PlotError::Extension {
                path: path.to_path_buf(),
                found: other.map_or("none".to_string(), |e| format!("`.{e}`")),
            }),
        }
    }
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Pixel size of the figure.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// The bundled font, registered once as plotters' `sans-serif`.
fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        // The bundled file is a valid TrueType font; a failure here would only lose text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// Maps a plotters drawing error to ours.
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Draws `fig` and writes it atomically to `path` in the format of its extension.
pub(crate) fn render(fig: &impl Figure, path: &Path) -> Result<(), PlotError> {
    let format = Format::of_path(path)?;
    register_font();
    let (w, h) = fig.size();
    let bytes = match format {
        Format::Png => {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                root.fill(&WHITE).map_err(draw_err)?;
                fig.draw(&root)?;
                root.present().map_err(draw_err)?;
            }
            encode_png(&rgb, w, h).map_err(|message| PlotError::Encode {
                path: path.to_path_buf(),
                message,
            })?
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                root.fill(&WHITE).map_err(draw_err)?;
                fig.draw(&root)?;
                root.present().map_err(draw_err)?;
            }
            svg.into_bytes()
        }
    };
    write_atomically(path, &bytes)
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`
/// ([`crate::atomic_file::write`]: a figure is an ordinary file, readable by all).
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    crate::atomic_file::write(path, bytes).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests;

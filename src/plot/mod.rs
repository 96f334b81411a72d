//! Figures for reports and step pictures, drawn with plotters as PNG and SVG
//! (the `figures` feature),
//! and two ray-cast pictures: a grasp set on its object ([`grasps`]) and the
//! colour preview of a simulated frame ([`preview`]).
//!
//! Text is rendered with the bundled DejaVu Sans (`assets/fonts/`), registered
//! once through plotters' `ab_glyph` backend, so figures come out the same on
//! every machine and need no system font library.

use std::path::{Path, PathBuf};

#[cfg(feature = "figures")]
use crate::{Error, Result};

pub mod grasps;
pub mod preview;
#[cfg(feature = "figures")]
pub mod results;
#[cfg(feature = "figures")]
pub mod step;

/// DejaVu Sans, under the Bitstream Vera licence (`assets/fonts/DejaVuSans-LICENSE.txt`).
#[cfg(feature = "figures")]
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family name figures must use.
#[cfg(feature = "figures")]
pub const FONT: &str = "sans-serif";

/// Registers the bundled font with plotters (idempotent). Every drawing
/// function calls it before it draws text.
#[cfg(feature = "figures")]
pub fn ensure_fonts() -> Result<()> {
    use std::sync::OnceLock;
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, DEJAVU_SANS)
                .map_err(|_| "the bundled DejaVu Sans font is not a valid TrueType font".to_string())
        })
        .clone()
        .map_err(|problem| Error::invalid("font", problem))
}

/// An image format a figure is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Portable Network Graphics (bitmap).
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl Format {
    /// Both formats, in the order figures are written.
    pub const ALL: [Format; 2] = [Format::Png, Format::Svg];

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// `stem` with the extension of `format`: `dir/fig5` -> `dir/fig5.png`.
pub fn path_for(stem: &Path, format: Format) -> PathBuf {
    stem.with_extension(format.extension())
}

/// Wraps a plotters drawing error as [`Error::Figure`] naming the figure file:
/// `chart.draw().map_err(plot::draw_error(&path))?`.
#[cfg(feature = "figures")]
pub fn draw_error<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Figure { path: path.to_path_buf(), message: e.to_string() }
}

#[cfg(all(test, feature = "figures"))]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn bundled_font_draws_text_into_a_bitmap() {
        ensure_fonts().unwrap();
        let (w, h) = (120u32, 40u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.draw_text("Step 1", &(FONT, 20).into_font().color(&BLACK), (5, 5)).unwrap();
            root.present().unwrap();
        }
        let dark = buf.chunks(3).filter(|p| p[0] < 128).count();
        assert!(dark > 30, "text drew only {dark} dark pixels");
    }
}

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

/// Width of a [`colour_bar`] strip beside a chart, pixels.
#[cfg(feature = "figures")]
pub const COLOUR_BAR_WIDTH: u32 = 90;

/// Splits `area` into the chart's part and a [`COLOUR_BAR_WIDTH`] strip on
/// its right for the chart's [`colour_bar`].
#[cfg(feature = "figures")]
pub fn beside_colour_bar<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> [plotters::prelude::DrawingArea<DB, plotters::coord::Shift>; 2] {
    let (w, _) = area.dim_in_pixel();
    let (chart, bar) = area.split_horizontally(w.saturating_sub(COLOUR_BAR_WIDTH));
    [chart, bar]
}

/// Draws a vertical colour scale into `area` (a strip beside a chart, see
/// [`beside_colour_bar`]): `colour(v)` for `v` from `lo` at the bottom to
/// `hi` at the top, `label` (what the colour shows, with its unit) along its
/// left side and ticks on its right. `top` and `bottom` are the pixels left
/// free above and below it, so that it can stand beside the chart's
/// plotting area.
#[cfg(feature = "figures")]
pub fn colour_bar<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>, (lo, hi): (f64, f64), label: &str,
    (top, bottom): (u32, u32), colour: impl Fn(f64) -> plotters::style::RGBColor,
) -> std::result::Result<(), plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let hi = if hi > lo { hi } else { lo + 1.0 };
    // plotters draws a right-hand axis description outside the area, so the
    // label is drawn here, on the left, as a left-hand one would be.
    const LABEL: u32 = 24;
    let (_, h) = area.dim_in_pixel();
    let middle = top as i32 + (h.saturating_sub(top + bottom) / 2) as i32;
    let style = TextStyle::from((FONT, 12).into_font())
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(label, &style, (4, middle))?;
    let mut chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(LABEL)
        .right_y_label_area_size(44)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart.configure_mesh().disable_mesh().disable_x_axis().y_labels(6).label_style((FONT, 11)).draw()?;
    const LEVELS: usize = 64;
    let at = |k: usize| lo + (hi - lo) * k as f64 / LEVELS as f64;
    chart.draw_series(
        (0..LEVELS)
            .map(|k| Rectangle::new([(0.0, at(k)), (1.0, at(k + 1))], colour((at(k) + at(k + 1)) / 2.0).filled())),
    )?;
    chart.draw_series(std::iter::once(Rectangle::new([(0.0, lo), (1.0, hi)], BLACK.stroke_width(1))))?;
    Ok(())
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

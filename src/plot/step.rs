//! Pictures of one rollout step: the paper's Fig. 3 panels and a 3-D view.
//!
//! (a) the rendered depth with the target mask and the chosen grasp; (b) the
//! worksurface slice of the map; (c) the Minkowski-sum location distribution
//! with the candidate locations U; (d) the candidate views (sphere exit
//! points of the clear rays) coloured by score; (e) the expected grasp
//! quality map; and the scene in 3-D with the camera path and the map's
//! occupied voxels. Every panel has labelled axes, and those that colour a
//! value (depth, probability, score, quality) a colour scale beside them.
//! Each panel is written alone (PNG and SVG) and all of them together in one
//! composite figure. Raster panels are drawn as runs of equal
//! colour, so the SVGs stay small.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::experiment::trace::StepFigure;
use crate::geometry::SphericalAngles;
use crate::grasp::SuctionGrasp;
use crate::map::Occupancy;
use crate::planner::Decision;
use crate::plot::{beside_colour_bar, colour_bar, draw_error, ensure_fonts, path_for, Format, FONT};
use crate::sensor::{DepthImage, Intrinsics};
use crate::{Error, Result};

/// One picture of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    /// (a) depth, target mask, grasp.
    Depth,
    /// (b) the worksurface slice.
    Slice,
    /// (c) the location distribution and U.
    Location,
    /// (d) candidate views by score.
    Views,
    /// (e) the expected quality map.
    Quality,
    /// The scene in 3-D, the camera path, the occupied voxels.
    Scene,
}

impl Panel {
    /// Every panel, in the order of the composite figure.
    pub const ALL: [Panel; 6] =
        [Panel::Depth, Panel::Slice, Panel::Location, Panel::Views, Panel::Quality, Panel::Scene];

    /// File name part (`step000_<name>.png`).
    pub fn name(self) -> &'static str {
        match self {
            Panel::Depth => "a_depth",
            Panel::Slice => "b_slice",
            Panel::Location => "c_location",
            Panel::Views => "d_views",
            Panel::Quality => "e_quality",
            Panel::Scene => "scene3d",
        }
    }
}

/// Size of a single-panel figure, pixels.
pub const PANEL_SIZE: (u32, u32) = (640, 480);
/// Size of the composite figure (3 x 2 panels), pixels.
pub const COMPOSITE_SIZE: (u32, u32) = (1800, 1000);

type Drawn<DB> = std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

impl StepFigure {
    /// Why `panel` cannot be drawn for this step, or `None` when it can.
    pub fn absent(&self, panel: Panel) -> Option<String> {
        let insight = self.insight.as_ref();
        let without = || format!("the {} policy keeps no planner internals", self.policy);
        match panel {
            Panel::Depth | Panel::Scene => None,
            Panel::Slice => match insight {
                None => Some(without()),
                Some(i) if i.slice.is_none() => Some("no worksurface slice was read at this step".into()),
                _ => None,
            },
            Panel::Location => match insight {
                None => Some(without()),
                Some(i) if i.location.is_none() && i.candidate_locations.is_empty() => {
                    Some(if self.branch == "grasp" {
                        "the policy chose a visible grasp, so it estimated no target location".to_string()
                    } else {
                        format!("no candidate locations at this step (branch {})", self.branch)
                    })
                }
                _ => None,
            },
            Panel::Views => match insight {
                None => Some(without()),
                Some(i) if i.candidates.is_empty() => {
                    Some(format!("no candidate views were cast at this step (branch {})", self.branch))
                }
                _ => None,
            },
            Panel::Quality => self
                .quality_map
                .is_none()
                .then(|| format!("the {} policy scores views without the quality map", self.policy)),
        }
    }

    /// The grasp chosen at this step, if any.
    pub fn grasp(&self) -> Option<SuctionGrasp> {
        match self.decision {
            Decision::Grasp { grasp, .. } => Some(grasp),
            _ => None,
        }
    }

    fn title(&self) -> String {
        format!("{} step {} ({})", self.policy, self.step, self.branch)
    }
}

/// Writes every panel that exists for `fig` (see [`StepFigure::absent`]) as
/// `dir/step<K>_<panel>.<ext>` in each format, and the composite figure
/// `dir/step<K>.<ext>`; returns the files written.
pub fn write_step_figures(fig: &StepFigure, dir: &Path, formats: &[Format]) -> Result<Vec<PathBuf>> {
    ensure_fonts()?;
    fig.observation.validate()?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut written = Vec::new();
    for &format in formats {
        for panel in Panel::ALL.into_iter().filter(|p| fig.absent(*p).is_none()) {
            let stem = dir.join(format!("step{:03}_{}", fig.step, panel.name()));
            let path = path_for(&stem, format);
            render(&path, format, PANEL_SIZE, fig, Some(panel))?;
            written.push(path);
        }
        let path = path_for(&dir.join(format!("step{:03}", fig.step)), format);
        render(&path, format, COMPOSITE_SIZE, fig, None)?;
        written.push(path);
    }
    Ok(written)
}

/// Draws `panel` (or the composite for `None`) into a white PNG or SVG of `size` at `path`.
fn render(path: &Path, format: Format, size: (u32, u32), fig: &StepFigure, panel: Option<Panel>) -> Result<()> {
    fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &StepFigure, panel: Option<Panel>) -> Drawn<DB> {
        root.fill(&WHITE)?;
        match panel {
            Some(p) => draw_panel(root, fig, p)?,
            None => draw_composite(root, fig)?,
        }
        root.present()
    }
    match format {
        Format::Png => draw(&BitMapBackend::new(path, size).into_drawing_area(), fig, panel).map_err(draw_error(path)),
        Format::Svg => draw(&SVGBackend::new(path, size).into_drawing_area(), fig, panel).map_err(draw_error(path)),
    }
}

fn draw_composite<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let body = root.titled(&fig.title(), (FONT, 26))?;
    let cells = body.split_evenly((2, 3));
    for (area, panel) in cells.iter().zip(Panel::ALL) {
        match fig.absent(panel) {
            None => draw_panel(area, fig, panel)?,
            Some(why) => {
                let style = TextStyle::from((FONT, 15).into_font()).color(&RGBColor(110, 110, 110));
                let (w, h) = area.dim_in_pixel();
                area.draw_text(&format!("({}) not drawn:", panel_letter(panel)), &style, (20, h as i32 / 2 - 20))?;
                for (k, line) in wrap(&why, (w as usize / 9).max(20)).iter().enumerate() {
                    area.draw_text(line, &style, (20, h as i32 / 2 + 20 * k as i32))?;
                }
            }
        }
    }
    Ok(())
}

fn panel_letter(panel: Panel) -> &'static str {
    match panel {
        Panel::Depth => "a",
        Panel::Slice => "b",
        Panel::Location => "c",
        Panel::Views => "d",
        Panel::Quality => "e",
        Panel::Scene => "3-D",
    }
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let last = lines.last_mut().expect("lines start non-empty");
        if !last.is_empty() && last.len() + word.len() + 1 > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure, panel: Panel) -> Drawn<DB> {
    match panel {
        Panel::Depth => depth_panel(area, fig),
        Panel::Slice => slice_panel(area, fig),
        Panel::Location => location_panel(area, fig),
        Panel::Views => views_panel(area, fig),
        Panel::Quality => quality_panel(area, fig),
        Panel::Scene => scene_panel(area, fig),
    }
}

/// A chart over a rectangle of the plane.
type PlaneChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// Fills a `cols x rows` raster whose cell `(c, r)` spans
/// `[x0 + c dx, x0 + (c+1) dx] x [y0 + r dy, y0 + (r+1) dy]`, merging runs of
/// equal colour along each row; `None` cells are left out.
#[allow(clippy::too_many_arguments)]
fn raster<DB: DrawingBackend>(
    chart: &mut PlaneChart<'_, DB>, cols: usize, rows: usize, origin: (f64, f64), step: (f64, f64),
    colour: impl Fn(usize, usize) -> Option<RGBColor>,
) -> Drawn<DB> {
    let mut rects = Vec::new();
    for r in 0..rows {
        let mut c = 0;
        while c < cols {
            let here = colour(c, r);
            let start = c;
            while c < cols && colour(c, r) == here {
                c += 1;
            }
            if let Some(rgb) = here {
                let (x0, y0) = (origin.0 + start as f64 * step.0, origin.1 + r as f64 * step.1);
                let (x1, y1) = (origin.0 + c as f64 * step.0, origin.1 + (r + 1) as f64 * step.1);
                rects.push(Rectangle::new([(x0, y0), (x1, y1)], rgb.filled()));
            }
        }
    }
    chart.draw_series(rects)?;
    Ok(())
}

fn caption_style() -> TextStyle<'static> {
    TextStyle::from((FONT, 17).into_font())
}

fn legend_entry<DB: DrawingBackend>(chart: &mut PlaneChart<'_, DB>, label: &str, colour: RGBColor) -> Drawn<DB> {
    chart
        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled()));
    Ok(())
}

fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut PlaneChart<'a, DB>) -> Drawn<DB> {
    chart
        .configure_series_labels()
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

/// Pixel `(u, v)` of a world point, if it lies in front of the camera.
fn project(p: &Point3<f64>, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Option<(f64, f64)> {
    let c = world_from_camera.inverse_transform_point(p);
    (c.z > 1e-6).then(|| (intrinsics.fx * c.x / c.z + intrinsics.cx, intrinsics.fy * c.y / c.z + intrinsics.cy))
}

const NO_RETURN: RGBColor = RGBColor(40, 44, 70);
const TARGET: RGBColor = RGBColor(220, 30, 30);
const OCCUPIED: RGBColor = RGBColor(25, 25, 25);
const UNKNOWN: RGBColor = RGBColor(150, 150, 150);
const OFF_SURFACE: RGBColor = RGBColor(222, 226, 236);
const FREE: RGBColor = RGBColor(255, 255, 255);
const CAMERA: RGBColor = RGBColor(30, 90, 220);
const CHOSEN: RGBColor = RGBColor(0, 160, 60);
const GRASP: RGBColor = RGBColor(230, 0, 200);

/// Pixels above and below a panel's plotting area (caption, axis labels):
/// where its colour bar leaves room to stand beside the plotting area.
const PLOT_INSET: (u32, u32) = (38, 40);

/// Grey level of depth `d` between `near` (bright) and `near + span` (dark), in 40 steps.
fn depth_grey(d: f64, near: f64, span: f64) -> u8 {
    let level = ((1.0 - (d - near) / span).clamp(0.0, 1.0) * 40.0).round() / 40.0;
    (40.0 + 200.0 * level) as u8
}

/// (a) the depth image (near bright) with pixel axes and a depth scale, the
/// target mask in red, the chosen grasp.
fn depth_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let o = &fig.observation;
    let (w, h) = (o.intrinsics.width, o.intrinsics.height);
    let (wf, hf) = (w as f64, h as f64);
    let [area, bar] = beside_colour_bar(area);
    // Image coordinates: v runs down from the top row, as in the image.
    let mut chart = plane_chart_labelled(
        &area,
        "(a) depth, no return (navy), target (red), grasp",
        (0.0..wf, hf..0.0),
        ("u (px)", "v (px)"),
        Some(&|p| format!("{p:.0}")),
    )?;
    let returns: Vec<f64> =
        o.depth.depth.iter().copied().filter(|d| *d != DepthImage::NO_RETURN).map(f64::from).collect();
    let near = returns.iter().copied().fold(f64::INFINITY, f64::min);
    let far = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = (far - near).max(1e-6);
    if near.is_finite() {
        colour_bar(&bar, (near, near + span), "depth (m)", PLOT_INSET, |d| {
            let g = depth_grey(d, near, span);
            RGBColor(g, g, g)
        })?;
    }
    let stride = w.div_ceil(320).max(1);
    let (cols, rows) = (w.div_ceil(stride), h.div_ceil(stride));
    // Row r of the raster is image row r * stride.
    raster(&mut chart, cols, rows, (0.0, 0.0), (stride as f64, stride as f64), |c, r| {
        let k = (r * stride).min(h - 1) * w + (c * stride).min(w - 1);
        let d = o.depth.depth[k];
        if d == DepthImage::NO_RETURN {
            return Some(NO_RETURN);
        }
        let g = depth_grey(f64::from(d), near, span);
        Some(if o.target_mask[k] { RGBColor(200u8.saturating_add(g / 5), g / 4, g / 4) } else { RGBColor(g, g, g) })
    })?;
    chart.draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (wf, hf)], BLACK.stroke_width(1))))?;
    if let Some(grasp) = fig.grasp() {
        let to_plot = |p: &Point3<f64>| project(p, &o.intrinsics, &o.world_from_camera);
        let tail = grasp.contact - grasp.approach.normalize() * 0.08;
        if let (Some(c), Some(t)) = (to_plot(&grasp.contact), to_plot(&tail)) {
            chart.draw_series(std::iter::once(PathElement::new(vec![t, c], GRASP.stroke_width(3))))?;
            chart.draw_series(std::iter::once(Circle::new(c, 6, GRASP.stroke_width(3))))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("grasp q={:.2}", grasp.quality),
                (c.0 + 10.0, c.1 + 10.0),
                TextStyle::from((FONT, 14).into_font()).color(&GRASP),
            )))?;
        }
    }
    Ok(())
}

/// World cells of the slice holding visible target points.
fn target_cells(fig: &StepFigure, grid: &crate::planner::SliceGrid) -> Vec<bool> {
    let mut cells = vec![false; grid.len()];
    let o = &fig.observation;
    if let Ok(points) = o.depth.deproject(&o.intrinsics, &o.world_from_camera, Some(&o.target_mask)) {
        for p in points {
            if let Some((i, j)) = grid.cell_of(nalgebra::Point2::new(p.x, p.y)) {
                cells[j * grid.width + i] = true;
            }
        }
    }
    cells
}

fn slice_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>, caption: &str, grid: &crate::planner::SliceGrid,
) -> std::result::Result<PlaneChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (x0, y0) = (grid.min.x, grid.min.y);
    let (x1, y1) = (x0 + grid.width as f64 * grid.cell, y0 + grid.height as f64 * grid.cell);
    plane_chart(area, caption, (x0..x1, y0..y1), ("x (m)", "y (m)"))
}

/// A panel's chart over `x` by `y` with its caption and axis labels.
fn plane_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>, caption: &str, ranges: (std::ops::Range<f64>, std::ops::Range<f64>),
    descs: (&str, &str),
) -> std::result::Result<PlaneChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    plane_chart_labelled(area, caption, ranges, descs, None)
}

/// [`plane_chart`] with both axes' tick labels written by `label` (plotters' own without).
fn plane_chart_labelled<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>, caption: &str, (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str), label: Option<&dyn Fn(&f64) -> String>,
) -> std::result::Result<PlaneChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, caption_style())
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(44)
        .build_cartesian_2d(x, y)?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh().x_desc(x_desc).y_desc(y_desc).label_style((FONT, 12)).axis_desc_style((FONT, 13));
    if let Some(f) = label {
        mesh.x_label_formatter(f).y_label_formatter(f);
    }
    mesh.draw()?;
    Ok(chart)
}

/// (b) occupied / free / unknown cells of the worksurface slice and the target's visible cells.
fn slice_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let Some(slice) = fig.insight.as_ref().and_then(|i| i.slice.as_ref()) else { return Ok(()) };
    let g = &slice.grid;
    let target = target_cells(fig, g);
    let mut chart = slice_chart(area, "(b) worksurface slice", g)?;
    raster(&mut chart, g.width, g.height, (g.min.x, g.min.y), (g.cell, g.cell), |i, j| {
        let k = j * g.width + i;
        Some(if target[k] {
            TARGET
        } else if !slice.on_worksurface[k] {
            OFF_SURFACE
        } else {
            match slice.labels[k] {
                Occupancy::Occupied => OCCUPIED,
                Occupancy::Free => FREE,
                Occupancy::Unknown => UNKNOWN,
            }
        })
    })?;
    worksurface_outline(&mut chart, fig)?;
    for (label, colour) in [
        ("occupied", OCCUPIED),
        ("free", FREE),
        ("unknown", UNKNOWN),
        ("target (visible)", TARGET),
        ("off the worksurface", OFF_SURFACE),
    ] {
        legend_entry(&mut chart, label, colour)?;
    }
    draw_legend(&mut chart)
}

fn worksurface_outline<DB: DrawingBackend>(chart: &mut PlaneChart<'_, DB>, fig: &StepFigure) -> Drawn<DB> {
    let [hx, hy] = fig.worksurface_half;
    chart
        .draw_series(std::iter::once(Rectangle::new([(-hx, -hy), (hx, hy)], RGBColor(90, 90, 160).stroke_width(1))))?;
    Ok(())
}

/// White (0) to deep blue (1).
fn probability_colour(v: f64) -> RGBColor {
    let v = ((v.clamp(0.0, 1.0) * 24.0).round() / 24.0).sqrt();
    RGBColor((255.0 - 225.0 * v) as u8, (255.0 - 175.0 * v) as u8, (255.0 - 55.0 * v) as u8)
}

/// (c) the location distribution over the slice and the candidate set U.
fn location_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let Some(insight) = fig.insight.as_ref() else { return Ok(()) };
    let Some(slice) = insight.slice.as_ref() else { return Ok(()) };
    let g = &slice.grid;
    let caption = if insight.location.is_some() {
        "(c) location distribution and candidates U"
    } else {
        "(c) candidate location: visible target centroid"
    };
    // A distribution gets its colour scale; a bare candidate location has none.
    let split = insight.location.is_some().then(|| beside_colour_bar(area));
    if let Some([_, bar]) = &split {
        colour_bar(bar, (0.0, 1.0), "probability / its peak", PLOT_INSET, probability_colour)?;
    }
    let mut chart = slice_chart(split.as_ref().map_or(area, |[a, _]| a), caption, g)?;
    let peak = insight.location.as_ref().map_or(0.0, |d| d.probability.iter().copied().fold(0.0, f64::max));
    raster(&mut chart, g.width, g.height, (g.min.x, g.min.y), (g.cell, g.cell), |i, j| {
        let k = j * g.width + i;
        let p = insight.location.as_ref().map_or(0.0, |d| d.probability.get(k).copied().unwrap_or(0.0));
        Some(if p > 0.0 && peak > 0.0 {
            probability_colour(p / peak)
        } else if !slice.on_worksurface[k] {
            OFF_SURFACE
        } else {
            match slice.labels[k] {
                Occupancy::Occupied => RGBColor(70, 70, 70),
                Occupancy::Free => RGBColor(245, 245, 245),
                Occupancy::Unknown => RGBColor(200, 200, 200),
            }
        })
    })?;
    worksurface_outline(&mut chart, fig)?;
    let u = insight.candidate_locations.iter().map(|p| Cross::new((p.x, p.y), 5, TARGET.stroke_width(2)));
    chart
        .draw_series(u)?
        .label(format!("U ({} locations)", insight.candidate_locations.len()))
        .legend(|(x, y)| Cross::new((x + 5, y), 5, TARGET.stroke_width(2)));
    if let Some(c) = insight.chosen {
        chart
            .draw_series(std::iter::once(Circle::new((c.location.x, c.location.y), 8, CHOSEN.stroke_width(3))))?
            .label("location of the chosen view")
            .legend(|(x, y)| Circle::new((x + 5, y), 5, CHOSEN.stroke_width(2)));
    }
    draw_legend(&mut chart)
}

/// Red (0) → yellow (0.5) → green (1), as the quality map picture.
fn score_colour(v: f64) -> RGBColor {
    let c = crate::grasp::quality_map::quality_colour(v);
    RGBColor(c.0[0], c.0[1], c.0[2])
}

/// (d) the sphere exit points of the clear rays, by score; the chosen one and the camera.
fn views_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let Some(insight) = fig.insight.as_ref() else { return Ok(()) };
    let b = fig.view_bounds;
    let [area, bar] = beside_colour_bar(area);
    let (caption, scale) = if fig.policy == "visibility" {
        ("(d) candidate views by information gain", "information gain / the best")
    } else {
        ("(d) candidate views by expected quality", "expected quality / the best")
    };
    colour_bar(&bar, (0.0, 1.0), scale, PLOT_INSET, score_colour)?;
    let mut chart = ChartBuilder::on(&area)
        .caption(caption, caption_style())
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(44)
        .build_cartesian_2d(
            (b.azimuth_deg[0] - 5.0)..(b.azimuth_deg[1] + 5.0),
            (b.polar_deg[1] + 5.0)..(b.polar_deg[0] - 5.0),
        )?;
    chart
        .configure_mesh()
        .x_desc("azimuth (deg)")
        .y_desc("polar (deg)")
        .x_label_formatter(&|a| format!("{a:.0}"))
        .y_label_formatter(&|a| format!("{a:.0}"))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .max_light_lines(1)
        .draw()?;
    let angles = |p: &Point3<f64>| SphericalAngles::of(&p.coords).ok().map(|a| (a.azimuth_deg, a.polar_deg));
    let top = insight.candidates.iter().map(|c| c.score).fold(0.0, f64::max);
    let mut order: Vec<_> = insight.candidates.iter().collect();
    order.sort_by(|a, b| a.score.total_cmp(&b.score));
    let dots = order.into_iter().filter_map(|c| {
        let v = if top > 0.0 { c.score / top } else { 0.0 };
        angles(&c.view.position).map(|p| Circle::new(p, 3, score_colour(v).filled()))
    });
    chart
        .draw_series(dots)?
        .label(format!("{} clear views", insight.candidates.len()))
        .legend(|(x, y)| Circle::new((x + 5, y), 4, score_colour(1.0).filled()));
    let path: Vec<(f64, f64)> = fig.camera_path.iter().filter_map(angles).collect();
    chart
        .draw_series(std::iter::once(PathElement::new(path.clone(), CAMERA.stroke_width(2))))?
        .label("camera path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], CAMERA.stroke_width(2)));
    if let Some(&now) = path.last() {
        chart.draw_series(std::iter::once(
            EmptyElement::at(now) + Rectangle::new([(-5, -5), (5, 5)], CAMERA.filled()),
        ))?;
    }
    if let Some(p) = insight.chosen.and_then(|c| angles(&c.view.position)) {
        chart
            .draw_series([Circle::new(p, 9, BLACK.stroke_width(3)), Circle::new(p, 4, CHOSEN.filled())])?
            .label("chosen view")
            .legend(|(x, y)| Circle::new((x + 5, y), 5, BLACK.stroke_width(2)));
    }
    draw_legend(&mut chart)
}

/// (e) the expected quality map over approach directions (polar x azimuth bins).
fn quality_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let Some(map) = fig.quality_map.as_ref() else { return Ok(()) };
    let [area, bar] = beside_colour_bar(area);
    colour_bar(&bar, (0.0, 1.0), "expected quality (1 = best)", PLOT_INSET, score_colour)?;
    let mut chart = plane_chart_labelled(
        &area,
        "(e) expected quality over approach directions",
        (-180.0..180.0, 180.0..0.0),
        ("approach azimuth (deg)", "approach polar (deg)"),
        Some(&|a| format!("{a:.0}")),
    )?;
    raster(&mut chart, map.azimuth_bins, map.polar_bins, (-180.0, 0.0), (map.bin_deg, map.bin_deg), |j, i| {
        let v = map.values[i * map.azimuth_bins + j];
        Some(score_colour(if map.max_value > 0.0 { v / map.max_value } else { 0.0 }))
    })?;
    let at = |a: &Vector3<f64>| SphericalAngles::of(a).ok().map(|s| (s.azimuth_deg, s.polar_deg));
    if let Some(p) = fig.insight.as_ref().and_then(|i| i.chosen).and_then(|c| at(&-c.direction)) {
        chart
            .draw_series(std::iter::once(Circle::new(p, 8, BLACK.stroke_width(3))))?
            .label("approach of the chosen view")
            .legend(|(x, y)| Circle::new((x + 5, y), 5, BLACK.stroke_width(2)));
    }
    if let Some(p) = fig.view.pose().ok().and_then(|_| at(&fig.view.approach())) {
        chart
            .draw_series(std::iter::once(EmptyElement::at(p) + Rectangle::new([(-5, -5), (5, 5)], CAMERA.filled())))?
            .label("approach of the current view")
            .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 8, y + 4)], CAMERA.filled()));
    }
    if let Some(p) = fig.grasp().and_then(|g| at(&g.approach)) {
        chart
            .draw_series(std::iter::once(Cross::new(p, 7, GRASP.stroke_width(3))))?
            .label("approach of the chosen grasp")
            .legend(|(x, y)| Cross::new((x + 5, y), 5, GRASP.stroke_width(2)));
    }
    draw_legend(&mut chart)
}

/// Most triangles drawn per object and most voxels drawn, so figures stay light.
const MAX_TRIANGLES: usize = 1500;
const MAX_VOXELS: usize = 12_000;

/// The scene in 3-D: object wireframes (target red), occupied voxels, the camera path.
fn scene_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &StepFigure) -> Drawn<DB> {
    let r = fig.sphere_radius.max(fig.worksurface_half[0]).max(fig.worksurface_half[1]);
    let mut chart = ChartBuilder::on(area)
        .caption("3-D: scene, occupied voxels, camera path", caption_style())
        .margin(8)
        .build_cartesian_3d(-r..r, 0.0..r, -r..r)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.75;
        p.pitch = 0.45;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 10))
        .light_grid_style(RGBColor(235, 235, 235))
        .max_light_lines(3)
        .draw()?;
    // Chart axes: (x, up, y) of the world.
    let at = |p: &Point3<f64>| (p.x, p.z, p.y);
    // plotters names no 3-D axis. From this projection the x ticks run along
    // the floor's edge at y = +r, the y ticks along its edge at x = +r and the
    // z ticks up the corner x = -r, y = +r: each name stands beyond its ticks.
    let name = TextStyle::from((FONT, 13).into_font());
    chart.draw_series([
        Text::new("x (m)", (0.0, 0.0, r * 1.45), name.clone()),
        Text::new("y (m)", (r * 1.4, 0.0, 0.0), name.clone()),
        Text::new("z (m)", (-r, r * 1.1, r), name),
    ])?;
    let [hx, hy] = fig.worksurface_half;
    let table = vec![(-hx, 0.0, -hy), (hx, 0.0, -hy), (hx, 0.0, hy), (-hx, 0.0, hy), (-hx, 0.0, -hy)];
    chart.draw_series(std::iter::once(PathElement::new(table, RGBColor(90, 90, 160).stroke_width(2))))?;
    let every = fig.occupied.len().div_ceil(MAX_VOXELS).max(1);
    chart.draw_series(
        fig.occupied.iter().step_by(every).map(|p| Circle::new(at(p), 1, RGBColor(120, 170, 225).filled())),
    )?;
    // Wireframes over the voxels: the target must stay visible.
    for (mesh, is_target) in &fig.objects {
        let colour = if *is_target { TARGET } else { RGBColor(110, 110, 110) };
        let every = mesh.triangles.len().div_ceil(MAX_TRIANGLES).max(1);
        let edges = mesh.triangles.iter().step_by(every).map(|t| {
            let v = |k: usize| at(&mesh.vertices[t[k] as usize]);
            PathElement::new(vec![v(0), v(1), v(2), v(0)], colour.mix(0.6).stroke_width(1))
        });
        chart.draw_series(edges)?;
    }
    let path: Vec<(f64, f64, f64)> = fig.camera_path.iter().map(at).collect();
    chart.draw_series(std::iter::once(PathElement::new(path.clone(), CAMERA.stroke_width(2))))?;
    chart.draw_series(path.iter().map(|p| Circle::new(*p, 4, CAMERA.filled())))?;
    if let Decision::Move { view } | Decision::Grasp { view, .. } = fig.decision {
        let next = at(&view.position);
        if let Some(last) = path.last() {
            chart.draw_series(std::iter::once(PathElement::new(vec![*last, next], CHOSEN.stroke_width(2))))?;
        }
        chart.draw_series(std::iter::once(Circle::new(next, 5, CHOSEN.filled())))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn points_project_through_the_pinhole_and_points_behind_do_not() {
        let k = Intrinsics { width: 640, height: 480, fx: 500.0, fy: 400.0, cx: 320.0, cy: 240.0 };
        // Camera 1 m above the origin looking down -z: camera +z is world -z.
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let (u, v) = project(&Point3::new(0.1, 0.2, 0.0), &k, &pose).unwrap();
        // Camera x = world x, camera y = -world y, depth 1 m.
        assert!((u - 370.0).abs() < 1e-9 && (v - 160.0).abs() < 1e-9, "({u}, {v})");
        assert!(project(&Point3::new(0.0, 0.0, 2.0), &k, &pose).is_none());
    }

    #[test]
    fn long_reasons_wrap_at_word_boundaries() {
        assert_eq!(wrap("no candidate views were cast", 12), vec!["no candidate", "views were", "cast"]);
        assert_eq!(wrap("", 10), vec![String::new()]);
    }
}

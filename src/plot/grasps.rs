//! A picture of a grasp set on its object: two shaded views of the mesh with
//! the visible contacts drawn as dots coloured by quality; and (the
//! `figures` feature) the figures `avplug grasps --png` and `avplug
//! quality-map --png` write: that picture with its views named, the mesh's
//! axes and a quality scale, and the quality map with labelled axes and a
//! colour scale.

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::geometry::look_at;
use crate::grasp::quality_map::quality_colour;
use crate::grasp::SuctionGrasp;
use crate::render::bvh::MeshRayCaster;
use crate::render::{Ray, RayCaster};
use crate::scene::ObjectModel;
use crate::sensor::Intrinsics;
use crate::Result;

/// Side of each of the two square panels, pixels.
pub const GRASP_PANEL_PX: usize = 400;

/// Two shaded views of `object`'s mesh (from above-front and below-back, side
/// by side, each [`GRASP_PANEL_PX`] square) with the contacts of `grasps`
/// visible from each drawn as dots coloured red = 0 to green = 1 by quality
/// (better grasps drawn over worse ones).
pub fn grasp_set_picture(object: &ObjectModel, grasps: &[SuctionGrasp]) -> Result<RgbImage> {
    const SIDE: usize = GRASP_PANEL_PX;
    let caster = MeshRayCaster::new(std::slice::from_ref(&object.mesh))?;
    let (intrinsics, cameras) = panel_cameras(object)?;
    let mut img = RgbImage::from_pixel(2 * SIDE as u32, SIDE as u32, Rgb([255, 255, 255]));
    let mut order: Vec<&SuctionGrasp> = grasps.iter().collect();
    order.sort_by(|a, b| a.quality.total_cmp(&b.quality));
    for (panel, pose) in cameras.iter().enumerate() {
        let eye = Point3::from(pose.translation.vector);
        let rays: Vec<Ray> = (0..SIDE * SIDE)
            .map(|i| Ray::new(eye, pose.rotation * intrinsics.pixel_ray((i % SIDE) as f64, (i / SIDE) as f64)))
            .collect();
        let hits = caster.intersect(&rays)?;
        let x0 = (panel * SIDE) as u32;
        for (i, hit) in hits.iter().enumerate() {
            if let Some(h) = hit {
                let view = -rays[i].direction.normalize();
                let shade = (70.0 + 170.0 * h.normal.dot(&view).abs()).min(255.0) as u8;
                img.put_pixel(x0 + (i % SIDE) as u32, (i / SIDE) as u32, Rgb([shade, shade, shade]));
            }
        }
        let camera_from_world = pose.inverse();
        for g in &order {
            let p: Point3<f64> = camera_from_world * g.contact;
            if p.z <= 0.0 {
                continue;
            }
            let (u, v) = (intrinsics.fx * p.x / p.z + intrinsics.cx, intrinsics.fy * p.y / p.z + intrinsics.cy);
            let (ui, vi) = (u.round() as i64, v.round() as i64);
            if ui < 0 || vi < 0 || ui >= SIDE as i64 || vi >= SIDE as i64 {
                continue;
            }
            // Seen iff the rendered depth there is not in front of the contact.
            let seen = hits[vi as usize * SIDE + ui as usize].is_some_and(|h| h.distance >= p.z - 0.002);
            if !seen {
                continue;
            }
            let c = quality_colour(g.quality);
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let (x, y) = (ui + dx, vi + dy);
                    if dx * dx + dy * dy <= 5 && x >= 0 && y >= 0 && x < SIDE as i64 && y < SIDE as i64 {
                        img.put_pixel(x0 + x as u32, y as u32, c);
                    }
                }
            }
        }
    }
    Ok(img)
}

/// Where the two panels of [`grasp_set_picture`] look from: above-front and
/// below-back.
const PANEL_DIRECTIONS: [[f64; 3]; 2] = [[1.0, -1.2, 0.9], [-1.0, 1.2, -0.6]];

/// The panels' camera (square, [`GRASP_PANEL_PX`] wide) and their
/// world-from-camera poses, each looking at the mesh's box centre from far
/// enough to see all of it.
fn panel_cameras(object: &ObjectModel) -> Result<(Intrinsics, [Isometry3<f64>; 2])> {
    const SIDE: usize = GRASP_PANEL_PX;
    let (lo, hi) = object.mesh.bounds();
    let centre = nalgebra::center(&lo, &hi);
    let radius = (hi - lo).norm() / 2.0;
    let intrinsics = Intrinsics {
        width: SIDE,
        height: SIDE,
        fx: 525.0,
        fy: 525.0,
        cx: SIDE as f64 / 2.0 - 0.5,
        cy: SIDE as f64 / 2.0 - 0.5,
    };
    let half_fov = ((SIDE as f64 / 2.0) / 525.0).atan();
    let distance = radius / half_fov.sin() * 1.05;
    let pose = |d: [f64; 3]| look_at(&(centre + Vector3::from(d).normalize() * distance), &centre, &Vector3::x());
    Ok((intrinsics, [pose(PANEL_DIRECTIONS[0])?, pose(PANEL_DIRECTIONS[1])?]))
}

#[cfg(feature = "figures")]
pub use figures::{write_grasp_set_figure, write_quality_map_figure};

#[cfg(feature = "figures")]
mod figures {
    use std::path::Path;

    use nalgebra::Vector3;
    use plotters::prelude::*;

    use super::{grasp_set_picture, panel_cameras, GRASP_PANEL_PX};
    use crate::grasp::quality_map::quality_colour;
    use crate::grasp::{QualityMap, SuctionGrasp};
    use crate::plot::results::TickedAxis;
    use crate::plot::{colour_bar, draw_error, ensure_fonts, COLOUR_BAR_WIDTH, FONT};
    use crate::scene::ObjectModel;
    use crate::{Error, Result};

    fn rgb(c: image::Rgb<u8>) -> RGBColor {
        RGBColor(c.0[0], c.0[1], c.0[2])
    }

    /// Height of the title band above the panels, pixels.
    const TITLE: u32 = 36;
    /// Height of the panels' captions, pixels.
    const CAPTION: u32 = 24;

    /// Writes [`grasp_set_picture`] as a PNG figure at `path` (its folders
    /// created): `title` above, each view named, the mesh's x, y, z axes
    /// drawn as seen from each view (so the views can be told apart and
    /// related to the mesh file) and the quality scale of the dots.
    pub fn write_grasp_set_figure(
        object: &ObjectModel, grasps: &[SuctionGrasp], title: &str, path: &Path,
    ) -> Result<()> {
        ensure_fonts()?;
        let side = GRASP_PANEL_PX as u32;
        let picture = grasp_set_picture(object, grasps)?;
        let (_, cameras) = panel_cameras(object)?;
        let (w, h) = (2 * side + COLOUR_BAR_WIDTH + 16, TITLE + CAPTION + side);
        let top = TITLE + CAPTION;
        let mut canvas = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
        image::imageops::replace(&mut canvas, &picture, 0, i64::from(top));
        let mut buffer = canvas.into_raw();
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            let draw = || -> std::result::Result<(), DrawingAreaErrorKind<_>> {
                let text = |size: u32| TextStyle::from((FONT, size).into_font());
                root.draw_text(title, &text(18), (10, 8))?;
                let names = ["from above: +x, -y, +z side", "from below: -x, +y, -z side"];
                for (panel, pose) in cameras.iter().enumerate() {
                    let x0 = panel as i32 * side as i32;
                    root.draw_text(names[panel], &text(14), (x0 + 10, TITLE as i32 + 2))?;
                    // The mesh's axes seen from the panel's camera, from a corner.
                    let origin = (x0 + 56, (top + side) as i32 - 56);
                    for (axis, name) in [(Vector3::x(), "x"), (Vector3::y(), "y"), (Vector3::z(), "z")] {
                        let d = pose.rotation.inverse() * axis;
                        let tip = (origin.0 + (d.x * 38.0).round() as i32, origin.1 + (d.y * 38.0).round() as i32);
                        root.draw(&PathElement::new(vec![origin, tip], BLACK.stroke_width(2)))?;
                        let label =
                            (origin.0 + (d.x * 50.0).round() as i32 - 4, origin.1 + (d.y * 50.0).round() as i32 - 7);
                        root.draw_text(name, &text(14), label)?;
                    }
                    root.draw_text("mesh axes", &text(11), (origin.0 - 26, origin.1 + 40))?;
                }
                let bar = root.margin(0, 0, 2 * side as i32, 0);
                colour_bar(&bar, (0.0, 1.0), "grasp quality q (0 to 1)", (top + 20, 30), |q| rgb(quality_colour(q)))?;
                root.present()
            };
            draw().map_err(draw_error(path))?;
        }
        let figure = image::RgbImage::from_raw(w, h, buffer).ok_or_else(|| Error::invalid("figure", "buffer size"))?;
        crate::files::create_parent_dirs(path)?;
        figure
            .save_with_format(path, image::ImageFormat::Png)
            .map_err(|e| Error::bad_file(path, format!("cannot write: {e}")))
    }

    /// Writes `map` as a PNG heat map at `path` (its folders created):
    /// approach azimuth -180 to 180 deg left to right and polar 0 (straight
    /// up) to 180 deg (straight down) top to bottom, `cell_px` pixels a 5
    /// deg bin, with labelled axes, `title` and the colour scale of the
    /// expected quality (relative to the best direction, 1).
    pub fn write_quality_map_figure(map: &QualityMap, title: &str, cell_px: u32, path: &Path) -> Result<()> {
        if !(1..=64).contains(&cell_px) {
            return Err(Error::invalid("quality map cell size", format!("{cell_px} px is outside 1..=64")));
        }
        ensure_fonts()?;
        let (plot_w, plot_h) = (map.azimuth_bins as u32 * cell_px, map.polar_bins as u32 * cell_px);
        // Room for the axes' labels and the colour bar beside the cells; at
        // least 200 px of plot height, so the scale stays readable.
        let (left, bottom, top) = (64, 48, 44);
        let (w, h) = (plot_w + left + COLOUR_BAR_WIDTH + 24, plot_h.max(200) + bottom + top);
        crate::files::create_parent_dirs(path)?;
        let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
        let draw = || -> std::result::Result<(), DrawingAreaErrorKind<_>> {
            root.fill(&WHITE)?;
            let [area, bar] = crate::plot::beside_colour_bar(&root);
            // The chart's caption takes the first 30 px: the bar starts level with the cells.
            colour_bar(&bar, (0.0, 1.0), "expected quality (1 = best)", (30, bottom), |v| rgb(quality_colour(v)))?;
            // Ticks every 45 deg, where the grid lines are.
            let ticks = |lo: i32, hi: i32| (lo..=hi).map(|k| 45.0 * f64::from(k)).collect::<Vec<f64>>();
            let mut chart = ChartBuilder::on(&area)
                .caption(title, (FONT, 16))
                .margin(8)
                .x_label_area_size(bottom - 8)
                .y_label_area_size(left - 8)
                .build_cartesian_2d(
                    TickedAxis::new(-180.0, 180.0, ticks(-4, 4)),
                    TickedAxis::new(180.0, 0.0, ticks(0, 4)),
                )?;
            chart
                .configure_mesh()
                .x_desc("approach azimuth (deg)")
                .y_desc("approach polar (deg; 180 = top-down)")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| format!("{y:.0}"))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .light_line_style(TRANSPARENT)
                .bold_line_style(TRANSPARENT)
                .draw()?;
            let peak = if map.max_value > 0.0 { map.max_value } else { 1.0 };
            let b = map.bin_deg;
            chart.draw_series((0..map.polar_bins).flat_map(|i| {
                (0..map.azimuth_bins).map(move |j| {
                    let (az, polar) = (-180.0 + j as f64 * b, i as f64 * b);
                    let v = map.values[i * map.azimuth_bins + j] / peak;
                    Rectangle::new([(az, polar), (az + b, polar + b)], rgb(quality_colour(v)).filled())
                })
            }))?;
            // Grid lines every 45 deg over the cells, as on the axes.
            let grid = RGBColor(60, 60, 60).stroke_width(1);
            chart.draw_series(
                (-3..=3).map(|k| PathElement::new(vec![(45.0 * k as f64, 0.0), (45.0 * k as f64, 180.0)], grid)),
            )?;
            chart.draw_series(
                (1..=3).map(|k| PathElement::new(vec![(-180.0, 45.0 * k as f64), (180.0, 45.0 * k as f64)], grid)),
            )?;
            root.present()
        };
        draw().map_err(draw_error(path))
    }
}

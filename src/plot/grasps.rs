//! A picture of a grasp set on its object: two shaded views of the mesh with
//! the visible contacts drawn as dots coloured by quality.

use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};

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
    let mut img = RgbImage::from_pixel(2 * SIDE as u32, SIDE as u32, Rgb([255, 255, 255]));
    let mut order: Vec<&SuctionGrasp> = grasps.iter().collect();
    order.sort_by(|a, b| a.quality.total_cmp(&b.quality));
    for (panel, dir) in [Vector3::new(1.0, -1.2, 0.9), Vector3::new(-1.0, 1.2, -0.6)].iter().enumerate() {
        let eye = centre + dir.normalize() * distance;
        let pose = look_at(&eye, &centre, &Vector3::x())?;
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

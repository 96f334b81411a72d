//! Colour images of rendered frames: each object its own colour, the target
//! red, the worksurface grey, shaded by the surface's angle to the camera,
//! so that the robot's HSV target detector can be run on simulated frames.

use image::{Rgb, RgbImage};
use nalgebra::Vector3;

use super::NO_HIT;
use crate::render::ENVIRONMENT_ID;
use crate::sensor::color::hsv_to_rgb;
use crate::sensor::{DepthImage, Frame};
use crate::{Error, Result};

/// The target's unshaded colour: a saturated red like the paper's bulb.
pub const TARGET_RGB: [u8; 3] = [205, 28, 24];

/// The environment's unshaded colour: a light warm grey (saturation 0.12).
pub const ENVIRONMENT_RGB: [u8; 3] = [190, 182, 168];

/// Light that reaches a surface facing away from the camera's headlight.
const AMBIENT: f64 = 0.35;

/// The unshaded colour of geometry `id`: red for `target_id`, grey for the
/// environment, black for no hit, and for every other object a hue of its
/// own from the golden-angle sequence, kept at least 40 deg from red so
/// that no clutter passes for the target.
pub fn base_color(id: u32, target_id: u32) -> [u8; 3] {
    if id == NO_HIT {
        return [0, 0, 0];
    }
    if id == target_id {
        return TARGET_RGB;
    }
    if id == ENVIRONMENT_ID {
        return ENVIRONMENT_RGB;
    }
    // Hues in [40, 320] deg: the golden angle spreads consecutive ids apart.
    let hue = 40.0 + (f64::from(id) * 137.507_764).rem_euclid(280.0);
    let value = if id.is_multiple_of(2) { 0.85 } else { 0.7 };
    hsv_to_rgb(hue, 0.65, value)
}

/// The camera-frame point of pixel `(x, y)`, if it has a return.
fn camera_point(depth: &DepthImage, frame: &Frame, x: usize, y: usize) -> Option<Vector3<f64>> {
    let d = depth.depth[y * depth.width + x];
    (d != DepthImage::NO_RETURN).then(|| frame.intrinsics.pixel_ray(x as f64, y as f64) * f64::from(d))
}

/// The colour image of `frame` whose pixels saw the geometry `ids`: each
/// pixel's [`base_color`] times Lambert shading under a light at the camera,
/// with the surface normal from the depth image's neighbours of the same id
/// (a pixel with none keeps full light).
pub fn color_image(frame: &Frame, ids: &[u32], target_id: u32) -> Result<RgbImage> {
    let depth = &frame.depth;
    let (w, h) = (depth.width, depth.height);
    if ids.len() != w * h {
        return Err(Error::invalid("geometry ids", format!("{} ids for a {w}x{h} image", ids.len())));
    }
    let same = |x: usize, y: usize, id: u32| ids[y * w + x] == id;
    let mut image = RgbImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let id = ids[y * w + x];
            let base = base_color(id, target_id);
            let Some(p) = camera_point(depth, frame, x, y) else {
                image.put_pixel(x as u32, y as u32, Rgb(base));
                continue;
            };
            // Central differences where both neighbours are on the same
            // object, one-sided otherwise.
            let neighbour =
                |nx: usize, ny: usize| if same(nx, ny, id) { camera_point(depth, frame, nx, ny) } else { None };
            let along = |prev: Option<Vector3<f64>>, next: Option<Vector3<f64>>| match (prev, next) {
                (Some(a), Some(b)) => Some(b - a),
                (Some(a), None) => Some(p - a),
                (None, Some(b)) => Some(b - p),
                (None, None) => None,
            };
            let dx = along(
                if x > 0 { neighbour(x - 1, y) } else { None },
                if x + 1 < w { neighbour(x + 1, y) } else { None },
            );
            let dy = along(
                if y > 0 { neighbour(x, y - 1) } else { None },
                if y + 1 < h { neighbour(x, y + 1) } else { None },
            );
            let light = match (dx, dy) {
                (Some(dx), Some(dy)) => {
                    let n = dx.cross(&dy);
                    let cos = if n.norm() > 0.0 { (n.normalize().dot(&p.normalize())).abs() } else { 1.0 };
                    AMBIENT + (1.0 - AMBIENT) * cos
                }
                _ => 1.0,
            };
            let shaded = base.map(|c| (f64::from(c) * light).round().clamp(0.0, 255.0) as u8);
            image.put_pixel(x as u32, y as u32, Rgb(shaded));
        }
    }
    Ok(image)
}

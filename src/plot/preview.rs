//! A colour preview of a simulated frame: each object and environment piece in
//! its own colour (the target red, as in the paper's Fig. 4), Lambert-shaded
//! with the light at the camera.

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::render::Ray;
use crate::scene::{SimScene, ENVIRONMENT_ID};
use crate::sensor::Intrinsics;
use crate::Result;

/// Colour (linear RGB in [0, 1], before shading) of part `part` of the
/// geometry `id` when the target is `target_id`: the target in reds, the
/// environment's pieces (top or shelf floor, back wall, then cabinet or the
/// shelf's board above and side walls) in wood and wall tones, the
/// other objects from an eight-colour palette, parts of one object in darker shades.
pub fn base_colour(id: u32, target_id: u32, part: usize) -> [f64; 3] {
    const PALETTE: [[f64; 3]; 8] = [
        [0.25, 0.45, 0.85],
        [0.30, 0.70, 0.35],
        [0.90, 0.75, 0.20],
        [0.55, 0.35, 0.75],
        [0.20, 0.70, 0.75],
        [0.85, 0.50, 0.15],
        [0.60, 0.60, 0.60],
        [0.45, 0.30, 0.20],
    ];
    if id == target_id {
        // The target is red, as in the paper's Fig. 4; parts in darker reds.
        let k = 1.0 - 0.25 * (part % 3) as f64;
        return [0.9 * k, 0.08 * k, 0.08 * k];
    }
    if id == ENVIRONMENT_ID {
        // Pieces: table, counter top or shelf floor; back wall; cabinet, or the
        // shelf's board above and side walls.
        const PIECES: [[f64; 3]; 3] = [[0.78, 0.72, 0.62], [0.88, 0.88, 0.86], [0.62, 0.50, 0.40]];
        return PIECES[part.min(2)];
    }
    let c = PALETTE[(id as usize - 1) % PALETTE.len()];
    let k = 1.0 - 0.2 * (part % 3) as f64;
    [c[0] * k, c[1] * k, c[2] * k]
}

/// The preview of `sim` seen by a camera with `intrinsics` at
/// `world_from_camera` (OpenCV axes): [`base_colour`] shaded by
/// `0.25 + 0.75 |n . d|`, a dark grey where no ray hits.
pub fn scene_preview(sim: &SimScene, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RgbImage> {
    let intr = intrinsics;
    let (w, h) = (intr.width as u32, intr.height as u32);
    let pose = world_from_camera;
    let eye = Point3::from(pose.translation.vector);
    let rays: Vec<Ray> = (0..intr.width * intr.height)
        .map(|i| Ray::new(eye, pose.rotation * intr.pixel_ray((i % intr.width) as f64, (i / intr.width) as f64)))
        .collect();
    let hits = sim.caster().intersect(&rays)?;
    let scene = sim.scene();
    let target_id = sim.target_id();
    let mut preview = RgbImage::new(w, h);
    for (i, (hit, ray)) in hits.iter().zip(&rays).enumerate() {
        let colour = match hit {
            None => [0.12, 0.12, 0.14],
            Some(hit) => {
                let part = match hit.geometry_id {
                    // Environment pieces are boxes of 12 triangles each.
                    ENVIRONMENT_ID => hit.primitive_id as usize / 12,
                    id => scene.objects[id as usize - 1].object.part_of(hit.primitive_id as usize),
                };
                let base = base_colour(hit.geometry_id, target_id, part);
                let dir: Vector3<f64> = ray.direction.normalize();
                let lambert = hit.normal.dot(&-dir).abs();
                let k = 0.25 + 0.75 * lambert;
                base.map(|c| c * k)
            }
        };
        let px = colour.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
        preview.put_pixel(i as u32 % w, i as u32 / w, Rgb(px));
    }
    Ok(preview)
}

/// What [`write_rendered_frame`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenderedFiles {
    /// The folder.
    pub dir: std::path::PathBuf,
    /// The files, by name.
    pub files: Vec<&'static str>,
    /// Target pixels in the frame.
    pub target_pixels: usize,
}

/// Renders `sim` from `view` into the recorded-frame folder `dir`
/// (`depth.png`, `depth.npy`, `mask.png`, `color.png`, `camera.json`, as
/// `avplug plan` reads them) with `ids.png` (16-bit geometry ids, 65535 for
/// no hit) and `preview.png`. With `noise_seed`, the depth carries the
/// structured-light noise model; the colour is shaded by the true surface.
pub fn write_rendered_frame(
    sim: &SimScene, view: &crate::geometry::View, dir: &std::path::Path, noise_seed: Option<u64>,
) -> Result<RenderedFiles> {
    use crate::sensor::frames::{write_frame_with, write_png16, DepthFormats};
    let mut obs = sim.render(view)?;
    let color = crate::render::color::color_image(&obs.frame, &obs.ids, sim.target_id())?;
    if let Some(seed) = noise_seed {
        obs.frame.depth = crate::sensor::DepthNoise::default().apply(&obs.frame.depth, seed)?;
    }
    write_frame_with(dir, &obs.frame, DepthFormats::default(), Some(sim.scene().environment.kind.name()))?;
    let save = |image: &RgbImage, name: &str| -> Result<()> {
        let path = dir.join(name);
        image.save(&path).map_err(|e| crate::Error::bad_file(&path, format!("cannot write: {e}")))
    };
    save(&color, "color.png")?;
    let intr = obs.frame.intrinsics;
    let ids: Vec<u16> =
        obs.ids.iter().map(|&id| if id == crate::render::NO_HIT { u16::MAX } else { id.min(65534) as u16 }).collect();
    write_png16(&dir.join("ids.png"), intr.width as u32, intr.height as u32, ids)?;
    save(&scene_preview(sim, &intr, &obs.frame.world_from_camera)?, "preview.png")?;
    Ok(RenderedFiles {
        dir: dir.to_path_buf(),
        files: vec!["depth.png", "depth.npy", "mask.png", "color.png", "camera.json", "ids.png", "preview.png"],
        target_pixels: obs.frame.target_pixels(),
    })
}

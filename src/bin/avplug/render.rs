//! `avplug render SCENE`: one simulated RGBD frame written as a recorded frame
//! (depth.png, depth.npy, mask.png, camera.json) plus ids.png and preview.png.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::geometry::{SphericalAngles, ViewSphere};
use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::render::{Ray, NO_HIT};
use avplug::scene::{SimScene, ENVIRONMENT_ID};
use avplug::sensor::frames::{write_frame, write_png16, DepthFormats};
use avplug::sensor::DepthNoise;
use image::{ImageBuffer, Rgb};
use nalgebra::{Point3, Vector3};

/// Arguments of `avplug render`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene file.
    scene: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Apply the structured-light depth noise model with this seed.
    #[arg(long)]
    noise_seed: Option<u64>,
}

/// A view given on the command line.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// Camera position on the view sphere: polar,azimuth in degrees (polar from +z).
    #[arg(long, value_name = "POLAR,AZIMUTH")]
    pub view: Option<String>,
    /// Focal point x,y on the worksurface, metres.
    #[arg(long, value_name = "X,Y", default_value = "0,0")]
    pub focal: String,
}

fn pair(text: &str, what: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b] = parts[..] else {
        bail!("{what} '{text}' must be two numbers separated by a comma")
    };
    let a: f64 = a.parse().with_context(|| format!("{what} '{text}'"))?;
    let b: f64 = b.parse().with_context(|| format!("{what} '{text}'"))?;
    if !(a.is_finite() && b.is_finite()) {
        bail!("{what} '{text}' must be finite");
    }
    Ok((a, b))
}

impl ViewArgs {
    /// The view on `scene`'s sphere; warns on stderr when outside its bounds.
    pub fn resolve(&self, scene: &SimScene) -> Result<View> {
        let Some(text) = &self.view else {
            bail!("give a view with --view POLAR,AZIMUTH (degrees)")
        };
        let (polar, azimuth) = pair(text, "--view")?;
        let (x, y) = pair(&self.focal, "--focal")?;
        let env = &scene.scene().environment;
        let angles = SphericalAngles {
            polar_deg: polar,
            azimuth_deg: azimuth,
        };
        if !env.view_bounds.contains(angles) {
            eprintln!(
                "warning: view ({polar}, {azimuth}) is outside the scene's bounds polar {:?}, azimuth {:?}",
                env.view_bounds.polar_deg, env.view_bounds.azimuth_deg
            );
        }
        let sphere = ViewSphere::new(env.sphere_radius)?;
        Ok(View::on_sphere(&sphere, angles, Point3::new(x, y, 0.0)))
    }
}

/// Colour of an object or environment piece (before shading).
fn base_colour(id: u32, target_id: u32, part: usize) -> [f64; 3] {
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
        // Pieces: table or counter top, back wall, cabinet.
        const PIECES: [[f64; 3]; 3] = [[0.78, 0.72, 0.62], [0.88, 0.88, 0.86], [0.62, 0.50, 0.40]];
        return PIECES[part.min(2)];
    }
    let c = PALETTE[(id as usize - 1) % PALETTE.len()];
    let k = 1.0 - 0.2 * (part % 3) as f64;
    [c[0] * k, c[1] * k, c[2] * k]
}

pub fn run(args: Args) -> Result<()> {
    let sim = SimScene::load(&args.scene, Backends::default().ray_casters)?;
    let view = args.view.resolve(&sim)?;
    let mut obs = sim.render(&view)?;
    if let Some(seed) = args.noise_seed {
        obs.frame.depth = DepthNoise::default().apply(&obs.frame.depth, seed)?;
    }
    write_frame(&args.out, &obs.frame, DepthFormats::default())?;
    let intr = obs.frame.intrinsics;
    let (w, h) = (intr.width as u32, intr.height as u32);
    let ids: Vec<u16> = obs
        .ids
        .iter()
        .map(|&id| {
            if id == NO_HIT {
                u16::MAX
            } else {
                id.min(65534) as u16
            }
        })
        .collect();
    write_png16(&args.out.join("ids.png"), w, h, ids)?;
    // Preview: Lambert shading by the hit normal, light from the camera.
    let pose = obs.frame.world_from_camera;
    let eye = Point3::from(pose.translation.vector);
    let rays: Vec<Ray> = (0..intr.width * intr.height)
        .map(|i| {
            Ray::new(
                eye,
                pose.rotation * intr.pixel_ray((i % intr.width) as f64, (i / intr.width) as f64),
            )
        })
        .collect();
    let hits = sim.caster().intersect(&rays)?;
    let scene = sim.scene();
    let target_id = sim.target_id();
    let mut preview = ImageBuffer::<Rgb<u8>, Vec<u8>>::new(w, h);
    for (i, (hit, ray)) in hits.iter().zip(&rays).enumerate() {
        let colour = match hit {
            None => [0.12, 0.12, 0.14],
            Some(hit) => {
                let part = match hit.geometry_id {
                    // Environment pieces are boxes of 12 triangles each.
                    ENVIRONMENT_ID => hit.primitive_id as usize / 12,
                    id => scene.objects[id as usize - 1]
                        .object
                        .part_of(hit.primitive_id as usize),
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
    let path = args.out.join("preview.png");
    preview
        .save(&path)
        .with_context(|| format!("writing {}", path.display()))?;
    println!(
        "wrote {}: depth.png, depth.npy, mask.png, camera.json, ids.png, preview.png ({} target pixels)",
        args.out.display(),
        obs.frame.target_pixels()
    );
    Ok(())
}

//! `avplug render SCENE`: one simulated RGBD frame written as a recorded frame
//! (depth.png, depth.npy, mask.png, color.png, camera.json) plus ids.png and
//! preview.png.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};
use avplug::plot::preview::scene_preview;
use avplug::render::color::color_image;
use avplug::render::NO_HIT;
use avplug::scene::SimScene;
use avplug::sensor::frames::{write_frame, write_png16, DepthFormats};
use avplug::sensor::DepthNoise;
use nalgebra::Point3;

use crate::setup::{Pair, PairParser};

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
    #[arg(long, value_name = "POLAR,AZIMUTH", value_parser = PairParser::degrees("60,0"))]
    pub view: Option<Pair>,
    /// Focal point x,y on the worksurface, metres.
    #[arg(long, value_name = "X,Y", default_value = "0,0", value_parser = PairParser::metres("0.05,0.1"))]
    pub focal: Pair,
}

impl ViewArgs {
    /// The view on `scene`'s sphere; warns on stderr when outside its bounds.
    pub fn resolve(&self, scene: &SimScene) -> Result<View> {
        let Some(Pair(polar, azimuth)) = self.view else { bail!("give a view with --view POLAR,AZIMUTH (degrees)") };
        let Pair(x, y) = self.focal;
        let env = &scene.scene().environment;
        let angles = SphericalAngles { polar_deg: polar, azimuth_deg: azimuth };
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

pub fn run(args: Args) -> Result<()> {
    let sim = SimScene::load(&args.scene, Backends::default().ray_casters)?;
    let view = args.view.resolve(&sim)?;
    let mut obs = sim.render(&view)?;
    // Shaded by the true surface, before any depth noise.
    let color = color_image(&obs.frame, &obs.ids, sim.target_id())?;
    if let Some(seed) = args.noise_seed {
        obs.frame.depth = DepthNoise::default().apply(&obs.frame.depth, seed)?;
    }
    write_frame(&args.out, &obs.frame, DepthFormats::default())?;
    let path = args.out.join("color.png");
    color.save(&path).with_context(|| format!("writing {}", path.display()))?;
    let intr = obs.frame.intrinsics;
    let (w, h) = (intr.width as u32, intr.height as u32);
    let ids: Vec<u16> = obs.ids.iter().map(|&id| if id == NO_HIT { u16::MAX } else { id.min(65534) as u16 }).collect();
    write_png16(&args.out.join("ids.png"), w, h, ids)?;
    let preview = scene_preview(&sim, &intr, &obs.frame.world_from_camera)?;
    let path = args.out.join("preview.png");
    preview.save(&path).with_context(|| format!("writing {}", path.display()))?;
    println!(
        "wrote {}: depth.png, depth.npy, mask.png, color.png, camera.json, ids.png, preview.png ({} target pixels)",
        args.out.display(),
        obs.frame.target_pixels()
    );
    Ok(())
}

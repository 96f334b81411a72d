//! `avplug render SCENE`: one simulated RGBD frame written as a recorded frame
//! (depth.png, depth.npy, mask.png, color.png, camera.json) plus ids.png and
//! preview.png.

use std::path::PathBuf;

use anyhow::{bail, Result};
use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};
use avplug::plot::preview::write_rendered_frame;
use avplug::scene::SimScene;
use nalgebra::Point3;

use crate::setup::{Pair, PairParser};

/// Arguments of `avplug render` (a render needs `--view`; `inspect` takes it optionally).
#[derive(clap::Args)]
#[command(mut_arg("view", |a| a.required(true)))]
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
    let written = write_rendered_frame(&sim, &view, &args.out, args.noise_seed)?;
    println!("wrote {}: {} ({} target pixels)", written.dir.display(), written.files.join(", "), written.target_pixels);
    Ok(())
}

//! `avplug inspect SCENE`: objects, sizes, poses, and what a view sees of the target.

use std::path::PathBuf;

use anyhow::Result;
use avplug::geometry::SphericalAngles;
use avplug::scene::{object_id, SimScene};

use crate::render::ViewArgs;

/// Arguments of `avplug inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene file.
    scene: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    /// Surface samples for the visible fraction.
    #[arg(long, default_value_t = 4000)]
    samples: usize,
}

pub fn run(args: Args) -> Result<()> {
    let sim = SimScene::load(&args.scene, avplug::backends::Backends::default().ray_casters)?;
    let scene = sim.scene();
    let env = &scene.environment;
    println!(
        "environment {}: worksurface {} m x {} m, view sphere r = {} m, polar {:?} deg, azimuth {:?} deg, camera {}x{} f = {}",
        env.kind,
        env.worksurface[0],
        env.worksurface[1],
        env.sphere_radius,
        env.view_bounds.polar_deg,
        env.view_bounds.azimuth_deg,
        env.intrinsics.width,
        env.intrinsics.height,
        env.intrinsics.fx
    );
    println!(
        "{:>3} {:>3} {:<20} {:>22} {:>24} {:>8} {:>7}",
        "#", "id", "object", "size x,y,z (mm)", "com x,y,z (mm)", "rest", "mass g"
    );
    for (k, o) in scene.objects.iter().enumerate() {
        let mesh = o.world_mesh();
        let (lo, hi) = mesh.bounds();
        let s = (hi - lo) * 1e3;
        let c = o.world_center_of_mass() * 1e3;
        let rest = o.resting_pose().map(|(i, yaw)| format!("{i}@{yaw:.0}"));
        println!(
            "{:>3} {:>3} {:<20} {:>22} {:>24} {:>8} {:>7.0}{}",
            k,
            object_id(k),
            o.label,
            format!("{:.0},{:.0},{:.0}", s.x, s.y, s.z),
            format!("{:.1},{:.1},{:.1}", c.x, c.y, c.z),
            rest.unwrap_or_else(|| "-".into()),
            o.object.model.mass.mass * 1e3,
            if o.target { "  <- target" } else { "" }
        );
        let model = &o.object.model;
        if model.solid != avplug::scene::MassSolid::ClosedMesh || !model.repairs.is_empty() {
            println!(
                "        mass of its {} ({} bodies); repaired: {}",
                model.solid.describe(),
                model.bodies,
                model.repairs
            );
        }
    }
    if args.view.view.is_some() {
        let view = args.view.resolve(&sim)?;
        let angles = SphericalAngles::of(&view.position.coords)?;
        let vis = sim.target_visibility(&view, args.samples, 0)?;
        println!(
            "view polar {:.1} azimuth {:.1} focal ({:.3}, {:.3}): target {} pixels, {:.1}% of its surface visible",
            angles.polar_deg,
            angles.azimuth_deg,
            view.focal_point.x,
            view.focal_point.y,
            vis.pixels,
            100.0 * vis.surface_fraction
        );
        for (name, pixels, fraction) in &vis.parts {
            println!("  part {name:<16} {pixels:>7} pixels, {:>5.1}% of its surface visible", 100.0 * fraction);
        }
    }
    println!("(rest: stable pose index @ yaw in degrees, '-' when the object rests otherwise)");
    Ok(())
}

//! `avplug depth-survey`: how the robot's depth grasp planner answers on a
//! scene's grid views, on exact, millimetre-quantised and noisy depth, with
//! the mesh model's quality on its contacts.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use avplug::scene::file::{ObjectEntry, PoseEntry, SceneFile};
use avplug::scene::world::Scene;
use avplug::scene::{BuiltinObject, EnvironmentKind, SimScene};
use avplug::sim::depth_survey::{survey_depth_planner, to_markdown, DepthSurveyParams};

/// Arguments of `avplug depth-survey`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene files (TOML) to survey; without them, each of `--targets`
    /// alone at the worksurface centre in each of its `--poses` most likely
    /// stable poses.
    scenes: Vec<PathBuf>,
    /// Built-in targets surveyed without scene files.
    #[arg(long, value_delimiter = ',', default_value = "lightbulb,cfl,flashlight,spray_bottle,fire_extinguisher")]
    targets: Vec<String>,
    /// Environment of the built-in targets' scenes.
    #[arg(long, default_value = "robot", value_parser = crate::named::<EnvironmentKind>())]
    env: EnvironmentKind,
    /// Stable poses per built-in target, most likely first.
    #[arg(long, default_value_t = 1)]
    poses: usize,
    /// Noise draws per view.
    #[arg(long, default_value_t = 3)]
    draws: usize,
    /// Seed of the noise draws and the mesh model's samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Candidate spacing of the depth planner, pixels (default: the planner's).
    #[arg(long)]
    stride: Option<usize>,
    /// Score the sector levels' plain residual, without subtracting the noise estimate.
    #[arg(long)]
    keep_noise: bool,
    /// Print the surveys (with every view) as JSON.
    #[arg(long)]
    json: bool,
}

const IDENTITY: [[f64; 4]; 4] =
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

fn target_scene(env: EnvironmentKind, object: BuiltinObject, pose: usize) -> SceneFile {
    SceneFile {
        environment: env,
        worksurface: None,
        sphere_radius: None,
        view_bounds: None,
        intrinsics: None,
        extraction: None,
        objects: vec![ObjectEntry {
            pose: PoseEntry {
                stable_pose: Some(pose),
                x: Some(0.0),
                y: Some(0.0),
                yaw_deg: Some(0.0),
                transform: None,
            },
            ..ObjectEntry::builtin(object, IDENTITY, true)
        }],
    }
}

pub fn run(args: Args) -> Result<()> {
    let mut params = DepthSurveyParams { noise_draws: args.draws, seed: args.seed, ..DepthSurveyParams::default() };
    params.planner.subtract_noise = !args.keep_noise;
    if let Some(stride) = args.stride {
        params.planner.stride_px = stride;
    }
    let casters = avplug::backends::BackendChoice::default().backends()?.ray_casters;
    let mut scenes: Vec<(String, SimScene)> = Vec::new();
    for path in &args.scenes {
        scenes.push((path.display().to_string(), SimScene::load(path, casters.clone())?));
    }
    if args.scenes.is_empty() {
        if args.poses == 0 {
            bail!("--poses must be at least 1");
        }
        for name in &args.targets {
            let object = BuiltinObject::from_name(name)?;
            let available = object.prepared()?.poses.len();
            for pose in 0..args.poses.min(available) {
                let file = target_scene(args.env, object, pose);
                let label = format!("{name}, pose {pose}");
                let scene = Scene::from_file(file, Path::new("."), Path::new(&label))?;
                scenes.push((label, SimScene::new(scene, casters.clone())?));
            }
        }
    }
    let mut surveys = Vec::new();
    for (name, sim) in &scenes {
        surveys.push(survey_depth_planner(name, sim, &params)?);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&surveys)?);
    } else {
        print!("{}", to_markdown(&surveys, params.threshold));
    }
    Ok(())
}

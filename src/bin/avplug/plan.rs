//! `avplug plan RECORDING`: what AVPLUG would do next after the recorded
//! frames (a folder of frame folders or a TUM RGB-D sequence).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::backends::BackendChoice;
use avplug::geometry::{SphericalAngles, View};
use avplug::planner::recorded::{
    plan_from_recording, prepare_target_source, FramePlanSetup, FrameRecord, RecordingOptions,
};
use avplug::planner::{Decision, PlannerConfig, Workspace};
use avplug::scene::file::ObjectSource;
use avplug::scene::{Environment, EnvironmentKind};
use avplug::sensor::color::{HsvDetector, HsvRange};
use avplug::sensor::frames::{FrameSelection, MaskSource};

use crate::setup::{Pair, PairParser};

/// Arguments of `avplug plan`.
#[derive(clap::Args)]
pub struct Args {
    /// The recording: a folder with one sub-folder per frame (camera.json,
    /// depth.npy or depth.png, mask.png and/or color.png), in capture order
    /// by name; a TUM RGB-D sequence (rgb.txt, depth.txt, groundtruth.txt);
    /// or a ROS 2 bag (a rosbag2 folder with metadata.yaml, or an .mcap file).
    #[arg(value_name = "RECORDING")]
    recording: PathBuf,
    /// The target detector's colours for frames without mask.png:
    /// H_MIN,H_MAX,S_MIN,V_MIN in OpenCV's ranges (H in [0,180), S and V in
    /// [0,255]); H_MIN > H_MAX wraps through 0, as red needs.
    #[arg(long, value_name = "H_MIN,H_MAX,S_MIN,V_MIN", default_value_t = HsvRange::default())]
    target_hsv: HsvRange,
    /// Returns farther than this from the camera carve free space only,
    /// metres (default: the config's max_range, else the view sphere's diameter).
    #[arg(long, value_name = "METRES")]
    max_range: Option<f64>,
    /// Camera intrinsics FX,FY,CX,CY in pixels, for a TUM sequence without
    /// them in its camera.json (overrides it).
    #[arg(long, value_name = "FX,FY,CX,CY", value_parser = pinhole)]
    intrinsics: Option<[f64; 4]>,
    /// Plan on frames A..B only (indices in capture order, half-open; A.. or ..B).
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// Plan on every N-th frame (of the --frames range).
    #[arg(long, value_name = "N", default_value_t = 1)]
    every: usize,
    /// A bag's depth image topic (found automatically when there is one).
    #[arg(long, value_name = "TOPIC")]
    depth_topic: Option<String>,
    /// A bag's camera info topic (found automatically when there is one).
    #[arg(long, value_name = "TOPIC")]
    info_topic: Option<String>,
    /// A bag's colour image topic (found automatically when there is one).
    #[arg(long, value_name = "TOPIC")]
    color_topic: Option<String>,
    /// The tf frame of the planner's world (worksurface centre, z up) in a bag.
    #[arg(long, value_name = "FRAME", default_value = "world")]
    world_frame: String,
    /// The target: a built-in object name or a mesh file (.obj, .stl, .ply, .gltf, .glb).
    #[arg(long, default_value = "lightbulb")]
    target: String,
    /// Scale of a mesh target's vertices (e.g. 0.001 for millimetres).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Environment: tabletop, counter, robot or shelf (worksurface, view sphere, view bounds).
    #[arg(long, default_value = "tabletop", value_parser = crate::named::<EnvironmentKind>())]
    env: EnvironmentKind,
    /// View sphere radius, metres (overrides the environment's).
    #[arg(long)]
    radius: Option<f64>,
    /// Allowed polar angles MIN,MAX in degrees (overrides the environment's).
    #[arg(long, value_name = "MIN,MAX", value_parser = PairParser::degrees("45,75"))]
    polar: Option<Pair>,
    /// Allowed azimuths MIN,MAX in degrees (overrides the environment's).
    #[arg(long, value_name = "MIN,MAX", allow_hyphen_values = true, value_parser = PairParser::degrees("-45,45"))]
    azimuth: Option<Pair>,
    /// Planner configuration file (TOML; missing keys keep their defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// How a grasp's approach is checked: `octree` (the map's rays),
    /// `points` (the tool swept through the observed points) or `both`;
    /// default: the configuration's.
    #[arg(long, value_parser = crate::named::<avplug::planner::GraspCheck>())]
    grasp_check: Option<avplug::planner::GraspCheck>,
    /// Backends of every component: native (OctoMap, OpenCV, CGAL, Embree)
    /// or pure (their pure-Rust twins); default: native when built with it.
    #[arg(long, value_parser = crate::named::<BackendChoice>())]
    backends: Option<BackendChoice>,
    /// Seed of the policy's sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    rerun: crate::setup::RerunArgs,
    /// Print one JSON document (per-frame records and the final decision).
    #[arg(long)]
    json: bool,
}

/// `FX,FY,CX,CY`: four finite numbers, pixels.
fn pinhole(text: &str) -> std::result::Result<[f64; 4], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("{text:?} has a value that is not a finite number (expected FX,FY,CX,CY in pixels)"))?;
    <[f64; 4]>::try_from(values)
        .map_err(|v| format!("{text:?} has {} values where FX,FY,CX,CY needs 4 (pixels)", v.len()))
}

fn angles(view: &View) -> String {
    view.angles().map_or_else(
        |_| "?".into(),
        |a: SphericalAngles| format!("polar {:.1} deg, azimuth {:.1} deg", a.polar_deg, a.azimuth_deg),
    )
}

fn vec3(v: &[f64]) -> String {
    format!("({:.4}, {:.4}, {:.4})", v[0], v[1], v[2])
}

fn describe(k: usize, r: &FrameRecord) -> String {
    let stages: Vec<String> = r.plan.stages.iter().map(|s| format!("{} {:.1}", s.stage, s.ms)).collect();
    let q = r.best_grasp_quality.map_or(String::new(), |q| format!(", best q={q:.3}"));
    let mask = match r.mask_source {
        MaskSource::Mask => "recorded mask",
        MaskSource::Hsv => "HSV detector",
    };
    format!(
        "frame {k} {}: camera {} ({})\n  {} target px ({mask}), {} px without depth\n  depth planner: {} grasps{q} ({:.1} ms)\n  branch {} | target px {} | grasps known {} ({} colliding) | feasible cells {} | locations {} | clear views {}\n  {}\n  planning {:.1} ms [{}]",
        r.frame,
        vec3(r.view.position.coords.as_slice()),
        angles(&r.view),
        r.target_pixels,
        r.invalid_depth_pixels,
        r.grasps_found,
        r.grasp_planner_ms,
        r.plan.reasons.branch,
        r.plan.reasons.target_pixels,
        r.plan.reasons.grasps_known,
        r.plan.reasons.grasps_colliding,
        r.plan.reasons.feasible_cells,
        r.plan.reasons.candidate_locations,
        r.plan.reasons.candidate_views,
        r.plan.reasons.note,
        r.planning_ms,
        stages.join(", ")
    )
}

pub fn run(args: Args) -> Result<()> {
    if !args.recording.exists() {
        bail!("recording {} does not exist", args.recording.display());
    }
    let mut setup = FramePlanSetup {
        seed: args.seed,
        detector: HsvDetector::with_range(args.target_hsv),
        ..FramePlanSetup::default()
    };
    if let Some(path) = &args.config {
        setup.planner = PlannerConfig::from_file(path)?;
    }
    if let Some(check) = args.grasp_check {
        setup.planner.grasp_check = check;
    }
    if let Some(range) = args.max_range {
        if !(range.is_finite() && range > 0.0) {
            bail!("--max-range {range} must be a positive number of metres");
        }
        setup.planner.max_range = Some(range);
    }
    let intrinsics = args.intrinsics;
    let selection = match &args.frames {
        Some(range) => FrameSelection::parse(range, args.every)?,
        None => FrameSelection { every: args.every, ..FrameSelection::default() },
    };
    let options = RecordingOptions {
        intrinsics,
        selection,
        depth_topic: args.depth_topic.clone(),
        info_topic: args.info_topic.clone(),
        color_topic: args.color_topic.clone(),
        world_frame: Some(args.world_frame.clone()),
    };
    if let Some(b) = args.backends {
        setup.backends = b;
    }
    let env = Environment::new(args.env);
    let polar = args.polar.map(|Pair(a, b)| [a, b]);
    let azimuth = args.azimuth.map(|Pair(a, b)| [a, b]);
    let workspace = Workspace::of_environment(&env, args.radius, polar, azimuth)?;
    let target = prepare_target_source(&ObjectSource::named(&args.target, args.scale).context("--target")?, &setup)?;
    let mut sink = args.rerun.sink("avplug plan", &workspace, &setup.planner)?;
    let plan = plan_from_recording(
        &args.recording,
        &options,
        &target,
        workspace,
        &setup,
        sink.as_deref_mut().map(|s| s as &mut dyn avplug::planner::StepSink),
    )?;
    if let Some(sink) = sink.as_mut() {
        sink.finish()?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(());
    }
    if let Some(a) = &plan.association {
        println!(
            "TUM sequence: {} depth images, {} without colour within 20 ms, {} without ground truth; {} associated, {} planned on",
            a.depth_images,
            a.without_color,
            a.without_pose,
            a.associated,
            plan.records.len()
        );
    }
    if let Some(t) = &plan.topics {
        println!(
            "ROS 2 bag: depth {}, camera info {}, colour {}, poses from tf frame {}",
            t.depth,
            t.info,
            t.color.as_deref().unwrap_or("none"),
            t.world_frame
        );
    }
    for (k, r) in plan.records.iter().enumerate() {
        println!("{}", describe(k, r));
    }
    match plan.decision {
        Decision::Move { view } => println!(
            "next: move the camera to {} looking at {} ({})",
            vec3(view.position.coords.as_slice()),
            vec3(view.focal_point.coords.as_slice()),
            angles(&view)
        ),
        Decision::Grasp { grasp, view } => println!(
            "next: grasp at contact {} approaching along {} (q={:.3}); aligned view {} ({})",
            vec3(grasp.contact.coords.as_slice()),
            vec3(grasp.approach.as_slice()),
            grasp.quality,
            vec3(view.position.coords.as_slice()),
            angles(&view)
        ),
        Decision::Fail => println!("next: no candidate remains (no clear unvisited view and no clear grasp)"),
    }
    Ok(())
}

//! `avplug plan RECORDING`: what AVPLUG would do next after the recorded
//! frames (a folder of frame folders, a TUM RGB-D sequence or a ROS 2 bag),
//! with each frame's diagnostics and warnings.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avplug::backends::BackendChoice;
use avplug::geometry::{SphericalAngles, View};
use avplug::planner::recorded::{
    plan_from_recording, prepare_target_source, FramePlanSetup, FrameRecord, RecordingOptions,
};
use avplug::planner::{Decision, PlannerConfig, Workspace, WorksurfacePlacement};
use avplug::scene::file::ObjectSource;
use avplug::scene::{Environment, EnvironmentKind};
use avplug::sensor::color::{HsvDetector, HsvRange};
use avplug::sensor::frames::ReadOptions;
use avplug::sensor::frames::{FrameSelection, MaskSource};

use crate::setup::{Pair, PairParser};

/// Arguments of `avplug plan`.
#[derive(clap::Args)]
pub struct Args {
    /// The recording: a folder with one sub-folder per frame (camera.json,
    /// depth.npy or depth.png, mask.png and/or color.png or .jpg), in
    /// capture order by name; a TUM RGB-D sequence (rgb.txt, depth.txt,
    /// groundtruth.txt); or a ROS 2 bag (a rosbag2 folder, or one .mcap or
    /// .db3 file).
    #[arg(value_name = "RECORDING")]
    recording: PathBuf,
    /// The target detector's colours for frames without mask.png:
    /// H_MIN,H_MAX,S_MIN,V_MIN in OpenCV's ranges (H in [0,180), S and V in
    /// [0,255]); H_MIN > H_MAX wraps through 0, as red needs.
    #[arg(long, value_name = "H_MIN,H_MAX,S_MIN,V_MIN", default_value_t = HsvRange::default())]
    target_hsv: HsvRange,
    /// Detect the target by colour (--target-hsv) also in frames that have
    /// mask.png, as in frames without one.
    #[arg(long)]
    ignore_mask: bool,
    /// Returns farther than this from the camera carve free space only,
    /// metres (default: the config's max_range, else the view sphere's diameter).
    #[arg(long, value_name = "METRES")]
    max_range: Option<f64>,
    /// Camera intrinsics FX,FY,CX,CY in pixels, for a TUM sequence without
    /// them in its camera.json (overrides it).
    #[arg(long, value_name = "FX,FY,CX,CY", value_parser = pinhole)]
    intrinsics: Option<[f64; 4]>,
    /// A TUM sequence's camera trajectory (`timestamp tx ty tz qx qy qz qw`
    /// lines, e.g. a tracker's estimate) instead of its groundtruth.txt.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// 16-bit depth values that mean "no return" besides 0 (drivers' "too
    /// far / invalid" sentinels), comma-separated, or `none`.
    #[arg(long, value_name = "VALUES", default_value = "65535", value_parser = no_return_values)]
    depth_no_return: NoReturnValues,
    /// Where the worksurface lies: `given` (the recording's world origin,
    /// z up) or `fit` (the support plane below the target in the first
    /// frame, centred on the target; without --radius the view sphere's
    /// radius becomes the first camera's distance).
    #[arg(long, default_value = "given", value_parser = crate::named::<WorksurfacePlacement>())]
    worksurface: WorksurfacePlacement,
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
    /// Environment: tabletop, counter, robot or shelf (worksurface, view
    /// sphere, view bounds, extraction); default: the one `camera.json`
    /// names (frames of `avplug render`), else tabletop.
    #[arg(long, value_parser = crate::named::<EnvironmentKind>())]
    env: Option<EnvironmentKind>,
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

/// The values of `--depth-no-return`.
#[derive(Debug, Clone)]
struct NoReturnValues(Vec<u16>);

/// `none`, or comma-separated 16-bit values.
fn no_return_values(text: &str) -> std::result::Result<NoReturnValues, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(NoReturnValues(Vec::new()));
    }
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<u16>()
                .map_err(|_| format!("{v:?} is not a 16-bit depth value (0 to 65535); give VALUES,... or none"))
        })
        .collect::<std::result::Result<Vec<u16>, String>>()
        .map(NoReturnValues)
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
    let d = &r.diagnostics;
    let sentinels = if d.sentinel_pixels > 0 {
        format!(" ({} of them no-return values)", d.sentinel_pixels)
    } else {
        String::new()
    };
    let drops = r.plan.reasons.grasp_drops;
    let other_drops: Vec<String> = avplug::planner::grasps::GraspDrops { colliding: 0, ..drops }.phrases();
    let dropped = if other_drops.is_empty() { String::new() } else { format!("; {}", other_drops.join(", ")) };
    let mut lines = vec![
        format!("frame {k} {}: camera {} ({})", r.frame, vec3(r.view.position.coords.as_slice()), angles(&r.view)),
        format!("  {} target px ({mask}), {} px without depth{sentinels}", r.target_pixels, r.invalid_depth_pixels),
        format!(
            "  {} returns: {} beyond range, {} in the worksurface box; camera {:.3} m from the sphere's centre (radius {:.3} m)",
            d.returns, d.beyond_range, d.in_worksurface_box, d.camera_distance_m, d.sphere_radius_m
        ),
    ];
    lines.extend(r.adjustments.iter().map(|a| format!("  read: {a}")));
    lines.extend(r.warnings.iter().map(|w| format!("  warning: {}; fix: {}", w.message, w.fix)));
    lines.push(format!(
        "  depth planner: {}{q} ({:.1} ms)",
        avplug::planner::plural(r.grasps_found, "grasp"),
        r.grasp_planner_ms
    ));
    lines.push(format!(
        "  branch {} | target px {} | grasps known {} ({} colliding{dropped}) | feasible cells {} | locations {} | clear views {}",
        r.plan.reasons.branch,
        r.plan.reasons.target_pixels,
        r.plan.reasons.grasps_known,
        r.plan.reasons.grasps_colliding,
        r.plan.reasons.feasible_cells,
        r.plan.reasons.candidate_locations,
        r.plan.reasons.candidate_views,
    ));
    lines.push(format!("  {}", r.plan.reasons.note));
    lines.push(format!("  planning {:.1} ms [{}]", r.planning_ms, stages.join(", ")));
    lines.join("\n")
}

/// The decision as the last line says it; the view's angles on the sphere
/// only in the planner's world (`on_sphere`), where they mean something.
fn next_step(decision: &Decision, on_sphere: bool) -> String {
    let angles = |view: &View| if on_sphere { format!(" ({})", angles(view)) } else { String::new() };
    match decision {
        Decision::Move { view } => format!(
            "move the camera to {} looking at {}{}",
            vec3(view.position.coords.as_slice()),
            vec3(view.focal_point.coords.as_slice()),
            angles(view)
        ),
        Decision::Grasp { grasp, view } => format!(
            "grasp at contact {} approaching along {} (q={:.3}); aligned view {}{}",
            vec3(grasp.contact.coords.as_slice()),
            vec3(grasp.approach.as_slice()),
            grasp.quality,
            vec3(view.position.coords.as_slice()),
            angles(view)
        ),
        Decision::Fail => "no candidate remains (no clear unvisited view and no clear grasp)".into(),
    }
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
        trajectory: args.trajectory.clone(),
        read: ReadOptions { no_return_units: args.depth_no_return.0.clone(), ignore_mask: args.ignore_mask },
    };
    setup.worksurface = args.worksurface;
    setup.radius_from_camera = args.radius.is_none();
    if let Some(b) = args.backends {
        setup.backends = b;
    }
    let recorded = avplug::sensor::frames::recorded_environment(&args.recording);
    let recorded_kind = recorded.as_deref().and_then(|name| name.parse::<EnvironmentKind>().ok());
    let (kind, env_source) = match (args.env, recorded_kind) {
        (Some(kind), Some(rec)) if kind != rec => {
            eprintln!(
                "warning: the frames were rendered in the {rec} environment; planning in the {kind} as --env says"
            );
            (kind, "--env")
        }
        (Some(kind), _) => (kind, "--env"),
        (None, Some(rec)) => (rec, "the recording's camera.json"),
        (None, None) => (EnvironmentKind::Tabletop, "the default; --env names another"),
    };
    let env = Environment::new(kind);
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
    println!("environment: {kind} ({env_source})");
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
    if let Some(fit) = &plan.worksurface.fit {
        let centre = [fit.t_recording_world[0][3], fit.t_recording_world[1][3], fit.t_recording_world[2][3]];
        println!(
            "worksurface: fitted to frame 0's support plane ({} of {} points within {:.0} mm, rms {:.1} mm), centred on the {} at {} with normal {} in the recording's frame; view sphere radius {:.3} m",
            fit.inliers,
            fit.points,
            1e3 * setup.plane_fit.inlier_m,
            1e3 * fit.rms_m,
            match fit.centred_on {
                avplug::planner::placement::FitCentre::Target => "target",
                avplug::planner::placement::FitCentre::OpticalAxis => "optical axis",
                avplug::planner::placement::FitCentre::Inliers => "plane's points",
            },
            vec3(&centre),
            vec3(&fit.normal),
            plan.worksurface.sphere_radius_m
        );
    }
    for (k, r) in plan.records.iter().enumerate() {
        println!("{}", describe(k, r));
    }
    let mut next = next_step(&plan.decision, true);
    if plan.decision == Decision::Fail {
        if let Some(last) = plan.records.last() {
            let drops = last.plan.reasons.grasp_drops.phrases();
            if !drops.is_empty() {
                next.push_str(&format!("; grasps dropped: {}", drops.join(", ")));
            }
        }
    }
    println!("next: {next}");
    if let Some(d) = &plan.decision_in_recording_frame {
        if *d != Decision::Fail {
            println!("  in the recording's frame: {}", next_step(d, false));
        }
    }
    Ok(())
}

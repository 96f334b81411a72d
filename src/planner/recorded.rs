//! Planning from recorded frames: a fresh AVPLUG policy takes in every frame
//! of a capture in order, through the same `Policy::plan` call the simulated
//! rollouts make (each frame fresh), with the grasps of the robot's
//! depth-image planner (§V-E) since real frames have no oracle. The decision
//! for the last frame is what the robot should do next.
//!
//! A capture is a folder of frame folders, a TUM RGB-D sequence or a ROS 2
//! bag ([`Recording`]). A frame without a recorded mask gets its target mask
//! from the HSV detector on its colour image, as on the paper's robot.

use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::backends::{BackendChoice, BackendNames};
use crate::geometry::View;
use crate::grasp::{
    default_cache_dir, plan_depth_grasps, DepthPlannerParams, GraspSetParams, SuctionCup, SuctionGrasp,
};
use crate::planner::placement::{fit_worksurface, PlaneFitParams, WorksurfaceFit, WorksurfacePlacement};
use crate::planner::{Avplug, Decision, PlannerConfig, Policy, Scoring, StepPlan, TargetKnowledge, Workspace};
use crate::planner::{PlanningCall, StepSink, TargetPrior};
use crate::scene::file::ObjectSource;
use crate::scene::PlaceableObject;
use crate::sensor::color::HsvDetector;
use crate::sensor::frames::{read_recorded_frame_with, FrameSelection, MaskSource, ReadOptions, RecordedFrame};
#[cfg(feature = "rosbag")]
use crate::sensor::rosbag::{open_bag, BagOptions, RosBag};
use crate::sensor::tum::{is_tum_sequence, open_tum, PinholeParams, TumAssociation, TumOptions, TumSequence};
use crate::sensor::Frame;
use crate::sensor::{is_ros_bag, BagTopics};
use crate::{Error, Result};

/// How frames are planned on, besides the target and the workspace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramePlanSetup {
    /// The planner's configuration.
    pub planner: PlannerConfig,
    /// The suction cup the depth planner ranks rings for.
    pub cup: SuctionCup,
    /// The depth-image grasp planner's parameters.
    pub depth_planner: DepthPlannerParams,
    /// The target's grasp set sampling (for its expected quality map).
    pub grasp_set: GraspSetParams,
    /// Where grasp sets are cached (`None`: compute every time).
    pub cache_dir: Option<PathBuf>,
    /// The backends the policy runs on.
    pub backends: BackendChoice,
    /// Seed of the policy's sampling.
    pub seed: u64,
    /// The target detector for frames without a recorded mask.
    pub detector: HsvDetector,
    /// Where the worksurface lies in the recording.
    #[serde(default)]
    pub worksurface: WorksurfacePlacement,
    /// With [`WorksurfacePlacement::Fit`]: whether the view sphere's radius
    /// becomes the first camera's distance from the fitted centre (when no
    /// radius was given).
    #[serde(default)]
    pub radius_from_camera: bool,
    /// How the support plane is fitted.
    #[serde(default)]
    pub plane_fit: PlaneFitParams,
}

impl Default for FramePlanSetup {
    fn default() -> Self {
        FramePlanSetup {
            planner: PlannerConfig::default(),
            cup: SuctionCup::default(),
            depth_planner: DepthPlannerParams::default(),
            grasp_set: GraspSetParams::default(),
            cache_dir: Some(default_cache_dir()),
            backends: BackendChoice::default(),
            seed: 0,
            detector: HsvDetector::default(),
            worksurface: WorksurfacePlacement::Given,
            radius_from_camera: false,
            plane_fit: PlaneFitParams::default(),
        }
    }
}

/// The target knowledge of the object `source` names (a built-in object or
/// a mesh file), its grasp set cached as `setup` says.
pub fn prepare_target_source(source: &ObjectSource, setup: &FramePlanSetup) -> Result<TargetKnowledge> {
    let object = PlaceableObject::from_source(source)?;
    TargetKnowledge::of_object(&object, setup.cup, &setup.grasp_set, setup.cache_dir.as_deref(), &setup.planner)
}

/// What happened with one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Where the frame came from: its folder, or its depth image in a sequence.
    pub frame: String,
    /// Its capture time, seconds, where the recording has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<f64>,
    /// The camera state the frame was taken from.
    pub view: View,
    /// Pixels without valid depth (NaN, +-inf, <= 0, or 0 and the
    /// no-return sentinels in 16-bit depth).
    pub invalid_depth_pixels: usize,
    /// What reading did to make the frame usable, one sentence each.
    #[serde(default)]
    pub adjustments: Vec<String>,
    /// What the frame holds against the workspace.
    pub diagnostics: FrameDiagnostics,
    /// Signs of a misconfiguration, each with the option that fixes it.
    #[serde(default)]
    pub warnings: Vec<FrameWarning>,
    /// Pixels of the target mask.
    pub target_pixels: usize,
    /// Where the target mask came from: `mask` (recorded) or `hsv` (detected).
    pub mask_source: MaskSource,
    /// Grasps the depth planner found on the masked target.
    pub grasps_found: usize,
    /// Quality of the best of them.
    pub best_grasp_quality: Option<f64>,
    /// Time in the depth planner, milliseconds.
    pub grasp_planner_ms: f64,
    /// Time in `Policy::plan`, milliseconds.
    pub planning_ms: f64,
    /// The policy's decision, stage timings and reasons for this frame.
    pub plan: StepPlan,
}

/// What a frame holds against the workspace: the numbers behind an outcome
/// that would otherwise be silent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameDiagnostics {
    /// Pixels with a depth return.
    pub returns: usize,
    /// Pixels holding a 16-bit no-return sentinel (counted as no return).
    pub sentinel_pixels: usize,
    /// Returns farther from the camera than the map's max range (they carve
    /// free space only).
    pub beyond_range: usize,
    /// Median depth of the returns (along the optical axis), metres, to
    /// the millimetre.
    pub median_depth_m: Option<f64>,
    /// Returns within range inside the worksurface box (the worksurface's
    /// footprint up to the workspace height).
    pub in_worksurface_box: usize,
    /// The camera's distance from the view sphere's centre, metres.
    pub camera_distance_m: f64,
    /// The view sphere's radius, metres.
    pub sphere_radius_m: f64,
    /// Whether the camera's direction from the centre lies within the
    /// allowed views.
    pub camera_within_bounds: bool,
}

/// A sign that a frame or its setup is misconfigured.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameWarning {
    /// Short name: `beyond_range`, `camera_off_sphere`,
    /// `worksurface_box_nearly_empty`, `camera_outside_bounds`,
    /// `depth_mostly_missing`.
    pub code: String,
    /// What was seen, in a sentence.
    pub message: String,
    /// The option or setting that fixes it.
    pub fix: String,
}

/// Returns beyond range, of all returns, from which [`FrameWarning`]
/// `beyond_range` is raised.
pub const BEYOND_RANGE_WARNING: f64 = 0.5;
/// Returns within range in the worksurface box, of all returns within
/// range, below which `worksurface_box_nearly_empty` is raised.
pub const BOX_EMPTY_WARNING: f64 = 0.1;
/// Relative difference of the camera's distance from the sphere's radius
/// beyond which `camera_off_sphere` is raised.
pub const OFF_SPHERE_WARNING: f64 = 0.25;
/// Pixels with a return, of all pixels, below which
/// `depth_mostly_missing` is raised.
pub const MISSING_DEPTH_WARNING: f64 = 0.1;

/// The diagnostics of `observation` (planner world) against `workspace`
/// with the map's `max_range_m` and box height `workspace_height`.
pub fn diagnose(
    observation: &Frame, sentinel_pixels: usize, workspace: &Workspace, max_range_m: f64, workspace_height: f64,
) -> FrameDiagnostics {
    let (w, h) = (observation.depth.width, observation.depth.height);
    let k = &observation.intrinsics;
    let [hx, hy] = workspace.half_size;
    let rotation = observation.world_from_camera.rotation.to_rotation_matrix().into_inner();
    let origin = observation.world_from_camera.translation.vector;
    // Depths in millimetre bins for the median: exact to a millimetre
    // without sorting a value per pixel.
    const BIN_M: f64 = 1e-3;
    let max_range_sq = max_range_m * max_range_m;
    let bin_count = 1 + (2.0 * max_range_m.max(1.0) / BIN_M) as usize;
    let columns: Vec<f64> = (0..w).map(|x| (x as f64 - k.cx) / k.fx).collect();
    #[derive(Default)]
    struct Tally {
        returns: usize,
        beyond_range: usize,
        in_box: usize,
        bins: Vec<usize>,
        overflow: Vec<f64>,
    }
    const BAND_ROWS: usize = 32;
    let band = |(i, rows): (usize, &[f32])| {
        let mut t = Tally { bins: vec![0; bin_count], ..Tally::default() };
        for (j, row) in rows.chunks_exact(w.max(1)).enumerate() {
            let b = ((i * BAND_ROWS + j) as f64 - k.cy) / k.fy;
            for (&d, &a) in row.iter().zip(&columns) {
                if d == crate::sensor::DepthImage::NO_RETURN {
                    continue;
                }
                t.returns += 1;
                let d = f64::from(d);
                match t.bins.get_mut((d / BIN_M) as usize) {
                    Some(n) => *n += 1,
                    None => t.overflow.push(d),
                }
                let p = Vector3::new(a * d, b * d, d);
                if p.norm_squared() > max_range_sq {
                    t.beyond_range += 1;
                    continue;
                }
                let q = rotation * p + origin;
                if q.x.abs() <= hx && q.y.abs() <= hy && q.z >= -0.01 && q.z <= workspace_height {
                    t.in_box += 1;
                }
            }
        }
        t
    };
    let pixels = &observation.depth.depth[..(w * h).min(observation.depth.depth.len())];
    let Tally { returns, beyond_range, in_box, bins, mut overflow } =
        pixels.par_chunks(BAND_ROWS * w.max(1)).enumerate().map(band).reduce(
            || Tally { bins: vec![0; bin_count], ..Tally::default() },
            |mut a, b| {
                a.returns += b.returns;
                a.beyond_range += b.beyond_range;
                a.in_box += b.in_box;
                a.bins.iter_mut().zip(&b.bins).for_each(|(x, y)| *x += y);
                a.overflow.extend(b.overflow);
                a
            },
        );
    let median_depth_m = (returns > 0).then(|| {
        let half = returns / 2;
        let mut seen = 0;
        for (i, n) in bins.iter().enumerate() {
            seen += n;
            if seen > half {
                return (i as f64 + 0.5) * BIN_M;
            }
        }
        overflow.sort_by(f64::total_cmp);
        overflow[half - (seen)]
    });
    let camera = observation.world_from_camera.translation.vector;
    let camera_within_bounds =
        crate::geometry::SphericalAngles::of(&camera).map(|a| workspace.bounds.contains(a)).unwrap_or(false);
    FrameDiagnostics {
        returns,
        sentinel_pixels,
        beyond_range,
        median_depth_m,
        in_worksurface_box: in_box,
        camera_distance_m: camera.norm(),
        sphere_radius_m: workspace.sphere.radius,
        camera_within_bounds,
    }
}

/// The warnings `d` raises for a frame of `pixels` pixels in `workspace`
/// (the map's max range `max_range_m`).
pub fn warnings_of(d: &FrameDiagnostics, pixels: usize, workspace: &Workspace, max_range_m: f64) -> Vec<FrameWarning> {
    let mut out = Vec::new();
    let warn = |code: &str, message: String, fix: String| FrameWarning { code: code.into(), message, fix };
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    if pixels > 0 && (d.returns as f64) < MISSING_DEPTH_WARNING * pixels as f64 {
        out.push(warn(
            "depth_mostly_missing",
            format!("only {} of {pixels} pixels ({:.1} %) have a depth return", d.returns, pct(d.returns, pixels)),
            "check the depth's units (depth_scale in camera.json) and the no-return values (--depth-no-return)".into(),
        ));
    }
    if d.returns > 0 && d.beyond_range as f64 > BEYOND_RANGE_WARNING * d.returns as f64 {
        let median = d.median_depth_m.unwrap_or(0.0);
        out.push(warn(
            "beyond_range",
            format!(
                "{:.0} % of the returns lie beyond the map's {max_range_m:.2} m max range (median depth {median:.2} m), so they mark nothing occupied",
                pct(d.beyond_range, d.returns)
            ),
            format!("--max-range {:.1} (or max_range in --config), or bring the camera closer", (median * 1.5).max(max_range_m)),
        ));
    }
    let within = d.returns - d.beyond_range;
    if within > 0 && (d.in_worksurface_box as f64) < BOX_EMPTY_WARNING * within as f64 {
        out.push(warn(
            "worksurface_box_nearly_empty",
            format!(
                "only {} of the {within} returns within range ({:.1} %) lie in the worksurface box ({:.2} x {:.2} m centred on the world origin)",
                d.in_worksurface_box,
                pct(d.in_worksurface_box, within),
                2.0 * workspace.half_size[0],
                2.0 * workspace.half_size[1]
            ),
            "--worksurface fit (place it from the data), or poses whose world origin is the worksurface centre with z up (--world-frame for a bag, T_world_groundtruth for TUM), or --env with a larger worksurface".into(),
        ));
    }
    let radius = d.sphere_radius_m;
    if (d.camera_distance_m - radius).abs() > OFF_SPHERE_WARNING * radius {
        out.push(warn(
            "camera_off_sphere",
            format!(
                "the camera is {:.2} m from the view sphere's centre (the world origin), whose radius is {radius:.2} m",
                d.camera_distance_m
            ),
            format!(
                "--radius {:.2} if the worksurface centre is right, else --worksurface fit or poses centred on the worksurface",
                d.camera_distance_m
            ),
        ));
    }
    if !d.camera_within_bounds {
        let b = &workspace.bounds;
        out.push(warn(
            "camera_outside_bounds",
            format!(
                "the camera lies outside the allowed views (polar {:.0} to {:.0} deg, azimuth {:.0} to {:.0} deg); AVPLUG moves only within them",
                b.polar_deg[0], b.polar_deg[1], b.azimuth_deg[0], b.azimuth_deg[1]
            ),
            "--polar MIN,MAX and --azimuth MIN,MAX (or --env) for the views the robot reaches".into(),
        ));
    }
    out
}

/// `decision` (planner world) in the frame `frame_from_world` maps to.
pub fn decision_in(frame_from_world: &Isometry3<f64>, decision: &Decision) -> Decision {
    let view =
        |v: &View| View { position: frame_from_world * v.position, focal_point: frame_from_world * v.focal_point };
    match decision {
        Decision::Move { view: v } => Decision::Move { view: view(v) },
        Decision::Grasp { grasp, view: v } => Decision::Grasp {
            grasp: SuctionGrasp {
                contact: frame_from_world * grasp.contact,
                approach: frame_from_world * grasp.approach,
                quality: grasp.quality,
            },
            view: view(v),
        },
        Decision::Fail => Decision::Fail,
    }
}

/// Where the worksurface was placed in a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorksurfaceReport {
    /// `given` (the recording's world frame) or `fit`.
    pub placement: WorksurfacePlacement,
    /// The view sphere's radius used, metres.
    pub sphere_radius_m: f64,
    /// The fit, with `fit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<WorksurfaceFit>,
}

/// The plan over a whole capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramesPlan {
    /// Which implementation ran each component.
    pub backends: BackendNames,
    /// The kind of recording: `frames` (a folder of frame folders), `tum` or `rosbag`.
    pub recording: String,
    /// The map's max range, metres: farther returns carve free space only.
    pub max_range_m: f64,
    /// For a TUM sequence: what association kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub association: Option<TumAssociation>,
    /// For a ROS 2 bag: the topics and world frame read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topics: Option<BagTopics>,
    /// Where the worksurface lies in the recording.
    pub worksurface: WorksurfaceReport,
    /// One record per frame, in capture order.
    pub records: Vec<FrameRecord>,
    /// The decision for the last frame: what to do next (planner world).
    pub decision: Decision,
    /// With a fitted worksurface: the decision in the recording's frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_in_recording_frame: Option<Decision>,
}

/// The frame folders of `dir` in capture order (sorted by name); files and
/// hidden entries are skipped. A frame folder itself (`camera.json` and no
/// subfolders, as `avplug render` writes one) is a recording of one frame.
/// Errors if `dir` is missing or holds neither.
pub fn list_frames(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut frames = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let hidden = entry.file_name().to_string_lossy().starts_with('.');
        if path.is_dir() && !hidden {
            frames.push(path);
        }
    }
    if frames.is_empty() && dir.join("camera.json").exists() {
        return Ok(vec![dir.to_path_buf()]);
    }
    if frames.is_empty() {
        return Err(Error::bad_file(
            dir,
            "holds no frame folders (one folder per frame, e.g. 000/ with camera.json, depth, mask.png)",
        ));
    }
    frames.sort();
    Ok(frames)
}

/// The camera state of a camera at `position` looking along `axis`: the
/// focal point is where the axis meets the worksurface plane; a camera
/// whose axis does not descend to it is taken to look at the worksurface
/// centre.
pub fn view_of_camera(position: Point3<f64>, axis: Vector3<f64>) -> Result<View> {
    match View::looking_along(position, axis) {
        Ok(v) => Ok(v),
        Err(_) => {
            crate::error::ensure_finite("camera position", position.coords.as_slice())?;
            Ok(View { position, focal_point: Point3::origin() })
        }
    }
}

/// The depth planner's grasps on `observation`'s target, best first.
pub fn depth_grasps(observation: &Frame, setup: &FramePlanSetup) -> Result<Vec<SuctionGrasp>> {
    let found = plan_depth_grasps(
        &observation.depth,
        &observation.target_mask,
        &observation.intrinsics,
        &observation.world_from_camera,
        &setup.cup,
        &setup.depth_planner,
    )?;
    Ok(found.into_iter().map(|g| g.grasp).collect())
}

/// A capture to plan on, read one frame at a time.
#[derive(Debug, Clone)]
pub enum Recording {
    /// Frame folders in capture order, and how their depth is read.
    Folders(Vec<PathBuf>, ReadOptions),
    /// A TUM RGB-D sequence.
    Tum(TumSequence),
    /// A ROS 2 bag (the `rosbag` feature).
    #[cfg(feature = "rosbag")]
    Bag(RosBag),
}

/// How a recording is opened besides its own files.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingOptions {
    /// Intrinsics for recordings that do not carry them (TUM sequences).
    pub intrinsics: Option<PinholeParams>,
    /// Which frames to use.
    pub selection: FrameSelection,
    /// Topics and the world frame of ROS 2 bags (`None`: found automatically, `world`).
    pub depth_topic: Option<String>,
    /// The camera info topic of a bag.
    pub info_topic: Option<String>,
    /// The colour topic of a bag.
    pub color_topic: Option<String>,
    /// The tf frame of the planner's world in a bag.
    pub world_frame: Option<String>,
    /// A TUM sequence's camera trajectory instead of its `groundtruth.txt`.
    pub trajectory: Option<PathBuf>,
    /// How depth is read (the 16-bit no-return values).
    pub read: ReadOptions,
}

impl Recording {
    /// The recording at `path`: a ROS 2 bag (an `.mcap` or `.db3` file, or
    /// a rosbag2 folder), a TUM sequence (a folder with `depth.txt`), or
    /// a folder of frame folders.
    pub fn open(path: &Path, options: &RecordingOptions) -> Result<Self> {
        #[cfg(not(feature = "rosbag"))]
        if is_ros_bag(path) {
            return Err(Error::bad_file(
                path,
                "is a ROS 2 bag, and this avplug was built without the `rosbag` feature",
            ));
        }
        #[cfg(feature = "rosbag")]
        if is_ros_bag(path) {
            let bag = BagOptions {
                depth_topic: options.depth_topic.clone(),
                info_topic: options.info_topic.clone(),
                color_topic: options.color_topic.clone(),
                world_frame: options.world_frame.clone(),
                selection: options.selection,
                read: options.read.clone(),
            };
            return Ok(Recording::Bag(open_bag(path, &bag)?));
        }
        if !path.is_dir() {
            return Err(Error::bad_file(path, "does not exist or is not a folder"));
        }
        if is_tum_sequence(path) {
            let tum = TumOptions {
                intrinsics: options.intrinsics,
                selection: options.selection,
                trajectory: options.trajectory.clone(),
                read: options.read.clone(),
            };
            return Ok(Recording::Tum(open_tum(path, &tum)?));
        }
        let frames = list_frames(path)?;
        let frames = options.selection.select(frames).map_err(|e| Error::bad_file(path, e.to_string()))?;
        Ok(Recording::Folders(frames, options.read.clone()))
    }

    /// The kind's name in reports.
    pub fn kind(&self) -> &'static str {
        match self {
            Recording::Folders(..) => "frames",
            Recording::Tum(_) => "tum",
            #[cfg(feature = "rosbag")]
            Recording::Bag(_) => "rosbag",
        }
    }

    /// Frames in the recording.
    pub fn len(&self) -> usize {
        match self {
            Recording::Folders(f, _) => f.len(),
            Recording::Tum(t) => t.frames.len(),
            #[cfg(feature = "rosbag")]
            Recording::Bag(b) => b.frames.len(),
        }
    }

    /// Whether it holds no frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Reads frame `k` (capture order).
    pub fn read(&self, k: usize) -> Result<RecordedFrame> {
        match self {
            Recording::Folders(f, read) => read_recorded_frame_with(&f[k], read),
            Recording::Tum(t) => t.read(&t.frames[k]),
            #[cfg(feature = "rosbag")]
            Recording::Bag(b) => b.read(&b.frames[k]),
        }
    }
}

/// The map's max range for `workspace` under `setup`: the configured one, or
/// the view sphere's diameter.
pub fn max_range(setup: &FramePlanSetup, workspace: &Workspace) -> f64 {
    setup.planner.max_range.unwrap_or(2.0 * workspace.sphere.radius)
}

/// Plans on the frames in `frames` (folders, capture order) with a fresh
/// AVPLUG policy for `target` in `workspace`. Errors name the frame folder
/// or file at fault.
pub fn plan_frames(
    frames: &[PathBuf], target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup,
) -> Result<FramesPlan> {
    plan_recording(&Recording::Folders(frames.to_vec(), ReadOptions::default()), target, workspace, setup, None)
}

/// An AVPLUG policy that takes frames one at a time, as a robot's camera
/// gives them, keeping its map between calls: what [`plan_recording`] runs
/// over a recording, and what a robot loop runs in-process.
///
/// With [`WorksurfacePlacement::Fit`] the worksurface is fitted to the
/// first frame and every frame's pose is taken into its frame; the policy
/// starts then, on the fitted sphere.
pub struct FramePlanner {
    policy: Option<Avplug>,
    /// The policy's inputs until the first frame starts it (a fitted worksurface).
    pending: Option<(TargetPrior, crate::backends::Backends)>,
    setup: FramePlanSetup,
    workspace: Workspace,
    names: BackendNames,
    morphology: std::sync::Arc<dyn crate::geometry::ContourTracer>,
    max_range_m: f64,
    frames: usize,
    inspect: bool,
    /// `T_world_recording`: the planner's world from the recording's frame.
    world_from_recording: Isometry3<f64>,
    fit: Option<WorksurfaceFit>,
}

impl FramePlanner {
    /// A fresh planner for `target` in `workspace`.
    pub fn new(target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup) -> Result<Self> {
        let backends = setup.backends.backends()?;
        // Recorded frames need no rendering: no ray caster runs.
        let names = BackendNames { ray_caster: None, ..backends.names(setup.planner.location_sums) };
        let morphology = backends.contours.clone();
        let max_range_m = max_range(setup, &workspace);
        PlannerConfig { max_range: Some(max_range_m), ..setup.planner.clone() }.validate()?;
        let mut planner = FramePlanner {
            policy: None,
            pending: Some((target.prior.clone(), backends)),
            setup: setup.clone(),
            workspace,
            names,
            morphology,
            max_range_m,
            frames: 0,
            inspect: false,
            world_from_recording: Isometry3::identity(),
            fit: None,
        };
        if setup.worksurface == WorksurfacePlacement::Given {
            planner.start_policy()?;
        }
        Ok(planner)
    }

    fn start_policy(&mut self) -> Result<()> {
        if let Some((prior, backends)) = self.pending.take() {
            let planner = PlannerConfig { max_range: Some(self.max_range_m), ..self.setup.planner.clone() };
            let mut policy =
                Avplug::new(planner, self.workspace, prior, backends, Scoring::ExpectedQuality, self.setup.seed)?;
            policy.set_inspection(self.inspect);
            self.policy = Some(policy);
        }
        Ok(())
    }

    /// Fits the worksurface to the first frame (recording frame) and takes
    /// the sphere's radius from the camera when the setup says so.
    fn place_worksurface(&mut self, first: &Frame) -> Result<()> {
        let fit = fit_worksurface(first, &self.setup.plane_fit, self.setup.seed)?;
        self.world_from_recording = fit.recording_from_world().inverse();
        if self.setup.radius_from_camera {
            let [hx, hy] = self.workspace.half_size;
            // The sphere must clear the worksurface's corners.
            if fit.camera_distance_m > (hx * hx + hy * hy).sqrt() {
                self.workspace.sphere = crate::geometry::ViewSphere::new(fit.camera_distance_m)?;
                self.max_range_m = max_range(&self.setup, &self.workspace);
            }
        }
        self.fit = Some(fit);
        Ok(())
    }

    /// Which implementation runs each component.
    pub fn backends(&self) -> &BackendNames {
        &self.names
    }

    /// The map's max range, metres.
    pub fn max_range_m(&self) -> f64 {
        self.max_range_m
    }

    /// Frames taken in so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The workspace planned in (a fitted worksurface's sphere once placed).
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// Where the worksurface lies in the recording.
    pub fn worksurface(&self) -> WorksurfaceReport {
        WorksurfaceReport {
            placement: self.setup.worksurface,
            sphere_radius_m: self.workspace.sphere.radius,
            fit: self.fit.clone(),
        }
    }

    /// `T_recording_world` when the worksurface was fitted.
    pub fn recording_from_world(&self) -> Option<Isometry3<f64>> {
        self.fit.as_ref().map(WorksurfaceFit::recording_from_world)
    }

    /// The policy (its map, its inspection), once started.
    pub fn policy(&self) -> Option<&Avplug> {
        self.policy.as_ref()
    }

    /// Turns the policy's inspection on or off ([`Policy::set_inspection`]).
    pub fn set_inspection(&mut self, on: bool) {
        self.inspect = on;
        if let Some(policy) = self.policy.as_mut() {
            policy.set_inspection(on);
        }
    }

    /// Takes in `recorded`: settles its target mask (recorded, else the
    /// detector's), plans the depth planner's grasps on it and lets the
    /// policy decide; hands the call to `sink` when there is one. Errors
    /// name the frame's source.
    pub fn observe(&mut self, recorded: RecordedFrame, sink: Option<&mut dyn StepSink>) -> Result<FrameRecord> {
        let in_frame = |source: &str, e: Error| match e {
            e @ (Error::BadFile { .. } | Error::Io { .. }) => e,
            other => Error::bad_file(source, other.to_string()),
        };
        let (source, stamp, invalid_depth_pixels, sentinel_pixels) =
            (recorded.source.clone(), recorded.stamp, recorded.invalid_depth_pixels, recorded.sentinel_depth_pixels);
        let adjustments = recorded.adjustments.clone();
        let color = recorded.color.clone();
        let (mut observation, mask_source) = recorded.into_frame(&self.setup.detector, self.morphology.as_ref())?;
        if self.pending.is_some() {
            if self.setup.worksurface == WorksurfacePlacement::Fit {
                self.place_worksurface(&observation).map_err(|e| in_frame(&source, e))?;
            }
            self.start_policy()?;
        }
        observation.world_from_camera = self.world_from_recording * observation.world_from_camera;
        let diagnostics = diagnose(
            &observation,
            sentinel_pixels,
            &self.workspace,
            self.max_range_m,
            self.setup.planner.workspace_height,
        );
        let pixels = observation.depth.width * observation.depth.height;
        let warnings = warnings_of(&diagnostics, pixels, &self.workspace, self.max_range_m);
        let position = Point3::from(observation.world_from_camera.translation.vector);
        let axis = observation.world_from_camera.rotation * Vector3::z();
        let view = view_of_camera(position, axis).map_err(|e| in_frame(&source, e))?;
        let t = Instant::now();
        let grasps = depth_grasps(&observation, &self.setup).map_err(|e| in_frame(&source, e))?;
        let grasp_planner_ms = t.elapsed().as_secs_f64() * 1e3;
        let policy = self.policy.as_mut().ok_or_else(|| Error::invalid("frame planner", "the policy did not start"))?;
        let t = Instant::now();
        let plan = policy.plan(&view, &observation, &grasps, true).map_err(|e| in_frame(&source, e))?;
        let planning_ms = t.elapsed().as_secs_f64() * 1e3;
        let k = self.frames;
        self.frames += 1;
        if let Some(sink) = sink {
            sink.record(&PlanningCall {
                call: k,
                step: k,
                view: &view,
                observation: &observation,
                color: color.as_ref(),
                grasps: &grasps,
                decision: &plan.decision,
                reasons: &plan.reasons,
                planning_ms,
                policy,
            })?;
        }
        Ok(FrameRecord {
            frame: source,
            stamp,
            view,
            invalid_depth_pixels,
            adjustments,
            diagnostics,
            warnings,
            target_pixels: observation.target_mask.iter().filter(|&&m| m).count(),
            mask_source,
            grasps_found: grasps.len(),
            best_grasp_quality: grasps.iter().map(|g| g.quality).reduce(f64::max),
            grasp_planner_ms,
            planning_ms,
            plan,
        })
    }

    /// The grasp the last decision proposed failed when attempted: it is
    /// not proposed again.
    pub fn grasp_failed(&mut self, grasp: &SuctionGrasp) {
        if let Some(policy) = self.policy.as_mut() {
            policy.grasp_failed(grasp);
        }
    }

    /// Writes the map as an OctoMap `.bt` file.
    pub fn export_map(&self, path: &Path) -> Result<()> {
        match self.policy.as_ref().and_then(|p| p.map()) {
            Some(map) => map.write_bt_file(path),
            None => Err(Error::invalid("map export", "the policy keeps no map yet (no frame observed)")),
        }
    }
}

/// Plans on every frame of `recording` in order with a fresh AVPLUG policy
/// for `target` in `workspace` ([`FramePlanner`]), handing each planning
/// call to `sink` (with the policy's inspection on) when there is one.
/// Errors name the frame or file at fault.
pub fn plan_recording(
    recording: &Recording, target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup,
    mut sink: Option<&mut dyn StepSink>,
) -> Result<FramesPlan> {
    if recording.is_empty() {
        return Err(Error::invalid("frames", "no frames to plan on"));
    }
    let mut planner = FramePlanner::new(target, workspace, setup)?;
    planner.set_inspection(sink.is_some());
    let mut records = Vec::with_capacity(recording.len());
    for k in 0..recording.len() {
        records.push(planner.observe(recording.read(k)?, sink.as_deref_mut().map(|s| s as &mut dyn StepSink))?);
    }
    let decision = records.last().map(|r| r.plan.decision).unwrap_or(Decision::Fail);
    let decision_in_recording_frame = planner.recording_from_world().map(|t| decision_in(&t, &decision));
    let association = match recording {
        Recording::Tum(t) => Some(t.association),
        _ => None,
    };
    let topics: Option<BagTopics> = match recording {
        #[cfg(feature = "rosbag")]
        Recording::Bag(b) => Some(b.topics.clone()),
        _ => None,
    };
    Ok(FramesPlan {
        backends: planner.backends().clone(),
        recording: recording.kind().to_string(),
        max_range_m: planner.max_range_m(),
        association,
        topics,
        worksurface: planner.worksurface(),
        records,
        decision,
        decision_in_recording_frame,
    })
}

/// Plans on the recording at `path` ([`Recording::open`], [`plan_recording`]).
pub fn plan_from_recording(
    path: &Path, options: &RecordingOptions, target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup,
    sink: Option<&mut dyn StepSink>,
) -> Result<FramesPlan> {
    plan_recording(&Recording::open(path, options)?, target, workspace, setup, sink)
}

/// Plans on every frame folder in `dir` ([`list_frames`], [`plan_frames`]).
pub fn plan_from_frames_dir(
    dir: &Path, target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup,
) -> Result<FramesPlan> {
    let frames = list_frames(dir)?;
    plan_frames(&frames, target, workspace, setup)
}

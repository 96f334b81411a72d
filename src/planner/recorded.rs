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

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::backends::{BackendChoice, BackendNames};
use crate::geometry::View;
use crate::grasp::{
    default_cache_dir, plan_depth_grasps, DepthPlannerParams, GraspSetParams, SuctionCup, SuctionGrasp,
};
use crate::planner::{Avplug, Decision, PlannerConfig, Policy, Scoring, StepPlan, TargetKnowledge, Workspace};
use crate::planner::{PlanningCall, StepSink};
use crate::scene::file::ObjectSource;
use crate::scene::PlaceableObject;
use crate::sensor::color::HsvDetector;
use crate::sensor::frames::{read_recorded_frame, FrameSelection, MaskSource, RecordedFrame};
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
    /// Pixels without valid depth (NaN, +-inf, <= 0, or 0 in a depth PNG).
    pub invalid_depth_pixels: usize,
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
    /// One record per frame, in capture order.
    pub records: Vec<FrameRecord>,
    /// The decision for the last frame: what to do next.
    pub decision: Decision,
}

/// The frame folders of `dir` in capture order (sorted by name); files and
/// hidden entries are skipped. Errors if `dir` is missing or holds no folder.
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
        return Err(Error::bad_file(dir, "is a single frame; pass the folder that holds the frame folders"));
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
    /// Frame folders in capture order.
    Folders(Vec<PathBuf>),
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
            };
            return Ok(Recording::Bag(open_bag(path, &bag)?));
        }
        if !path.is_dir() {
            return Err(Error::bad_file(path, "does not exist or is not a folder"));
        }
        if is_tum_sequence(path) {
            let tum = TumOptions { intrinsics: options.intrinsics, selection: options.selection };
            return Ok(Recording::Tum(open_tum(path, &tum)?));
        }
        let frames = list_frames(path)?;
        Ok(Recording::Folders(options.selection.select(frames).map_err(|e| Error::bad_file(path, e.to_string()))?))
    }

    /// The kind's name in reports.
    pub fn kind(&self) -> &'static str {
        match self {
            Recording::Folders(_) => "frames",
            Recording::Tum(_) => "tum",
            #[cfg(feature = "rosbag")]
            Recording::Bag(_) => "rosbag",
        }
    }

    /// Frames in the recording.
    pub fn len(&self) -> usize {
        match self {
            Recording::Folders(f) => f.len(),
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
            Recording::Folders(f) => read_recorded_frame(&f[k]),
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
    plan_recording(&Recording::Folders(frames.to_vec()), target, workspace, setup, None)
}

/// An AVPLUG policy that takes frames one at a time, as a robot's camera
/// gives them, keeping its map between calls: what [`plan_recording`] runs
/// over a recording, and what a robot loop runs in-process.
pub struct FramePlanner {
    policy: Avplug,
    setup: FramePlanSetup,
    names: BackendNames,
    morphology: std::sync::Arc<dyn crate::geometry::ContourTracer>,
    max_range_m: f64,
    frames: usize,
}

impl FramePlanner {
    /// A fresh planner for `target` in `workspace`.
    pub fn new(target: &TargetKnowledge, workspace: Workspace, setup: &FramePlanSetup) -> Result<Self> {
        let backends = setup.backends.backends()?;
        // Recorded frames need no rendering: no ray caster runs.
        let names = BackendNames { ray_caster: None, ..backends.names(setup.planner.location_sums) };
        let morphology = backends.contours.clone();
        let max_range_m = max_range(setup, &workspace);
        let planner = PlannerConfig { max_range: Some(max_range_m), ..setup.planner.clone() };
        planner.validate()?;
        let policy =
            Avplug::new(planner, workspace, target.prior.clone(), backends, Scoring::ExpectedQuality, setup.seed)?;
        Ok(FramePlanner { policy, setup: setup.clone(), names, morphology, max_range_m, frames: 0 })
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

    /// The policy (its map, its inspection).
    pub fn policy(&self) -> &Avplug {
        &self.policy
    }

    /// Turns the policy's inspection on or off ([`Policy::set_inspection`]).
    pub fn set_inspection(&mut self, on: bool) {
        self.policy.set_inspection(on);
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
        let (source, stamp, invalid_depth_pixels) =
            (recorded.source.clone(), recorded.stamp, recorded.invalid_depth_pixels);
        let color = recorded.color.clone();
        let (observation, mask_source) = recorded.into_frame(&self.setup.detector, self.morphology.as_ref())?;
        let position = Point3::from(observation.world_from_camera.translation.vector);
        let axis = observation.world_from_camera.rotation * Vector3::z();
        let view = view_of_camera(position, axis).map_err(|e| in_frame(&source, e))?;
        let t = Instant::now();
        let grasps = depth_grasps(&observation, &self.setup).map_err(|e| in_frame(&source, e))?;
        let grasp_planner_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let plan = self.policy.plan(&view, &observation, &grasps, true).map_err(|e| in_frame(&source, e))?;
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
                policy: &self.policy,
            })?;
        }
        Ok(FrameRecord {
            frame: source,
            stamp,
            view,
            invalid_depth_pixels,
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
        self.policy.grasp_failed(grasp);
    }

    /// Writes the map as an OctoMap `.bt` file.
    pub fn export_map(&self, path: &Path) -> Result<()> {
        match self.policy.map() {
            Some(map) => map.write_bt_file(path),
            None => Err(Error::invalid("map export", "the policy keeps no map")),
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
        records,
        decision,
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

//! The rerun sink (cargo feature `rerun`): every planning call becomes one
//! step of the `planning_call` timeline (with the camera moves on `step`),
//! written to an `.rrd` file or streamed to a viewer.
//!
//! Entities (world frame, z up, metres):
//! - `world/camera`: the camera's pose and pinhole (OpenCV axes); its images
//!   `world/camera/depth`, `world/camera/color`, `world/camera/target_mask`;
//! - `world/camera_path`: the camera positions so far;
//! - `world/points`: the observation's point cloud, the target's points red;
//! - `world/map/occupied`: the occupied leaves of the policy's map;
//! - `world/slice`: the worksurface slice (occupied black, free green, unknown grey);
//! - `world/location`: the hidden target's location distribution;
//! - `world/candidate_locations`, `world/candidate_views` (coloured by score),
//!   `world/chosen_view` (an arrow along the chosen view's axis);
//! - `world/grasps` (approach arrows coloured by quality), `world/chosen_grasp`;
//! - `decision` (a text log line per call) and `planning_ms` (a scalar).
//!
//! An entity a call has nothing for (no location distribution off the hidden
//! branch, say) is cleared at that step, so the viewer never shows an old one.

use std::path::{Path, PathBuf};

use ::rerun as rr;
use nalgebra::{Point3, UnitQuaternion};

use super::RerunTarget;
use crate::grasp::quality_map::quality_colour;
use crate::map::{Aabb, Occupancy};
use crate::planner::Decision;
use crate::planner::{PlanningCall, StepSink};
use crate::{Error, Result};

/// At most this many points of an observation are logged (the depth image
/// itself is logged whole); a 640 x 480 frame is thinned to every second pixel.
const MAX_CLOUD_POINTS: usize = 100_000;
/// Length of the grasp approach arrows, metres.
const GRASP_ARROW_M: f32 = 0.05;

/// A rerun recording of planning calls.
pub struct RerunRecording {
    stream: rr::RecordingStream,
    target: String,
    map_bounds: Aabb,
    camera_path: Vec<[f32; 3]>,
    finished: bool,
}

impl RerunRecording {
    /// Opens `target` for the application `application` (the recording's
    /// name in the viewer); occupied voxels are read inside `map_bounds`.
    pub fn open(target: &RerunTarget, application: &'static str, map_bounds: Aabb) -> Result<Self> {
        let builder = rr::RecordingStreamBuilder::new(application);
        let (stream, name) = match target {
            RerunTarget::File(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
                }
                (builder.save(path), path.display().to_string())
            }
            RerunTarget::Spawn => (builder.spawn(), "viewer".to_string()),
        };
        let stream = stream.map_err(|e| Error::Viewer { target: name.clone(), message: e.to_string() })?;
        let mut recording =
            RerunRecording { stream, target: name, map_bounds, camera_path: Vec::new(), finished: false };
        recording.log_static_scene()?;
        Ok(recording)
    }

    fn fail(&self, e: impl std::fmt::Display) -> Error {
        Error::Viewer { target: self.target.clone(), message: e.to_string() }
    }

    fn log(&self, path: &str, what: &impl rr::AsComponents) -> Result<()> {
        self.stream.log(path, what).map_err(|e| self.fail(format!("logging {path}: {e}")))
    }

    fn clear(&self, path: &str) -> Result<()> {
        self.log(path, &rr::Clear::flat())
    }

    fn log_static_scene(&mut self) -> Result<()> {
        self.stream
            .log_static("world", &rr::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(|e| self.fail(format!("logging world: {e}")))?;
        let (lo, hi) = (self.map_bounds.min, self.map_bounds.max);
        let center = [(lo.x + hi.x) as f32 / 2.0, (lo.y + hi.y) as f32 / 2.0, (lo.z + hi.z) as f32 / 2.0];
        let half = [(hi.x - lo.x) as f32 / 2.0, (hi.y - lo.y) as f32 / 2.0, (hi.z - lo.z) as f32 / 2.0];
        self.stream
            .log_static(
                "world/map_bounds",
                &rr::Boxes3D::from_centers_and_half_sizes([center], [half])
                    .with_colors([rr::Color::from_rgb(120, 120, 160)]),
            )
            .map_err(|e| self.fail(format!("logging world/map_bounds: {e}")))
    }

    fn log_camera(&mut self, call: &PlanningCall) -> Result<()> {
        let frame = call.observation;
        let pose = &frame.world_from_camera;
        let t = pose.translation.vector;
        let q: &UnitQuaternion<f64> = &pose.rotation;
        self.log(
            "world/camera",
            &rr::Transform3D::from_translation_rotation(
                [t.x as f32, t.y as f32, t.z as f32],
                rr::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
            ),
        )?;
        let k = &frame.intrinsics;
        self.log(
            "world/camera",
            &rr::Pinhole::new([[k.fx as f32, 0.0, 0.0], [0.0, k.fy as f32, 0.0], [k.cx as f32, k.cy as f32, 1.0]])
                .with_resolution([k.width as f32, k.height as f32])
                .with_camera_xyz(rr::components::ViewCoordinates::RDF)
                .with_image_plane_distance(0.1),
        )?;
        let (w, h) = (frame.depth.width as u32, frame.depth.height as u32);
        let bytes: Vec<u8> = frame.depth.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
        self.log(
            "world/camera/depth",
            &rr::DepthImage::from_data_type_and_bytes(bytes, [w, h], rr::ChannelDatatype::F32).with_meter(1.0),
        )?;
        let mask: Vec<u8> = frame.target_mask.iter().map(|&m| u8::from(m)).collect();
        self.log(
            "world/camera/target_mask",
            &rr::SegmentationImage::new(
                mask,
                rr::components::ImageFormat::segmentation([w, h], rr::ChannelDatatype::U8),
            )
            .with_opacity(0.5),
        )?;
        match call.color {
            Some(img) => self
                .log("world/camera/color", &rr::Image::from_rgb24(img.as_raw().clone(), [img.width(), img.height()]))?,
            None => self.clear("world/camera/color")?,
        }
        self.camera_path.push([t.x as f32, t.y as f32, t.z as f32]);
        self.log(
            "world/camera_path",
            &rr::LineStrips3D::new([self.camera_path.clone()]).with_colors([rr::Color::from_rgb(90, 160, 255)]),
        )
    }

    fn log_cloud(&self, call: &PlanningCall) -> Result<()> {
        let frame = call.observation;
        let valid = frame.depth.depth.len() - frame.depth.no_return_pixels();
        let stride = ((valid as f64 / MAX_CLOUD_POINTS as f64).sqrt().ceil() as usize).max(1);
        let points = frame.depth.deproject_strided_pixels(&frame.intrinsics, &frame.world_from_camera, stride)?;
        let colors = points.iter().map(|(i, _)| {
            if frame.target_mask[*i] {
                rr::Color::from_rgb(230, 40, 40)
            } else {
                rr::Color::from_rgb(170, 170, 170)
            }
        });
        let colors: Vec<rr::Color> = colors.collect();
        self.log(
            "world/points",
            &rr::Points3D::new(points.iter().map(|(_, p)| point(p))).with_colors(colors).with_radii([0.002]),
        )
    }

    fn log_map(&self, call: &PlanningCall) -> Result<()> {
        let voxels = call.occupied_voxels(&self.map_bounds)?;
        if voxels.is_empty() {
            return self.clear("world/map/occupied");
        }
        let centers = voxels.iter().map(|(c, _)| point(c));
        let halves = voxels.iter().map(|(_, s)| [*s as f32 / 2.0; 3]);
        self.log(
            "world/map/occupied",
            &rr::Boxes3D::from_centers_and_half_sizes(centers, halves)
                .with_colors([rr::Color::from_rgb(200, 120, 60)])
                .with_fill_mode(rr::FillMode::Solid),
        )
    }

    fn log_insight(&self, call: &PlanningCall) -> Result<()> {
        let Some(insight) = call.insight() else {
            for path in [
                "world/slice",
                "world/location",
                "world/candidate_locations",
                "world/candidate_views",
                "world/chosen_view",
            ] {
                self.clear(path)?;
            }
            return Ok(());
        };
        match &insight.slice {
            Some(slice) => {
                let g = &slice.grid;
                let mut centers = Vec::with_capacity(g.width * g.height);
                let mut colors = Vec::with_capacity(g.width * g.height);
                for j in 0..g.height {
                    for i in 0..g.width {
                        let c = g.center(i, j);
                        centers.push([c.x as f32, c.y as f32, 0.0]);
                        colors.push(match slice.labels[j * g.width + i] {
                            Occupancy::Occupied => rr::Color::from_rgb(30, 30, 30),
                            Occupancy::Free => rr::Color::from_rgb(120, 200, 120),
                            Occupancy::Unknown => rr::Color::from_rgb(150, 150, 150),
                        });
                    }
                }
                self.log("world/slice", &tiles(centers, colors, g.cell))?;
            }
            None => self.clear("world/slice")?,
        }
        match &insight.location {
            Some(location) if !location.is_empty() => {
                let g = &location.grid;
                let top = location.probability.iter().copied().fold(0.0, f64::max);
                let (mut centers, mut colors) = (Vec::new(), Vec::new());
                for (k, &p) in location.probability.iter().enumerate() {
                    if p > 0.0 {
                        let c = g.center(k % g.width, k / g.width);
                        centers.push([c.x as f32, c.y as f32, 0.002]);
                        colors.push(score_color(p / top));
                    }
                }
                self.log("world/location", &tiles(centers, colors, g.cell))?;
            }
            _ => self.clear("world/location")?,
        }
        if insight.candidate_locations.is_empty() {
            self.clear("world/candidate_locations")?;
        } else {
            self.log(
                "world/candidate_locations",
                &rr::Points3D::new(insight.candidate_locations.iter().map(point))
                    .with_colors([rr::Color::from_rgb(255, 0, 255)])
                    .with_radii([0.004]),
            )?;
        }
        if insight.candidates.is_empty() {
            self.clear("world/candidate_views")?;
        } else {
            let (lo, hi) = insight
                .candidates
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| (lo.min(c.score), hi.max(c.score)));
            let span = if hi > lo { hi - lo } else { 1.0 };
            self.log(
                "world/candidate_views",
                &rr::Points3D::new(insight.candidates.iter().map(|c| point(&c.view.position)))
                    .with_colors(insight.candidates.iter().map(|c| score_color((c.score - lo) / span)))
                    .with_labels(insight.candidates.iter().map(|c| format!("{:.3}", c.score)))
                    .with_radii([0.008]),
            )?;
        }
        match &insight.chosen {
            Some(c) => self.log(
                "world/chosen_view",
                &rr::Arrows3D::from_vectors([vector(&c.view.position, &c.view.focal_point)])
                    .with_origins([point(&c.view.position)])
                    .with_colors([rr::Color::from_rgb(0, 200, 255)])
                    .with_labels([format!("chosen view, score {:.3}", c.score)]),
            ),
            None => self.clear("world/chosen_view"),
        }
    }

    fn log_grasps(&self, call: &PlanningCall) -> Result<()> {
        if call.grasps.is_empty() {
            self.clear("world/grasps")?;
        } else {
            self.log("world/grasps", &grasp_arrows(call.grasps.iter()))?;
        }
        match call.decision {
            Decision::Grasp { grasp, .. } => self.log(
                "world/chosen_grasp",
                &grasp_arrows(std::iter::once(grasp))
                    .with_colors([rr::Color::from_rgb(0, 200, 255)])
                    .with_labels([format!("chosen grasp, q {:.2}", grasp.quality)]),
            ),
            _ => self.clear("world/chosen_grasp"),
        }
    }
}

fn point(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn vector(from: &Point3<f64>, to: &Point3<f64>) -> [f32; 3] {
    let d = to - from;
    [d.x as f32, d.y as f32, d.z as f32]
}

/// Flat square tiles of edge `cell` at `centers` (slice and location cells).
fn tiles(centers: Vec<[f32; 3]>, colors: Vec<rr::Color>, cell: f64) -> rr::Boxes3D {
    let half = [cell as f32 / 2.0, cell as f32 / 2.0, 0.0005];
    let n = centers.len();
    rr::Boxes3D::from_centers_and_half_sizes(centers, std::iter::repeat_n(half, n))
        .with_colors(colors)
        .with_fill_mode(rr::FillMode::Solid)
}

/// Dark blue (0) to yellow (1): scores and probabilities.
fn score_color(v: f64) -> rr::Color {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    rr::Color::from_rgb((40.0 + 215.0 * v) as u8, (30.0 + 200.0 * v) as u8, (140.0 * (1.0 - v)) as u8)
}

fn grasp_arrows<'a>(grasps: impl Iterator<Item = &'a crate::grasp::SuctionGrasp> + Clone) -> rr::Arrows3D {
    let arrow = |g: &crate::grasp::SuctionGrasp| {
        let a = g.approach.normalize() * f64::from(GRASP_ARROW_M);
        (
            [(g.contact.x - a.x) as f32, (g.contact.y - a.y) as f32, (g.contact.z - a.z) as f32],
            [a.x as f32, a.y as f32, a.z as f32],
        )
    };
    rr::Arrows3D::from_vectors(grasps.clone().map(|g| arrow(g).1))
        .with_origins(grasps.clone().map(|g| arrow(g).0))
        .with_colors(grasps.map(|g| {
            let c = quality_colour(g.quality);
            rr::Color::from_rgb(c[0], c[1], c[2])
        }))
}

fn describe(decision: &Decision) -> String {
    match decision {
        Decision::Grasp { grasp, .. } => format!(
            "grasp at ({:.3}, {:.3}, {:.3}) with quality {:.2}",
            grasp.contact.x, grasp.contact.y, grasp.contact.z, grasp.quality
        ),
        Decision::Move { view } => {
            format!("move to ({:.3}, {:.3}, {:.3})", view.position.x, view.position.y, view.position.z)
        }
        Decision::Fail => "fail".into(),
    }
}

impl StepSink for RerunRecording {
    fn record(&mut self, call: &PlanningCall) -> Result<()> {
        if self.finished {
            return Err(self.fail("the recording is finished"));
        }
        self.stream.set_time_sequence("planning_call", call.call as i64);
        self.stream.set_time_sequence("step", call.step as i64);
        self.log_camera(call)?;
        self.log_cloud(call)?;
        self.log_map(call)?;
        self.log_insight(call)?;
        self.log_grasps(call)?;
        self.log("planning_ms", &rr::Scalars::single(call.planning_ms))?;
        let note = if call.reasons.note.is_empty() { String::new() } else { format!(": {}", call.reasons.note) };
        self.log(
            "decision",
            &rr::TextLog::new(format!(
                "step {} ({}): {}{note}",
                call.step,
                call.reasons.branch,
                describe(call.decision)
            )),
        )
    }

    fn finish(&mut self) -> Result<()> {
        if !self.finished {
            self.finished = true;
            self.stream.flush_blocking().map_err(|e| self.fail(format!("flushing: {e}")))?;
        }
        Ok(())
    }
}

impl Drop for RerunRecording {
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.stream.flush_blocking();
        }
    }
}

/// What a rerun recording holds, read back with rerun's own decoder.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingContents {
    /// The application id of the recording.
    pub application: Option<String>,
    /// Every entity path with data, sorted.
    pub entities: Vec<String>,
    /// The distinct values of the `planning_call` timeline, sorted.
    pub planning_calls: Vec<i64>,
    /// Rows (logged messages) per entity path.
    pub rows: std::collections::BTreeMap<String, usize>,
    /// Text log lines (`decision`), in file order.
    pub decisions: Vec<String>,
}

/// Reads the `.rrd` file at `path` with rerun's decoder.
pub fn read_recording(path: &Path) -> Result<RecordingContents> {
    use rr::external::re_log_encoding::DecoderApp;
    use rr::log::LogMsg;
    let bad = |e: &dyn std::fmt::Display| Error::bad_file(PathBuf::from(path), format!("not a rerun recording: {e}"));
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let decoder = DecoderApp::decode_eager(std::io::BufReader::new(file)).map_err(|e| bad(&e))?;
    let mut contents = RecordingContents::default();
    let mut entities = std::collections::BTreeSet::new();
    let mut calls = std::collections::BTreeSet::new();
    for msg in decoder {
        match msg.map_err(|e| bad(&e))? {
            LogMsg::SetStoreInfo(info) => {
                contents.application.get_or_insert_with(|| info.info.application_id().to_string());
            }
            LogMsg::ArrowMsg(_, arrow) => {
                let chunk = rr::log::Chunk::from_arrow_msg(&arrow).map_err(|e| bad(&e))?;
                let entity = chunk.entity_path().to_string();
                let entity = entity.trim_start_matches('/').to_string();
                for (name, column) in chunk.timelines() {
                    if name.as_str() == "planning_call" {
                        calls.extend(column.times_raw().iter().copied());
                    }
                }
                if entity == "decision" {
                    for text in decision_texts(&chunk) {
                        contents.decisions.push(text);
                    }
                }
                *contents.rows.entry(entity.clone()).or_default() += chunk.num_rows();
                entities.insert(entity);
            }
            _ => {}
        }
    }
    contents.entities = entities.into_iter().collect();
    contents.planning_calls = calls.into_iter().collect();
    Ok(contents)
}

fn decision_texts(chunk: &rr::log::Chunk) -> Vec<String> {
    let descriptor = rr::TextLog::descriptor_text();
    chunk
        .iter_slices::<String>(descriptor.component)
        .flat_map(|texts| texts.into_iter().map(|t| t.to_string()))
        .collect()
}

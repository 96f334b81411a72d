//! ROS 2 bags: a rosbag2 folder (`metadata.yaml` beside its storage files)
//! or a single storage file, messages decoded from CDR with the `cdr` crate
//! into the ROS 2 message layouts of [`msg`].
//!
//! Storage (in `storage`): MCAP (`.mcap`, rosbag2's default since Iron), read
//! with the `mcap` crate, and sqlite3 (`.db3`, the default of Foxy, Galactic
//! and Humble), opened read-only with `rusqlite`. A folder's split files
//! (`name_0.db3`, `name_1.db3`, ...) are read in split order; a folder
//! holding both kinds is read as its metadata.yaml's `storage_identifier`
//! says. rosbag2's compression is undone: the message mode (each payload a
//! zstd frame, recognised by its magic number) and the file mode
//! (`.mcap.zstd`, `.db3.zstd`, decompressed in memory).
//!
//! A frame is one depth image on the depth topic: a `sensor_msgs/msg/Image`
//! (`16UC1` millimetres with 0 and the [`ReadOptions`] sentinels, default
//! 65535, no return, or `32FC1` metres with NaN = no return) or a `sensor_msgs/msg/CompressedImage` of image_transport's
//! `compressedDepth` transport (`16UC1` or `32FC1` as PNG or RVL, in
//! `compressed`); the pinhole intrinsics of the latest
//! `sensor_msgs/msg/CameraInfo` (its `K`; images are taken as rectified);
//! the colour image of the colour topic nearest in stamp (at most 20 ms
//! away, `rgb8`, `bgr8`, `rgba8` or `bgra8`, or a JPEG/PNG of the
//! `compressed` transport; greyscale is refused, as the target detector
//! needs colour; registered to the depth image: the same size, or an exact
//! multiple of it brought to the depth's grid, [`super::resample`]); and the
//! camera pose `T_world_camera` composed along the tf tree from the world
//! frame to the image's `frame_id` at its stamp: `/tf_static` edges hold at
//! all times, `/tf` edges are interpolated between the samples around the
//! stamp (translation linearly, rotation by slerp; no extrapolation, as tf2).
//! The image's `frame_id` is its optical frame (REP 103: x right, y down,
//! z forward), which is OpenCV's.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use image::RgbImage;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::Deserialize;

use super::frames::{DepthReading, FrameSelection, ReadOptions, RecordedFrame};
use super::resample::color_on_grid;
use super::tum::{associate, interpolate_pose, TUM_MAX_DIFFERENCE};
use super::BagTopics;
use super::{DepthImage, Intrinsics};
use crate::{Error, Result};

mod compressed;
mod storage;

use storage::{bag_files, for_each_message, StoredMessage};

/// The ROS 2 messages read from bags, field for field in CDR order.
pub mod msg {
    use serde::{Deserialize, Serialize};

    /// `builtin_interfaces/msg/Time`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Time {
        /// Seconds.
        pub sec: i32,
        /// Nanoseconds.
        pub nanosec: u32,
    }

    impl Time {
        /// The time in seconds.
        pub fn seconds(&self) -> f64 {
            f64::from(self.sec) + 1e-9 * f64::from(self.nanosec)
        }

        /// The time of `seconds` (rounded to the nanosecond).
        pub fn from_seconds(seconds: f64) -> Self {
            let sec = seconds.floor();
            let nanosec = ((seconds - sec) * 1e9).round().min(999_999_999.0);
            Time { sec: sec as i32, nanosec: nanosec as u32 }
        }
    }

    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Header {
        /// Capture time.
        pub stamp: Time,
        /// The frame the data is in.
        pub frame_id: String,
    }

    /// `sensor_msgs/msg/Image`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Image {
        /// Stamp and optical frame.
        pub header: Header,
        /// Rows.
        pub height: u32,
        /// Columns.
        pub width: u32,
        /// Pixel encoding (`16UC1`, `32FC1`, `rgb8`, ...).
        pub encoding: String,
        /// Whether multi-byte values are big-endian.
        pub is_bigendian: u8,
        /// Bytes per row.
        pub step: u32,
        /// `step * height` bytes.
        pub data: Vec<u8>,
    }

    /// `sensor_msgs/msg/RegionOfInterest`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct RegionOfInterest {
        /// Left column.
        pub x_offset: u32,
        /// Top row.
        pub y_offset: u32,
        /// Rows.
        pub height: u32,
        /// Columns.
        pub width: u32,
        /// Whether to rectify the region.
        pub do_rectify: bool,
    }

    /// `sensor_msgs/msg/CameraInfo`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct CameraInfo {
        /// Stamp and optical frame.
        pub header: Header,
        /// Rows.
        pub height: u32,
        /// Columns.
        pub width: u32,
        /// Distortion model name.
        pub distortion_model: String,
        /// Distortion coefficients.
        pub d: Vec<f64>,
        /// Intrinsic matrix, row-major.
        pub k: [f64; 9],
        /// Rectification rotation, row-major.
        pub r: [f64; 9],
        /// Projection matrix, row-major 3x4.
        pub p: [f64; 12],
        /// Horizontal binning.
        pub binning_x: u32,
        /// Vertical binning.
        pub binning_y: u32,
        /// Region of interest.
        pub roi: RegionOfInterest,
    }

    /// `geometry_msgs/msg/Vector3`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Vector3 {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
    }

    /// `geometry_msgs/msg/Quaternion`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }

    /// `geometry_msgs/msg/Transform`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Transform {
        /// Child origin in the parent frame.
        pub translation: Vector3,
        /// Child orientation in the parent frame.
        pub rotation: Quaternion,
    }

    /// `geometry_msgs/msg/TransformStamped`: `T_parent_child`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TransformStamped {
        /// Stamp and parent frame.
        pub header: Header,
        /// The child frame.
        pub child_frame_id: String,
        /// The transform.
        pub transform: Transform,
    }

    /// `tf2_msgs/msg/TFMessage`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TFMessage {
        /// The transforms.
        pub transforms: Vec<TransformStamped>,
    }

    /// `sensor_msgs/msg/CompressedImage`, as image_transport's
    /// `compressed` and `compressedDepth` transports write it.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct CompressedImage {
        /// Stamp and optical frame.
        pub header: Header,
        /// Source encoding and codec (`rgb8; jpeg compressed bgr8`,
        /// `16UC1; compressedDepth png`).
        pub format: String,
        /// The compressed image (after a 12-byte header for compressedDepth).
        pub data: Vec<u8>,
    }

    /// Schema names as bags record them.
    pub const IMAGE: &str = "sensor_msgs/msg/Image";
    /// CompressedImage's schema name.
    pub const COMPRESSED_IMAGE: &str = "sensor_msgs/msg/CompressedImage";
    /// CameraInfo's schema name.
    pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
    /// TFMessage's schema name.
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
}

/// Topics and frames of a bag to read, `None` where they are found
/// automatically.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BagOptions {
    /// The depth image topic.
    pub depth_topic: Option<String>,
    /// The camera info topic.
    pub info_topic: Option<String>,
    /// The colour image topic.
    pub color_topic: Option<String>,
    /// The tf frame the planner's world is (worksurface centre, z up);
    /// default `world`.
    pub world_frame: Option<String>,
    /// Which depth frames to use.
    pub selection: FrameSelection,
    /// How 16-bit depth is read (its no-return values).
    pub read: ReadOptions,
}

/// A bag's frames, indexed (messages kept raw until read).
#[derive(Debug, Clone)]
pub struct RosBag {
    /// The bag (folder or file).
    pub path: PathBuf,
    /// The topics used.
    pub topics: BagTopics,
    /// Depth images on the depth topic.
    pub depth_images: usize,
    /// The selected frames, in stamp order.
    pub frames: Vec<BagFrame>,
    /// How 16-bit depth is read.
    pub read: ReadOptions,
}

/// One selected frame: its depth image, colour image and pose.
#[derive(Debug, Clone)]
pub struct BagFrame {
    /// The depth image's stamp, seconds.
    pub stamp: f64,
    depth: ImageMessage,
    color: Option<ImageMessage>,
    intrinsics: Intrinsics,
    world_from_camera: Isometry3<f64>,
}

/// Decodes a stored CDR message.
fn decode<T: for<'de> Deserialize<'de>>(message: &StoredMessage) -> Result<T> {
    cdr::deserialize::<T>(message.data)
        .map_err(|e| Error::bad_file(message.file, format!("{}: bad CDR message: {e}", message.name())))
}

/// An image message as recorded: raw or compressed by image_transport.
#[derive(Debug, Clone)]
enum ImageMessage {
    Raw(msg::Image),
    Compressed(msg::CompressedImage),
}

impl ImageMessage {
    fn header(&self) -> &msg::Header {
        match self {
            ImageMessage::Raw(m) => &m.header,
            ImageMessage::Compressed(m) => &m.header,
        }
    }

    /// Whether a topic whose first message this is holds depth.
    fn is_depth(&self) -> bool {
        match self {
            ImageMessage::Raw(m) => DEPTH_ENCODINGS.contains(&m.encoding.as_str()),
            ImageMessage::Compressed(m) => compressed::is_compressed_depth(&m.format),
        }
    }

    /// Whether a topic whose first message this is holds colour.
    fn is_color(&self) -> bool {
        match self {
            ImageMessage::Raw(m) => COLOR_ENCODINGS.contains(&m.encoding.as_str()),
            ImageMessage::Compressed(m) => compressed::is_compressed_color(&m.format),
        }
    }

    /// Width and height of a depth image (a compressed one's from its
    /// codec's header).
    fn depth_size(&self) -> std::result::Result<(u32, u32), String> {
        match self {
            ImageMessage::Raw(m) => Ok((m.width, m.height)),
            ImageMessage::Compressed(m) => compressed::depth_size(m),
        }
    }

    /// Depth in metres and its invalid pixels.
    fn depth(&self, no_return: &[u16]) -> std::result::Result<DepthReading, String> {
        match self {
            ImageMessage::Raw(m) => depth_of(m, no_return),
            ImageMessage::Compressed(m) => compressed::depth_of(m, no_return),
        }
    }

    /// The 8-bit RGB colour image.
    fn color(&self) -> std::result::Result<RgbImage, String> {
        match self {
            ImageMessage::Raw(m) => color_of(m),
            ImageMessage::Compressed(m) => compressed::color_of(m),
        }
    }
}

/// A stamp as seconds.
fn stamp(header: &msg::Header) -> f64 {
    header.stamp.seconds()
}

/// One tf edge's samples, `T_parent_child` by time (empty time: static).
#[derive(Debug, Clone, Default)]
struct Edge {
    parent: String,
    fixed: Option<Isometry3<f64>>,
    samples: Vec<(f64, Isometry3<f64>)>,
}

fn isometry_of(t: &msg::Transform) -> Option<Isometry3<f64>> {
    let r = t.rotation;
    let q = Quaternion::new(r.w, r.x, r.y, r.z);
    let values = [t.translation.x, t.translation.y, t.translation.z, r.x, r.y, r.z, r.w];
    if values.iter().any(|v| !v.is_finite()) || q.norm() < 1e-6 {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(t.translation.x, t.translation.y, t.translation.z),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// The tf tree: each child frame's edge to its parent.
#[derive(Debug, Clone, Default)]
struct TfTree {
    edges: HashMap<String, Edge>,
}

impl TfTree {
    fn add(&mut self, file: &Path, t: &msg::TransformStamped, is_static: bool) -> Result<()> {
        let pose = isometry_of(&t.transform).ok_or_else(|| {
            Error::bad_file(
                file,
                format!(
                    "transform {} -> {} has a non-finite value or a zero quaternion",
                    t.header.frame_id, t.child_frame_id
                ),
            )
        })?;
        let edge = self.edges.entry(t.child_frame_id.clone()).or_default();
        if !edge.parent.is_empty() && edge.parent != t.header.frame_id {
            return Err(Error::bad_file(
                file,
                format!(
                    "frame {} has two parents, {} and {} (tf is a tree)",
                    t.child_frame_id, edge.parent, t.header.frame_id
                ),
            ));
        }
        edge.parent = t.header.frame_id.clone();
        if is_static {
            edge.fixed = Some(pose);
        } else {
            edge.samples.push((stamp(&t.header), pose));
        }
        Ok(())
    }

    fn sort(&mut self) {
        for e in self.edges.values_mut() {
            e.samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }

    /// `T_parent_child` of `child`'s edge at `time`.
    fn edge_at(&self, child: &str, time: f64) -> std::result::Result<Isometry3<f64>, String> {
        let edge = &self.edges[child];
        if let Some(fixed) = edge.fixed {
            return Ok(fixed);
        }
        let (first, last) = (edge.samples[0].0, edge.samples[edge.samples.len() - 1].0);
        // tf2 interpolates between any two samples; it does not extrapolate.
        interpolate_pose(&edge.samples, time, f64::INFINITY).ok_or_else(|| {
            format!(
                "transform {} -> {child} at {time:.6} s would be an extrapolation (it is known from {first:.6} to {last:.6} s)",
                edge.parent
            )
        })
    }

    /// The frames from `frame` up to its root, `frame` first.
    fn chain(&self, frame: &str) -> Vec<String> {
        let mut out = vec![frame.to_string()];
        while let Some(edge) = self.edges.get(out.last().unwrap()) {
            if out.contains(&edge.parent) || out.len() > 10_000 {
                break;
            }
            out.push(edge.parent.clone());
        }
        out
    }

    /// `T_root_frame` along `chain` (its frames up to `upto`, exclusive).
    fn up_to(&self, chain: &[String], upto: usize, time: f64) -> std::result::Result<Isometry3<f64>, String> {
        let mut pose = Isometry3::identity();
        for child in &chain[..upto] {
            pose = self.edge_at(child, time)? * pose;
        }
        Ok(pose)
    }

    /// `T_target_source` at `time`, composed through the frames' common ancestor.
    fn lookup(&self, target: &str, source: &str, time: f64) -> std::result::Result<Isometry3<f64>, String> {
        let up_source = self.chain(source);
        let up_target = self.chain(target);
        let Some((i, j)) =
            up_source.iter().enumerate().find_map(|(i, f)| up_target.iter().position(|g| g == f).map(|j| (i, j)))
        else {
            let mut known: Vec<&str> = self.edges.keys().map(String::as_str).collect();
            known.extend(self.edges.values().map(|e| e.parent.as_str()));
            known.sort();
            known.dedup();
            return Err(format!(
                "no transform chain from {target} to {source} in /tf and /tf_static (frames known: {})",
                if known.is_empty() { "none".to_string() } else { known.join(", ") }
            ));
        };
        // T_ancestor_source and T_ancestor_target.
        let ancestor_source = self.up_to(&up_source, i, time)?;
        let ancestor_target = self.up_to(&up_target, j, time)?;
        Ok(ancestor_target.inverse() * ancestor_source)
    }
}

/// What one pass over the bag collects.
#[derive(Default)]
struct BagContents {
    /// Per image topic: its messages (with the file they came from).
    images: BTreeMap<String, Vec<(PathBuf, ImageMessage)>>,
    /// Per camera info topic: its messages.
    infos: BTreeMap<String, Vec<msg::CameraInfo>>,
    tf: TfTree,
}

/// The message types read.
const READ_TYPES: [&str; 4] = [msg::IMAGE, msg::COMPRESSED_IMAGE, msg::CAMERA_INFO, msg::TF_MESSAGE];

fn read_contents(files: &[storage::StorageFile]) -> Result<BagContents> {
    let mut contents = BagContents::default();
    for_each_message(
        files,
        |type_name| READ_TYPES.contains(&type_name),
        |message| {
            let (file, topic) = (message.file, message.topic);
            if message.encoding != "cdr" {
                return Err(Error::bad_file(
                    file,
                    format!("topic {topic}: message encoding {:?} is not ROS 2's cdr", message.encoding),
                ));
            }
            let image = match message.type_name {
                msg::IMAGE => ImageMessage::Raw(decode(message)?),
                msg::COMPRESSED_IMAGE => ImageMessage::Compressed(decode(message)?),
                msg::CAMERA_INFO => {
                    let info: msg::CameraInfo = decode(message)?;
                    contents.infos.entry(topic.to_string()).or_default().push(info);
                    return Ok(());
                }
                msg::TF_MESSAGE if topic == "/tf" || topic == "/tf_static" => {
                    let tf: msg::TFMessage = decode(message)?;
                    for t in &tf.transforms {
                        contents.tf.add(file, t, topic == "/tf_static")?;
                    }
                    return Ok(());
                }
                _ => return Ok(()),
            };
            contents.images.entry(topic.to_string()).or_default().push((file.to_path_buf(), image));
            Ok(())
        },
    )?;
    contents.tf.sort();
    Ok(contents)
}

/// Depth encodings read.
const DEPTH_ENCODINGS: [&str; 2] = ["16UC1", "32FC1"];
/// Colour encodings read.
const COLOR_ENCODINGS: [&str; 4] = ["rgb8", "bgr8", "rgba8", "bgra8"];

/// The one topic of `kind` among `candidates`, or the one `given`.
fn pick_topic(
    path: &Path, kind: &str, flag: &str, given: Option<&String>, candidates: &[&String], all: &[&String],
) -> Result<Option<String>> {
    if let Some(t) = given {
        if !all.contains(&t) {
            let list: Vec<&str> = all.iter().map(|s| s.as_str()).collect();
            return Err(Error::bad_file(
                path,
                format!(
                    "{flag} {t}: no such {kind} topic (topics: {})",
                    if list.is_empty() { "none".into() } else { list.join(", ") }
                ),
            ));
        }
        return Ok(Some(t.clone()));
    }
    match candidates {
        [] => Ok(None),
        [one] => Ok(Some((*one).clone())),
        many => {
            let list: Vec<&str> = many.iter().map(|s| s.as_str()).collect();
            Err(Error::bad_file(
                path,
                format!("has {} {kind} topics ({}): choose one with {flag}", many.len(), list.join(", ")),
            ))
        }
    }
}

/// Opens the bag at `path` and indexes its frames as `options` say.
pub fn open_bag(path: &Path, options: &BagOptions) -> Result<RosBag> {
    let files = bag_files(path)?;
    let contents = read_contents(&files)?;
    let image_topics: Vec<&String> = contents.images.keys().collect();
    let first = |t: &String| &contents.images[t][0].1;
    let depth_candidates: Vec<&String> = image_topics.iter().copied().filter(|t| first(t).is_depth()).collect();
    let color_candidates: Vec<&String> = image_topics.iter().copied().filter(|t| first(t).is_color()).collect();
    let depth_topic = pick_topic(
        path,
        "depth image",
        "--depth-topic",
        options.depth_topic.as_ref(),
        &depth_candidates,
        &image_topics,
    )?
    .ok_or_else(|| {
        Error::bad_file(
            path,
            format!(
                "has no depth image topic (sensor_msgs/msg/Image in {}, or a compressedDepth sensor_msgs/msg/CompressedImage)",
                DEPTH_ENCODINGS.join(" or ")
            ),
        )
    })?;
    let info_topics: Vec<&String> = contents.infos.keys().collect();
    // Several camera infos: the one beside the depth topic (…/camera_info).
    let namespace = depth_topic.rsplit_once('/').map_or("", |(ns, _)| ns).to_string();
    let beside: Vec<&String> =
        info_topics.iter().copied().filter(|t| **t == format!("{namespace}/camera_info")).collect();
    let info_candidates = if info_topics.len() > 1 && beside.len() == 1 { beside } else { info_topics.clone() };
    let info_topic = pick_topic(
        path,
        "camera info",
        "--info-topic",
        options.info_topic.as_ref(),
        &info_candidates,
        &info_topics,
    )?
    .ok_or_else(|| Error::bad_file(path, "has no sensor_msgs/msg/CameraInfo topic: the intrinsics come from it"))?;
    let color_topic = pick_topic(
        path,
        "colour image",
        "--color-topic",
        options.color_topic.as_ref(),
        &color_candidates,
        &image_topics,
    )?;
    let world_frame = options.world_frame.clone().unwrap_or_else(|| "world".to_string());
    let topics = BagTopics { depth: depth_topic, info: info_topic, color: color_topic, world_frame };

    let infos = &contents.infos[&topics.info];
    let mut depth: Vec<(PathBuf, ImageMessage)> = contents.images[&topics.depth].clone();
    depth.sort_by(|a, b| stamp(a.1.header()).total_cmp(&stamp(b.1.header())));
    let depth_images = depth.len();
    let depth = options.selection.select(depth).map_err(|e| Error::bad_file(path, e.to_string()))?;
    let mut colors: Vec<ImageMessage> =
        topics.color.as_ref().map(|t| contents.images[t].iter().map(|(_, m)| m.clone()).collect()).unwrap_or_default();
    colors.sort_by(|a, b| stamp(a.header()).total_cmp(&stamp(b.header())));
    let depth_stamps: Vec<f64> = depth.iter().map(|(_, m)| stamp(m.header())).collect();
    let color_stamps: Vec<f64> = colors.iter().map(|m| stamp(m.header())).collect();
    let mut color_of = vec![None; depth.len()];
    for (i, j) in associate(&depth_stamps, &color_stamps, TUM_MAX_DIFFERENCE) {
        color_of[i] = Some(j);
    }
    let mut frames = Vec::with_capacity(depth.len());
    for (k, (file, image)) in depth.into_iter().enumerate() {
        let t = depth_stamps[k];
        let frame_id = &image.header().frame_id;
        let at = |problem: String| {
            Error::bad_file(&file, format!("topic {} at {t:.6} s ({frame_id}): {problem}", topics.depth))
        };
        // The latest camera info at or before the image, else the first.
        let info = infos.iter().rev().find(|i| stamp(&i.header) <= t).unwrap_or(&infos[0]);
        let (width, height) = image.depth_size().map_err(at)?;
        if (info.width, info.height) != (width, height) {
            return Err(at(format!(
                "image is {width}x{height} but camera info {} says {}x{}",
                topics.info, info.width, info.height
            )));
        }
        let [fx, _, cx, _, fy, cy, ..] = info.k;
        let intrinsics = Intrinsics { width: width as usize, height: height as usize, fx, fy, cx, cy };
        intrinsics.validate().map_err(|e| at(format!("camera info {}: {e}", topics.info)))?;
        let world_from_camera = contents.tf.lookup(&topics.world_frame, frame_id, t).map_err(at)?;
        let color = color_of[k].map(|j| colors[j].clone());
        frames.push(BagFrame { stamp: t, depth: image, color, intrinsics, world_from_camera });
    }
    Ok(RosBag { path: path.to_path_buf(), topics, depth_images, frames, read: options.read.clone() })
}

/// The bytes of a `width`x`height` image of `bytes_per_pixel`, rows `step`
/// apart, checked against the message's data.
fn rows(image: &msg::Image, bytes_per_pixel: usize) -> std::result::Result<Vec<&[u8]>, String> {
    let (w, h, step) = (image.width as usize, image.height as usize, image.step as usize);
    let row = w * bytes_per_pixel;
    if step < row {
        return Err(format!("step {step} is shorter than a {w}-pixel row of {} ({row} bytes)", image.encoding));
    }
    if image.data.len() < step * h.saturating_sub(1) + row {
        return Err(format!(
            "data holds {} bytes but {w}x{h} {} with step {step} needs {}",
            image.data.len(),
            image.encoding,
            step * h
        ));
    }
    Ok((0..h).map(|y| &image.data[y * step..y * step + row]).collect())
}

/// Depth in metres, its invalid pixels and of them the 16-bit `no_return` values.
fn depth_of(image: &msg::Image, no_return: &[u16]) -> std::result::Result<DepthReading, String> {
    let (w, h) = (image.width as usize, image.height as usize);
    let big = image.is_bigendian != 0;
    match image.encoding.as_str() {
        "16UC1" | "mono16" => {
            let units: Vec<u16> = rows(image, 2)?
                .into_iter()
                .flat_map(|r| {
                    r.chunks_exact(2).map(|b| {
                        if big {
                            u16::from_be_bytes([b[0], b[1]])
                        } else {
                            u16::from_le_bytes([b[0], b[1]])
                        }
                    })
                })
                .collect();
            let sentinels = super::sentinel_pixels(&units, no_return);
            let (depth, invalid) =
                DepthImage::from_sensor_units(w, h, &units, 1000.0, no_return).map_err(|e| e.to_string())?;
            Ok(DepthReading { depth, invalid, sentinels })
        }
        "32FC1" => {
            let metres: Vec<f32> = rows(image, 4)?
                .into_iter()
                .flat_map(|r| {
                    r.chunks_exact(4).map(|b| {
                        let b = [b[0], b[1], b[2], b[3]];
                        if big {
                            f32::from_be_bytes(b)
                        } else {
                            f32::from_le_bytes(b)
                        }
                    })
                })
                .collect();
            let (depth, invalid) = DepthImage::from_sensor_metres(w, h, metres).map_err(|e| e.to_string())?;
            Ok(DepthReading { depth, invalid, sentinels: 0 })
        }
        other => Err(format!("depth encoding {other:?} is not 16UC1 (millimetres) or 32FC1 (metres)")),
    }
}

/// An 8-bit RGB image of a colour message.
fn color_of(image: &msg::Image) -> std::result::Result<RgbImage, String> {
    let (channels, order): (usize, [usize; 3]) = match image.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        other => return Err(format!("colour encoding {other:?} is not rgb8, bgr8, rgba8 or bgra8")),
    };
    let data: Vec<u8> = rows(image, channels)?
        .into_iter()
        .flat_map(|r| r.chunks_exact(channels).flat_map(move |p| order.map(|c| p[c])))
        .collect();
    RgbImage::from_raw(image.width, image.height, data).ok_or_else(|| "colour image size".to_string())
}

impl RosBag {
    /// Decodes one of the bag's frames.
    pub fn read(&self, frame: &BagFrame) -> Result<RecordedFrame> {
        let source = format!("{}: {} at {:.6} s", self.path.display(), self.topics.depth, frame.stamp);
        let reading = frame.depth.depth(&self.read.no_return_units).map_err(|e| {
            Error::bad_file(&self.path, format!("topic {} at {:.6} s: {e}", self.topics.depth, frame.stamp))
        })?;
        let depth = reading.depth;
        let mut adjustments = Vec::new();
        let color = match &frame.color {
            None => None,
            Some(c) => {
                let topic = self.topics.color.as_deref().unwrap_or("?");
                let bad = |e: String| {
                    Error::bad_file(&self.path, format!("topic {topic} at {:.6} s: {e}", stamp(c.header())))
                };
                let rgb = c.color().map_err(bad)?;
                let (rgb, resampled) =
                    color_on_grid(&format!("colour {topic}"), &rgb, (depth.width, depth.height)).map_err(bad)?;
                adjustments.extend(resampled);
                Some(rgb)
            }
        };
        Ok(RecordedFrame {
            source,
            stamp: Some(frame.stamp),
            intrinsics: frame.intrinsics,
            world_from_camera: frame.world_from_camera,
            depth,
            invalid_depth_pixels: reading.invalid,
            sentinel_depth_pixels: reading.sentinels,
            mask: None,
            color,
            adjustments,
        })
    }
}

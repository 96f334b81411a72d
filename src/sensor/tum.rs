//! TUM RGB-D sequences: a folder with `rgb.txt`, `depth.txt` and
//! `groundtruth.txt` (the benchmark's own layout; lines `timestamp file` and
//! `timestamp tx ty tz qx qy qz qw`, `#` comments).
//!
//! The benchmark's rules: each depth image is associated with the colour
//! image nearest in time, at most `max_difference` (0.02 s) apart, pairs
//! chosen greedily closest first so that no image is used twice
//! (`associate.py`); the camera pose at the depth image's stamp is
//! interpolated between the two ground-truth samples around it (translation
//! linearly, rotation by quaternion slerp), both of which must lie within
//! `max_difference` of it. Ground truth is the colour camera's optical centre
//! in OpenCV axes, so it is `T_world_camera` directly, or after
//! `T_world_groundtruth` when the motion-capture frame is not the planner's
//! worksurface frame.
//!
//! Depth is 16-bit, 5000 units per metre (0 and the no-return sentinels,
//! default 65535, no return); colour any 8- or 16-bit RGB image `image`
//! reads (PNG, JPEG), at the depth's size or an exact multiple of it. An
//! optional `camera.json` in the folder ([`crate::sensor::camera_file`])
//! gives `fx`, `fy`, `cx`, `cy` (or `K`), `width`, `height`, `depth_scale`
//! and `T_world_groundtruth` (4x4 row-major); every key is optional, and
//! keys the sequence does not use are ignored and reported. A tracker's
//! trajectory in the same format can stand in for `groundtruth.txt`.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::camera_file::CameraFile;
pub use super::camera_file::PinholeParams;
use super::frames::{
    color_on_depth_grid, read_color_image, read_depth_png, FrameSelection, ReadOptions, RecordedFrame,
};
use super::Intrinsics;
use crate::{Error, Result};

/// TUM RGB-D's depth units per metre.
pub const TUM_DEPTH_SCALE: f64 = 5000.0;

/// TUM's association tolerance between streams, seconds.
pub const TUM_MAX_DIFFERENCE: f64 = 0.02;

/// The `camera.json` keys a TUM sequence reads.
const TUM_CAMERA_KEYS: [&str; 8] = ["width", "height", "fx", "fy", "cx", "cy", "K", "depth_scale"];

/// How a sequence is read besides its own files.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TumOptions {
    /// Intrinsics given on the command line (override camera.json's).
    pub intrinsics: Option<PinholeParams>,
    /// Which of the associated frames to use.
    pub selection: FrameSelection,
    /// The camera trajectory (`timestamp tx ty tz qx qy qz qw` lines) to use
    /// instead of the folder's `groundtruth.txt`.
    pub trajectory: Option<PathBuf>,
    /// How depth is read.
    pub read: ReadOptions,
}

/// One associated frame of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct TumFrame {
    /// The depth image's stamp, seconds.
    pub stamp: f64,
    /// The depth image.
    pub depth: PathBuf,
    /// The colour image associated with it.
    pub color: PathBuf,
    /// The colour image's stamp.
    pub color_stamp: f64,
    /// Interpolated camera pose at `stamp`.
    pub world_from_camera: Isometry3<f64>,
}

/// What association and pose interpolation kept and dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TumAssociation {
    /// Depth images listed.
    pub depth_images: usize,
    /// Of them, with no colour image within the tolerance.
    pub without_color: usize,
    /// Of the rest, with no ground truth around their stamp.
    pub without_pose: usize,
    /// Frames with colour and pose (before `--frames`/`--every`).
    pub associated: usize,
}

/// A TUM RGB-D sequence ready to read frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TumSequence {
    /// The sequence folder.
    pub dir: PathBuf,
    /// The selected frames, in time order.
    pub frames: Vec<TumFrame>,
    /// What association kept.
    pub association: TumAssociation,
    /// Focal lengths and principal point.
    pub pinhole: PinholeParams,
    /// Depth units per metre.
    pub depth_scale: f64,
    /// The size camera.json gives, if any.
    pub size: Option<(usize, usize)>,
    /// The trajectory the poses came from.
    pub trajectory: PathBuf,
    /// How depth is read.
    pub read: ReadOptions,
    /// What reading the sequence's files did to make them usable, for every
    /// frame's record (ignored camera.json keys, a re-orthonormalised rotation).
    pub adjustments: Vec<String>,
}

/// Whether `dir` looks like a TUM RGB-D sequence (it has `depth.txt`).
pub fn is_tum_sequence(dir: &Path) -> bool {
    dir.join("depth.txt").is_file()
}

/// The non-comment lines of a TUM list, split on whitespace or commas, each
/// with its line number.
fn list_lines(path: &Path) -> Result<Vec<(usize, Vec<String>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    Ok(text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(i, l)| {
            (
                i + 1,
                l.split(|c: char| c.is_whitespace() || c == ',').filter(|t| !t.is_empty()).map(String::from).collect(),
            )
        })
        .collect())
}

fn number(path: &Path, line: usize, text: &str) -> Result<f64> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(Error::bad_file(path, format!("line {line}: {text:?} is not a finite number"))),
    }
}

/// `timestamp filename` lines, sorted by time.
fn image_list(path: &Path) -> Result<Vec<(f64, String)>> {
    let mut out = Vec::new();
    for (line, fields) in list_lines(path)? {
        let [stamp, file, ..] = &fields[..] else {
            return Err(Error::bad_file(path, format!("line {line}: expected `timestamp filename`")));
        };
        out.push((number(path, line, stamp)?, file.clone()));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// `timestamp tx ty tz qx qy qz qw` lines, sorted by time.
fn groundtruth(path: &Path) -> Result<Vec<(f64, Isometry3<f64>)>> {
    let mut out = Vec::new();
    for (line, fields) in list_lines(path)? {
        if fields.len() != 8 {
            return Err(Error::bad_file(
                path,
                format!("line {line}: expected `timestamp tx ty tz qx qy qz qw`, found {} fields", fields.len()),
            ));
        }
        let v: Vec<f64> = fields.iter().map(|f| number(path, line, f)).collect::<Result<_>>()?;
        let q = Quaternion::new(v[7], v[4], v[5], v[6]);
        if q.norm() < 1e-6 {
            return Err(Error::bad_file(path, format!("line {line}: the quaternion is zero")));
        }
        let pose = Isometry3::from_parts(Translation3::new(v[1], v[2], v[3]), UnitQuaternion::from_quaternion(q));
        out.push((v[0], pose));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// TUM's `associate.py`: pairs `(i, j)` of indices into the sorted stamp
/// lists `first` and `second` at most `max_difference` apart, chosen closest
/// first with each index used once, in `first`'s order.
pub fn associate(first: &[f64], second: &[f64], max_difference: f64) -> Vec<(usize, usize)> {
    let mut candidates = Vec::new();
    for (i, &a) in first.iter().enumerate() {
        let start = second.partition_point(|&b| b <= a - max_difference);
        for (j, &b) in second.iter().enumerate().skip(start) {
            if b >= a + max_difference {
                break;
            }
            candidates.push(((a - b).abs(), i, j));
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let (mut used_first, mut used_second) = (vec![false; first.len()], vec![false; second.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !used_first[i] && !used_second[j] {
            used_first[i] = true;
            used_second[j] = true;
            pairs.push((i, j));
        }
    }
    pairs.sort();
    pairs
}

/// The pose at `stamp` between the samples around it, both within
/// `max_difference` of it: translation linear, rotation slerped.
pub fn interpolate_pose(samples: &[(f64, Isometry3<f64>)], stamp: f64, max_difference: f64) -> Option<Isometry3<f64>> {
    let after = samples.partition_point(|(t, _)| *t < stamp);
    if after < samples.len() && samples[after].0 == stamp {
        return Some(samples[after].1);
    }
    if after == 0 || after == samples.len() {
        return None;
    }
    let (t0, p0) = samples[after - 1];
    let (t1, p1) = samples[after];
    if stamp - t0 > max_difference || t1 - stamp > max_difference {
        return None;
    }
    let s = (stamp - t0) / (t1 - t0);
    let translation: Vector3<f64> = p0.translation.vector.lerp(&p1.translation.vector, s);
    // Rotations half a turn apart have no unique slerp: take the nearer sample's.
    let rotation =
        p0.rotation.try_slerp(&p1.rotation, s, 1e-9).unwrap_or(if s < 0.5 { p0.rotation } else { p1.rotation });
    Some(Isometry3::from_parts(Translation3::from(translation), rotation))
}

/// Opens the sequence in `dir`: associates its lists, interpolates poses and
/// applies `options`' selection. Errors name the file at fault; intrinsics
/// must come from `options` or camera.json.
pub fn open_tum(dir: &Path, options: &TumOptions) -> Result<TumSequence> {
    let cam_path = dir.join("camera.json");
    let camera = if cam_path.exists() { CameraFile::read(&cam_path)? } else { CameraFile::empty(&cam_path) };
    let mut used = TUM_CAMERA_KEYS.to_vec();
    used.push("T_world_groundtruth");
    let mut adjustments: Vec<String> = camera.ignored_keys(&used).into_iter().collect();
    let pinhole = match (options.intrinsics, camera.pinhole()?) {
        (Some(p), _) => p,
        (None, Some(p)) => p,
        (None, None) => {
            return Err(Error::bad_file(
                dir,
                "a TUM sequence needs intrinsics: give --intrinsics FX,FY,CX,CY or fx, fy, cx, cy (or K) in its camera.json",
            ))
        }
    };
    let depth_scale = camera.depth_scale(TUM_DEPTH_SCALE)?;
    let world_from_groundtruth = match camera.transform("T_world_groundtruth")? {
        Some((pose, repair)) => {
            adjustments.extend(repair.map(|r| format!("{}: {r}", cam_path.display())));
            pose
        }
        None => Isometry3::identity(),
    };
    let size = camera.size()?;
    for (list, holds) in [("depth.txt", "depth images"), ("rgb.txt", "colour images (the target detector needs them)")]
    {
        if !dir.join(list).is_file() {
            return Err(Error::bad_file(
                dir,
                format!("has no {list}: a TUM sequence lists its {holds} there (`timestamp filename` per line)"),
            ));
        }
    }
    let depth_list = image_list(&dir.join("depth.txt"))?;
    let rgb_list = image_list(&dir.join("rgb.txt"))?;
    let gt_path = options.trajectory.clone().unwrap_or_else(|| dir.join("groundtruth.txt"));
    if !gt_path.is_file() {
        return Err(Error::bad_file(
            &gt_path,
            if options.trajectory.is_some() {
                "does not exist (--trajectory names the camera trajectory, `timestamp tx ty tz qx qy qz qw` per line)"
                    .to_string()
            } else {
                "does not exist: a TUM sequence's camera poses come from it (`timestamp tx ty tz qx qy qz qw` per line); without motion capture, pass a tracker's trajectory in that format with --trajectory FILE".to_string()
            },
        ));
    }
    let gt = groundtruth(&gt_path)?;
    if gt.is_empty() {
        return Err(Error::bad_file(&gt_path, "holds no poses"));
    }
    let depth_stamps: Vec<f64> = depth_list.iter().map(|d| d.0).collect();
    let rgb_stamps: Vec<f64> = rgb_list.iter().map(|d| d.0).collect();
    let pairs = associate(&depth_stamps, &rgb_stamps, TUM_MAX_DIFFERENCE);
    let mut association = TumAssociation {
        depth_images: depth_list.len(),
        without_color: depth_list.len() - pairs.len(),
        ..Default::default()
    };
    let mut frames = Vec::with_capacity(pairs.len());
    for (i, j) in pairs {
        let (stamp, depth) = &depth_list[i];
        let Some(pose) = interpolate_pose(&gt, *stamp, TUM_MAX_DIFFERENCE) else {
            association.without_pose += 1;
            continue;
        };
        frames.push(TumFrame {
            stamp: *stamp,
            depth: dir.join(depth),
            color: dir.join(&rgb_list[j].1),
            color_stamp: rgb_list[j].0,
            world_from_camera: world_from_groundtruth * pose,
        });
    }
    association.associated = frames.len();
    if frames.is_empty() {
        return Err(Error::bad_file(
            dir,
            format!(
                "no frame has a colour image within {TUM_MAX_DIFFERENCE} s and ground truth around its stamp ({} depth images, {} without colour, {} without pose)",
                association.depth_images, association.without_color, association.without_pose
            ),
        ));
    }
    let frames = options.selection.select(frames).map_err(|e| Error::bad_file(dir, e.to_string()))?;
    Ok(TumSequence {
        dir: dir.to_path_buf(),
        frames,
        association,
        pinhole,
        depth_scale,
        size,
        trajectory: gt_path,
        read: options.read.clone(),
        adjustments,
    })
}

impl TumSequence {
    /// Reads one of the sequence's frames.
    pub fn read(&self, frame: &TumFrame) -> Result<RecordedFrame> {
        let reading = read_depth_png(&frame.depth, self.depth_scale, &self.read.no_return_units)?;
        let (w, h) = (reading.depth.width, reading.depth.height);
        let (color, resampled) = color_on_depth_grid(&frame.color, read_color_image(&frame.color)?, (w, h))?;
        if let Some((cw, ch)) = self.size {
            if (cw, ch) != (w, h) {
                return Err(Error::bad_file(&frame.depth, format!("image is {w}x{h} but camera.json says {cw}x{ch}")));
            }
        }
        let [fx, fy, cx, cy] = self.pinhole;
        let intrinsics = Intrinsics { width: w, height: h, fx, fy, cx, cy };
        intrinsics.validate().map_err(|e| Error::bad_file(&self.dir, e.to_string()))?;
        let mut adjustments = self.adjustments.clone();
        adjustments.extend(resampled);
        Ok(RecordedFrame {
            source: frame.depth.display().to_string(),
            stamp: Some(frame.stamp),
            intrinsics,
            world_from_camera: frame.world_from_camera,
            depth: reading.depth,
            invalid_depth_pixels: reading.invalid,
            sentinel_depth_pixels: reading.sentinels,
            mask: None,
            color: Some(color),
            adjustments,
        })
    }
}

//! ROS 2 bags through `avplug plan`: bags written here with the same `mcap`,
//! `rusqlite` and `cdr` crates the reader uses (MCAP and rosbag2's sqlite3
//! storage, raw and image_transport-compressed images), planned on like the
//! equivalent frame folders, and each way a bag can be wrong.

use std::collections::{BTreeMap, HashMap};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use avplug::backends::Backends;
use avplug::render::color::color_image;
use avplug::scene::SimScene;
use avplug::sensor::frames::{write_frame, write_npy_f32, DepthFormats};
use avplug::sensor::rosbag::{msg, open_bag, BagOptions};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::support::{
    assert_json_close, avplug, avplug_command, fails, frame_outcomes, ok, plan_recording_json, test_scene, view,
};

/// Where a [`BagWriter`] writes.
enum BagSink {
    Mcap {
        writer: Box<mcap::Writer<BufWriter<std::fs::File>>>,
        channels: HashMap<String, u16>,
        sequence: u32,
    },
    /// rosbag2's sqlite3 storage, as Humble's `ros2 bag record` lays it out.
    Sqlite {
        db: rusqlite::Connection,
        topics: HashMap<String, i64>,
    },
}

/// Writes ROS 2 messages into a bag file as `ros2 bag record` does: MCAP,
/// or sqlite3 for a `.db3` path.
struct BagWriter {
    sink: BagSink,
    /// Compress each message with zstd (rosbag2's `compression_mode: message`).
    zstd_messages: bool,
}

/// The QoS profile string Humble records for a default publisher.
const QOS: &str = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";

impl BagWriter {
    fn create(path: &Path) -> Self {
        if path.extension().is_some_and(|e| e == "db3") {
            let db = rusqlite::Connection::open(path).unwrap();
            // rosbag2_storage_sqlite3's schema in Humble.
            db.execute_batch(
                "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
                 serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
                 CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
                 timestamp INTEGER NOT NULL, data BLOB NOT NULL);
                 CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
            )
            .unwrap();
            return BagWriter { sink: BagSink::Sqlite { db, topics: HashMap::new() }, zstd_messages: false };
        }
        let file = std::fs::File::create(path).unwrap();
        let writer = Box::new(mcap::Writer::new(BufWriter::new(file)).unwrap());
        BagWriter { sink: BagSink::Mcap { writer, channels: HashMap::new(), sequence: 0 }, zstd_messages: false }
    }

    fn write<T: Serialize>(&mut self, topic: &str, schema: &str, stamp: f64, message: &T) {
        self.write_cdr(topic, schema, stamp, &cdr_of(message));
    }

    fn write_cdr(&mut self, topic: &str, schema: &str, stamp: f64, data: &[u8]) {
        let data = if self.zstd_messages { zstd::encode_all(data, 3).unwrap() } else { data.to_vec() };
        let time = (stamp * 1e9) as u64;
        match &mut self.sink {
            BagSink::Mcap { writer, channels, sequence } => {
                let id = match channels.get(topic) {
                    Some(id) => *id,
                    None => {
                        let schema_id = writer.add_schema(schema, "ros2msg", b"").unwrap();
                        let id = writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new()).unwrap();
                        channels.insert(topic.to_string(), id);
                        id
                    }
                };
                *sequence += 1;
                let header = mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: *sequence,
                    log_time: time,
                    publish_time: time,
                };
                writer.write_to_known_channel(&header, &data).unwrap();
            }
            BagSink::Sqlite { db, topics } => {
                let next = topics.len() as i64 + 1;
                let id = *topics.entry(topic.to_string()).or_insert_with(|| {
                    db.execute(
                        "INSERT INTO topics (id, name, type, serialization_format, offered_qos_profiles) \
                         VALUES (?1, ?2, ?3, 'cdr', ?4)",
                        rusqlite::params![next, topic, schema, QOS],
                    )
                    .unwrap();
                    next
                });
                db.execute(
                    "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                    rusqlite::params![id, time as i64, data],
                )
                .unwrap();
            }
        }
    }

    fn finish(self) {
        match self.sink {
            BagSink::Mcap { mut writer, .. } => {
                writer.finish().unwrap();
            }
            BagSink::Sqlite { db, .. } => db.close().unwrap(),
        }
    }
}

/// A message serialized as ROS 2 does (CDR, little-endian, with its
/// 4-byte encapsulation header).
fn cdr_of<T: Serialize>(message: &T) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(message, cdr::Infinite).unwrap()
}

/// One recorded message, serialized.
struct Recorded {
    topic: String,
    schema: &'static str,
    stamp: f64,
    data: Vec<u8>,
}

/// Writes `messages` into a bag file (MCAP, or sqlite3 for `.db3`).
fn write_messages(path: &Path, messages: &[Recorded], zstd_messages: bool) {
    let mut w = BagWriter::create(path);
    w.zstd_messages = zstd_messages;
    for m in messages {
        w.write_cdr(&m.topic, m.schema, m.stamp, &m.data);
    }
    w.finish();
}

fn header(stamp: f64, frame: &str) -> msg::Header {
    msg::Header { stamp: msg::Time::from_seconds(stamp), frame_id: frame.to_string() }
}

fn transform(parent: &str, child: &str, stamp: f64, pose: &Isometry3<f64>) -> msg::TransformStamped {
    let (t, q) = (pose.translation.vector, pose.rotation);
    msg::TransformStamped {
        header: header(stamp, parent),
        child_frame_id: child.to_string(),
        transform: msg::Transform {
            translation: msg::Vector3 { x: t.x, y: t.y, z: t.z },
            rotation: msg::Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
        },
    }
}

const OPTICAL: &str = "camera_color_optical_frame";

/// How the bag's depth is encoded.
#[derive(Clone, Copy, PartialEq)]
enum DepthEncoding {
    /// 32FC1 metres, NaN for no return.
    Metres,
    /// 16UC1 millimetres, 0 for no return.
    Millimetres,
    /// 16UC1 millimetres as image_transport's `compressedDepth png`.
    CompressedMillimetres,
}

/// How the bag's colour is recorded.
#[derive(Clone, Copy, PartialEq)]
enum ColorTransport {
    /// A bgr8 `sensor_msgs/msg/Image`.
    Raw,
    /// image_transport's `compressed` PNG of the bgr8 image.
    Png,
    /// image_transport's `compressed` JPEG (quality 90) of the bgr8 image.
    Jpeg,
}

/// A PNG of `image`.
fn png_of(image: &image::DynamicImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// compressedDepth's message data: its `ConfigHeader` (format, depthQuantA,
/// depthQuantB; little-endian) and the codec's bytes.
fn compressed_depth_data(quant_a: f32, quant_b: f32, codec_bytes: &[u8]) -> Vec<u8> {
    let mut data = 0i32.to_le_bytes().to_vec();
    data.extend(quant_a.to_le_bytes());
    data.extend(quant_b.to_le_bytes());
    data.extend(codec_bytes);
    data
}

/// A compressedDepth `16UC1; compressedDepth png` message of millimetres.
fn compressed_millimetres(header: msg::Header, width: u32, height: u32, mm: Vec<u16>) -> msg::CompressedImage {
    let png = png_of(&image::DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(width, height, mm).unwrap()));
    msg::CompressedImage {
        header,
        format: "16UC1; compressedDepth png".into(),
        data: compressed_depth_data(0.0, 0.0, &png),
    }
}

/// World to base (static), base to camera link (moving, on /tf), camera link
/// to the optical frame (static, REP 103's rotation).
fn tf_chain(world_from_camera: &Isometry3<f64>) -> [Isometry3<f64>; 3] {
    let world_from_base = Isometry3::from_parts(
        Translation3::new(-0.4, 0.1, -0.05),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
    );
    let link_from_optical = Isometry3::from_parts(
        Translation3::new(0.0, 0.015, 0.0),
        UnitQuaternion::from_euler_angles(-std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::FRAC_PI_2),
    );
    let base_from_link = world_from_base.inverse() * world_from_camera * link_from_optical.inverse();
    [world_from_base, base_from_link, link_from_optical]
}

/// Renders the open scene from `views` into a bag at `bag` and the same
/// frames (float depth with no returns as 0, colour, no mask) as frame
/// folders in `folders`.
fn write_bag(bag: &Path, folders: &Path, views: &[(f64, f64)], encoding: DepthEncoding) {
    write_messages(bag, &render_bag(folders, views, encoding, ColorTransport::Raw), false);
}

/// The messages of [`write_bag`]'s bag, with the depth and colour recorded
/// as `encoding` and `color_transport` say.
fn render_bag(
    folders: &Path, views: &[(f64, f64)], encoding: DepthEncoding, color_transport: ColorTransport,
) -> Vec<Recorded> {
    let sim = SimScene::load(test_scene("open"), Backends::default().ray_casters).unwrap();
    let i = sim.scene().environment.intrinsics;
    let mut w = Recorder::default();
    let t0 = 1_700_000_000.25;
    for (k, &(polar, azimuth)) in views.iter().enumerate() {
        let obs = sim.render(&view(polar, azimuth)).unwrap();
        let color = color_image(&obs.frame, &obs.ids, sim.target_id()).unwrap();
        let t = t0 + 0.5 * k as f64;
        let [world_from_base, base_from_link, link_from_optical] = tf_chain(&obs.frame.world_from_camera);
        if k == 0 {
            let statics = msg::TFMessage {
                transforms: vec![
                    transform("world", "base_link", t, &world_from_base),
                    transform("camera_link", OPTICAL, t, &link_from_optical),
                ],
            };
            w.write("/tf_static", msg::TF_MESSAGE, t, &statics);
        }
        for dt in [-0.01, 0.01] {
            let moving =
                msg::TFMessage { transforms: vec![transform("base_link", "camera_link", t + dt, &base_from_link)] };
            w.write("/tf", msg::TF_MESSAGE, t + dt, &moving);
        }
        let info = msg::CameraInfo {
            header: header(t, OPTICAL),
            height: i.height as u32,
            width: i.width as u32,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [i.fx, 0.0, i.cx, 0.0, 0.0, i.fy, i.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            ..Default::default()
        };
        w.write("/camera/depth/camera_info", msg::CAMERA_INFO, t, &info);
        let (name, data, step, folder_depth) = match encoding {
            DepthEncoding::Metres => {
                let nan: Vec<f32> = obs.depth.depth.iter().map(|&d| if d == 0.0 { f32::NAN } else { d }).collect();
                (
                    "32FC1",
                    nan.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<u8>>(),
                    4 * i.width,
                    obs.depth.depth.clone(),
                )
            }
            DepthEncoding::Millimetres | DepthEncoding::CompressedMillimetres => {
                let mm: Vec<u16> = obs.depth.depth.iter().map(|&d| (f64::from(d) * 1000.0).round() as u16).collect();
                let metres = mm.iter().map(|&u| (f64::from(u) / 1000.0) as f32).collect();
                ("16UC1", mm.iter().flat_map(|d| d.to_le_bytes()).collect(), 2 * i.width, metres)
            }
        };
        let depth = msg::Image {
            header: header(t, OPTICAL),
            height: i.height as u32,
            width: i.width as u32,
            encoding: name.into(),
            is_bigendian: 0,
            step: step as u32,
            data,
        };
        if encoding == DepthEncoding::CompressedMillimetres {
            let mm = depth.data.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect();
            let compressed = compressed_millimetres(depth.header.clone(), depth.width, depth.height, mm);
            w.write("/camera/depth/image_rect_raw/compressedDepth", msg::COMPRESSED_IMAGE, t, &compressed);
        } else {
            w.write("/camera/depth/image_rect_raw", msg::IMAGE, t, &depth);
        }
        let color_header = header(t + 0.008, OPTICAL);
        match color_transport {
            ColorTransport::Raw => {
                let bgr: Vec<u8> = color.pixels().flat_map(|p| [p.0[2], p.0[1], p.0[0]]).collect();
                let color_msg = msg::Image {
                    header: color_header,
                    height: i.height as u32,
                    width: i.width as u32,
                    encoding: "bgr8".into(),
                    is_bigendian: 0,
                    step: 3 * i.width as u32,
                    data: bgr,
                };
                w.write("/camera/color/image_raw", msg::IMAGE, t + 0.008, &color_msg);
            }
            // image_transport encodes a normal (RGB-order) file from the
            // bgr8 image, saying so in the format.
            ColorTransport::Png => {
                let png = png_of(&image::DynamicImage::ImageRgb8(color.clone()));
                let compressed = msg::CompressedImage {
                    header: color_header,
                    format: "bgr8; png compressed bgr8".into(),
                    data: png,
                };
                w.write("/camera/color/image_raw/compressed", msg::COMPRESSED_IMAGE, t + 0.008, &compressed);
            }
            ColorTransport::Jpeg => {
                let mut jpeg = Vec::new();
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90).encode_image(&color).unwrap();
                let compressed = msg::CompressedImage {
                    header: color_header,
                    format: "rgb8; jpeg compressed bgr8".into(),
                    data: jpeg,
                };
                w.write("/camera/color/image_raw/compressed", msg::COMPRESSED_IMAGE, t + 0.008, &compressed);
            }
        }
        let folder = folders.join(format!("{k:03}"));
        write_frame(&folder, &obs.frame, DepthFormats { png: false, npy: true }).unwrap();
        std::fs::remove_file(folder.join("mask.png")).unwrap();
        write_npy_f32(&folder.join("depth.npy"), i.height, i.width, &folder_depth).unwrap();
        color.save(folder.join("color.png")).unwrap();
    }
    w.messages
}

/// Collects serialized messages in recording order.
#[derive(Default)]
struct Recorder {
    messages: Vec<Recorded>,
}

impl Recorder {
    fn write<T: Serialize>(&mut self, topic: &str, schema: &'static str, stamp: f64, message: &T) {
        self.messages.push(Recorded { topic: topic.to_string(), schema, stamp, data: cdr_of(message) });
    }
}

fn plan_error(recording: &Path, extra: &[&str]) -> String {
    let mut args = vec!["plan", recording.to_str().unwrap(), "--backends", "pure"];
    args.extend_from_slice(extra);
    // Without a backtrace under the error line, whatever the test run's RUST_BACKTRACE.
    let mut command = avplug_command();
    command.args(&args).env_remove("RUST_BACKTRACE").env_remove("RUST_LIB_BACKTRACE");
    fails(&command.output().expect("run avplug"))
}

fn rosbag2_folder(dir: &Path) -> PathBuf {
    let bag = dir.join("capture");
    std::fs::create_dir_all(&bag).unwrap();
    std::fs::write(bag.join("metadata.yaml"), "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  relative_file_paths:\n    - capture_0.mcap\n").unwrap();
    bag
}

#[test]
fn a_ros_bag_plans_like_its_frame_folders() {
    let dir = tempfile::tempdir().unwrap();
    let bag = rosbag2_folder(dir.path());
    let folders = dir.path().join("folders");
    write_bag(&bag.join("capture_0.mcap"), &folders, &[(75.0, 60.0), (60.0, 0.0)], DepthEncoding::Metres);
    let from_bag = plan_recording_json(&bag, &[]);
    assert_eq!(from_bag["recording"], "rosbag");
    let topics = &from_bag["topics"];
    assert_eq!(topics["depth"], "/camera/depth/image_rect_raw");
    assert_eq!(topics["info"], "/camera/depth/camera_info");
    assert_eq!(topics["color"], "/camera/color/image_raw");
    assert_eq!(topics["world_frame"], "world");
    let records = from_bag["records"].as_array().unwrap();
    assert_eq!(records.len(), 2);
    assert!(records.iter().all(|r| r["mask_source"] == "hsv"));
    assert!((records[1]["stamp"].as_f64().unwrap() - 1_700_000_000.75).abs() < 1e-6);
    assert!(records[0]["invalid_depth_pixels"].as_u64().unwrap() > 1000, "NaN holes counted");
    // The camera composed along tf is the rendered one.
    let folder_plan = plan_recording_json(&folders, &[]);
    for (a, b) in records.iter().zip(folder_plan["records"].as_array().unwrap()) {
        assert_json_close(&a["view"], &b["view"], 1e-6, "view");
    }
    assert_eq!(frame_outcomes(&from_bag), frame_outcomes(&folder_plan));
    assert_json_close(&from_bag["decision"], &folder_plan["decision"], 1e-6, "decision");
    assert_eq!(from_bag["decision"]["kind"], "grasp");
    // The .mcap file itself is a bag too, and --frames picks depth images.
    let last = plan_recording_json(&bag.join("capture_0.mcap"), &["--frames", "1.."]);
    assert_eq!(last["records"].as_array().unwrap().len(), 1);
    assert_json_close(&last["records"][0]["view"], &records[1]["view"], 1e-6, "view");
    // The text report names the topics.
    let text = ok(&avplug(&["plan", bag.to_str().unwrap(), "--backends", "pure"]));
    assert!(text.contains("ROS 2 bag: depth /camera/depth/image_rect_raw"), "{text}");
}

#[test]
fn a_millimetre_depth_bag_plans_like_its_frame_folders() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("mm.mcap");
    let folders = dir.path().join("folders");
    write_bag(&bag, &folders, &[(60.0, 0.0)], DepthEncoding::Millimetres);
    let (from_bag, from_folders) = (plan_recording_json(&bag, &[]), plan_recording_json(&folders, &[]));
    assert_eq!(frame_outcomes(&from_bag), frame_outcomes(&from_folders));
    assert_json_close(&from_bag["decision"], &from_folders["decision"], 1e-6, "decision");
}

fn image(topic_frame: &str, t: f64, encoding: &str, width: u32, height: u32, bytes_per_pixel: u32) -> msg::Image {
    msg::Image {
        header: header(t, topic_frame),
        height,
        width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: width * bytes_per_pixel,
        data: vec![0; (width * height * bytes_per_pixel) as usize],
    }
}

fn info(t: f64, width: u32, height: u32) -> msg::CameraInfo {
    msg::CameraInfo {
        header: header(t, OPTICAL),
        height,
        width,
        k: [10.0, 0.0, 2.0, 0.0, 10.0, 1.5, 0.0, 0.0, 1.0],
        ..Default::default()
    }
}

/// A small bag: a depth image (and maybe more) with a pose at `t` = 5 s.
fn small_bag(path: &Path, edit: impl FnOnce(&mut BagWriter)) {
    let mut w = BagWriter::create(path);
    let camera = view(60.0, 0.0).pose().unwrap();
    let statics = msg::TFMessage { transforms: vec![transform("world", OPTICAL, 0.0, &camera)] };
    w.write("/tf_static", msg::TF_MESSAGE, 0.0, &statics);
    edit(&mut w);
    w.finish();
}

#[test]
fn bad_bags_fail_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    // No transform from the world frame asked for.
    small_bag(&p("a.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
        w.write("/c", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "rgb8", 4, 3, 3));
    });
    let e = plan_error(&p("a.mcap"), &["--world-frame", "map"]);
    assert!(e.contains("a.mcap") && e.contains("no transform chain from map to camera_color_optical_frame"), "{e}");
    assert!(e.contains("frames known: camera_color_optical_frame, world"), "{e}");
    // Moving transforms are not extrapolated.
    small_bag(&p("b.mcap"), |w| {
        let tf = msg::TFMessage { transforms: vec![transform(OPTICAL, "tool", 1.0, &Isometry3::identity())] };
        w.write("/tf", msg::TF_MESSAGE, 1.0, &tf);
        w.write(
            "/tf",
            msg::TF_MESSAGE,
            2.0,
            &msg::TFMessage { transforms: vec![transform(OPTICAL, "tool", 2.0, &Isometry3::identity())] },
        );
        w.write("/d", msg::IMAGE, 5.0, &image("tool", 5.0, "16UC1", 4, 3, 2));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    });
    let e = plan_error(&p("b.mcap"), &[]);
    assert!(e.contains("extrapolation") && e.contains("from 1.000000 to 2.000000 s"), "{e}");
    // An image encoding that is not depth.
    small_bag(&p("c.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "mono8", 4, 3, 1));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    });
    let e = plan_error(&p("c.mcap"), &[]);
    assert!(e.contains("no depth image topic") && e.contains("16UC1 or 32FC1"), "{e}");
    let e = plan_error(&p("c.mcap"), &["--depth-topic", "/d"]);
    assert!(e.contains("/d") && e.contains("depth encoding \"mono8\""), "{e}");
    let e = plan_error(&p("c.mcap"), &["--depth-topic", "/nope"]);
    assert!(e.contains("--depth-topic /nope") && e.contains("topics: /d"), "{e}");
    // Data shorter than the image's size.
    small_bag(&p("d.mcap"), |w| {
        let mut short = image(OPTICAL, 5.0, "32FC1", 4, 3, 4);
        short.data.truncate(40);
        w.write("/d", msg::IMAGE, 5.0, &short);
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
        w.write("/c", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "rgb8", 4, 3, 3));
    });
    let e = plan_error(&p("d.mcap"), &[]);
    assert!(e.contains("data holds 40 bytes") && e.contains("needs 48"), "{e}");
    // Camera info of another size, a colour image of another size.
    small_bag(&p("e.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 8, 6));
    });
    let e = plan_error(&p("e.mcap"), &[]);
    assert!(e.contains("image is 4x3 but camera info /d/camera_info says 8x6"), "{e}");
    small_bag(&p("f.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
        w.write("/c", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "bgr8", 8, 4, 3));
    });
    let e = plan_error(&p("f.mcap"), &[]);
    assert!(e.contains("/c") && e.contains("colour image is 8x4 but the depth image is 4x3"), "{e}");
    // Colour at twice the depth's resolution is averaged onto its grid, and said so.
    small_bag(&p("f2.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
        w.write("/c", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "bgr8", 8, 6, 3));
    });
    let plan = plan_recording_json(&p("f2.mcap"), &[]);
    let said = plan["records"][0]["adjustments"].to_string();
    assert!(said.contains("colour /c 8x6 averaged 2x2 to the depth's 4x3"), "{said}");
    // Two depth topics: the user chooses.
    small_bag(&p("g.mcap"), |w| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d2", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "16UC1", 4, 3, 2));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    });
    let e = plan_error(&p("g.mcap"), &[]);
    assert!(e.contains("2 depth image topics (/d, /d2)") && e.contains("--depth-topic"), "{e}");
    // No camera info at all.
    small_bag(&p("h.mcap"), |w| w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4)));
    let e = plan_error(&p("h.mcap"), &[]);
    assert!(e.contains("no sensor_msgs/msg/CameraInfo topic"), "{e}");
    // Not MCAP at all, and a rosbag2 folder without .mcap files.
    std::fs::write(p("junk.mcap"), b"not a bag").unwrap();
    let e = plan_error(&p("junk.mcap"), &[]);
    assert!(e.contains("junk.mcap") && e.contains("MCAP"), "{e}");
    let empty = p("db3");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("metadata.yaml"), "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n")
        .unwrap();
    let e = plan_error(&empty, &[]);
    assert!(e.contains("db3") && e.contains("holds no bag storage file (.mcap or .db3), only metadata.yaml"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

/// metadata.yaml of a rosbag2 folder holding `messages` in `files`, as
/// Humble's `ros2 bag record` writes it (`compression_mode`: "", `message`
/// or `file`).
fn humble_metadata(storage: &str, messages: &[Recorded], files: &[&str], compression_mode: &str) -> String {
    let ns = |t: f64| (t * 1e9) as u64;
    let start = messages.iter().map(|m| ns(m.stamp)).min().unwrap_or(0);
    let end = messages.iter().map(|m| ns(m.stamp)).max().unwrap_or(0);
    let mut topics: Vec<(&str, &str, usize)> = Vec::new();
    for m in messages {
        match topics.iter_mut().find(|t| t.0 == m.topic) {
            Some(t) => t.2 += 1,
            None => topics.push((&m.topic, m.schema, 1)),
        }
    }
    let mut yaml = format!(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: {storage}\n  duration:\n    nanoseconds: {}\n  starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {}\n  topics_with_message_count:\n",
        end - start,
        messages.len()
    );
    for (name, schema, count) in topics {
        yaml += &format!(
            "    - topic_metadata:\n        name: {name}\n        type: {schema}\n        serialization_format: cdr\n        offered_qos_profiles: \"{}\"\n      message_count: {count}\n",
            QOS.replace('\n', "\\n")
        );
    }
    let compression_format = if compression_mode.is_empty() { "" } else { "zstd" };
    yaml += &format!("  compression_format: \"{compression_format}\"\n  compression_mode: \"{compression_mode}\"\n");
    yaml += "  relative_file_paths:\n";
    for f in files {
        yaml += &format!("    - {f}\n");
    }
    yaml
}

/// Writes a rosbag2 folder `name` in `dir` of `messages` split evenly over
/// `splits` sqlite3 files, each message zstd-compressed if `zstd_messages`.
fn sqlite_folder(dir: &Path, name: &str, messages: &[Recorded], splits: usize, zstd_messages: bool) -> PathBuf {
    let bag = dir.join(name);
    std::fs::create_dir_all(&bag).unwrap();
    let files: Vec<String> = (0..splits).map(|k| format!("{name}_{k}.db3")).collect();
    let per_file = messages.len().div_ceil(splits);
    for (file, part) in files.iter().zip(messages.chunks(per_file)) {
        write_messages(&bag.join(file), part, zstd_messages);
    }
    let names: Vec<&str> = files.iter().map(String::as_str).collect();
    let mode = if zstd_messages { "message" } else { "" };
    std::fs::write(bag.join("metadata.yaml"), humble_metadata("sqlite3", messages, &names, mode)).unwrap();
    bag
}

/// Asserts that two plans of the same frames agree: views, stamps, each
/// frame's outcome and the decision.
fn assert_same_plan(a: &serde_json::Value, b: &serde_json::Value) {
    let (ra, rb) = (a["records"].as_array().unwrap(), b["records"].as_array().unwrap());
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(rb) {
        assert_json_close(&x["view"], &y["view"], 1e-6, "view");
        assert_json_close(&x["stamp"], &y["stamp"], 1e-12, "stamp");
        assert_eq!(x["mask_source"], y["mask_source"]);
    }
    assert_eq!(frame_outcomes(a), frame_outcomes(b));
    assert_json_close(&a["decision"], &b["decision"], 1e-6, "decision");
}

#[test]
fn a_sqlite3_bag_plans_like_the_mcap_bag() {
    let dir = tempfile::tempdir().unwrap();
    let messages = render_bag(
        &dir.path().join("folders"),
        &[(75.0, 60.0), (60.0, 0.0)],
        DepthEncoding::Metres,
        ColorTransport::Raw,
    );
    let mcap = dir.path().join("capture.mcap");
    write_messages(&mcap, &messages, false);
    let from_mcap = plan_recording_json(&mcap, &[]);
    // A Humble bag: metadata.yaml beside humble_0.db3.
    let bag = sqlite_folder(dir.path(), "humble", &messages, 1, false);
    let from_sqlite = plan_recording_json(&bag, &[]);
    assert_eq!(from_sqlite["recording"], "rosbag");
    assert_eq!(from_sqlite["topics"], from_mcap["topics"]);
    assert_eq!(from_sqlite["records"].as_array().unwrap().len(), 2);
    assert_same_plan(&from_sqlite, &from_mcap);
    // The .db3 file itself is a bag too.
    assert_same_plan(&plan_recording_json(&bag.join("humble_0.db3"), &[]), &from_mcap);
    // Split files with each message compressed (`ros2 bag record
    // --compression-mode message --compression-format zstd`).
    let split = sqlite_folder(dir.path(), "split", &messages, 2, true);
    assert!(split.join("split_1.db3").is_file());
    assert_same_plan(&plan_recording_json(&split, &[]), &from_mcap);
    // A bag compressed file by file (`--compression-mode file`).
    let whole = dir.path().join("whole");
    std::fs::create_dir_all(&whole).unwrap();
    let db3 = std::fs::read(bag.join("humble_0.db3")).unwrap();
    std::fs::write(whole.join("whole_0.db3.zstd"), zstd::encode_all(db3.as_slice(), 3).unwrap()).unwrap();
    std::fs::write(whole.join("metadata.yaml"), humble_metadata("sqlite3", &messages, &["whole_0.db3.zstd"], "file"))
        .unwrap();
    assert_same_plan(&plan_recording_json(&whole, &[]), &from_mcap);
    // A recording stopped before rosbag2 wrote metadata.yaml: its storage files alone.
    let unfinished = dir.path().join("unfinished");
    std::fs::create_dir_all(&unfinished).unwrap();
    std::fs::copy(bag.join("humble_0.db3"), unfinished.join("unfinished_0.db3")).unwrap();
    assert_same_plan(&plan_recording_json(&unfinished, &[]), &from_mcap);
    // A folder holding both storages is read as its metadata.yaml says.
    std::fs::copy(&mcap, bag.join("stale.mcap")).unwrap();
    assert_same_plan(&plan_recording_json(&bag, &[]), &from_mcap);
}

/// `avplug plan --json` on a bag file `file` in `dir` of the hidden scene
/// from `views`, its depth and colour as given.
fn plan_rendered_bag(
    dir: &Path, file: &str, views: &[(f64, f64)], encoding: DepthEncoding, transport: ColorTransport,
) -> serde_json::Value {
    let stem = file.split('.').next().unwrap_or(file);
    let messages = render_bag(&dir.join(stem), views, encoding, transport);
    let bag = dir.join(file);
    write_messages(&bag, &messages, false);
    plan_recording_json(&bag, &[])
}

#[test]
fn compressed_colour_plans_like_raw_colour() {
    let dir = tempfile::tempdir().unwrap();
    let views = [(60.0, 0.0)];
    let plan_of = |name: &str, transport: ColorTransport| {
        plan_rendered_bag(dir.path(), &format!("{name}.mcap"), &views, DepthEncoding::Metres, transport)
    };
    let raw = plan_of("raw", ColorTransport::Raw);
    // PNG is lossless: the detector's mask, and so the plan, are the raw bag's.
    let png = plan_of("png", ColorTransport::Png);
    assert_eq!(png["topics"]["color"], "/camera/color/image_raw/compressed");
    assert_same_plan(&png, &raw);
    // JPEG is lossy: about the same target.
    let jpeg = plan_of("jpeg", ColorTransport::Jpeg);
    let records = jpeg["records"].as_array().unwrap();
    assert_eq!(records.len(), 1);
    assert_eq!(records[0]["mask_source"], "hsv");
    let (from_jpeg, from_raw) = (frame_outcomes(&jpeg)[0].0 as f64, frame_outcomes(&raw)[0].0 as f64);
    assert!(from_raw > 100.0, "{from_raw} target pixels");
    assert!((from_jpeg - from_raw).abs() <= 0.03 * from_raw, "{from_jpeg} vs {from_raw} target pixels");
}

#[test]
fn compressed_depth_png_plans_like_raw_millimetres() {
    let dir = tempfile::tempdir().unwrap();
    let views = [(60.0, 0.0)];
    let plan_of = |name: &str, encoding: DepthEncoding| {
        plan_rendered_bag(dir.path(), &format!("{name}.db3"), &views, encoding, ColorTransport::Raw)
    };
    let raw = plan_of("raw", DepthEncoding::Millimetres);
    let compressed = plan_of("compressed", DepthEncoding::CompressedMillimetres);
    assert_eq!(compressed["topics"]["depth"], "/camera/depth/image_rect_raw/compressedDepth");
    assert_same_plan(&compressed, &raw);
}

/// rvl_codec.cpp's `CompressRVL` (compressed_depth_image_transport): runs
/// of zeros and non-zeros, each value a zig-zag delta, in 3-bit nibbles
/// with a continuation bit packed high nibble first into little-endian
/// 32-bit words.
fn encode_rvl(input: &[u16]) -> Vec<u8> {
    let mut words: Vec<u32> = Vec::new();
    let (mut word, mut nibbles) = (0u32, 0);
    let mut put = |mut value: u32| loop {
        let mut nibble = value & 0x7;
        value >>= 3;
        if value != 0 {
            nibble |= 0x8;
        }
        word = (word << 4) | nibble;
        nibbles += 1;
        if nibbles == 8 {
            words.push(word);
            (word, nibbles) = (0, 0);
        }
        if value == 0 {
            break;
        }
    };
    let (mut previous, mut i) = (0u16, 0);
    while i < input.len() {
        let zeros = input[i..].iter().take_while(|&&v| v == 0).count();
        put(zeros as u32);
        i += zeros;
        let nonzeros = input[i..].iter().take_while(|&&v| v != 0).count();
        put(nonzeros as u32);
        for &current in &input[i..i + nonzeros] {
            let delta = i32::from(current) - i32::from(previous);
            put(((delta << 1) ^ (delta >> 31)) as u32);
            previous = current;
        }
        i += nonzeros;
    }
    if nibbles > 0 {
        words.push(word << (4 * (8 - nibbles)));
    }
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// compressedDepth's RVL bytes: width and height, then the RVL stream.
fn rvl_bytes(width: u32, height: u32, values: &[u16]) -> Vec<u8> {
    let mut out = width.to_le_bytes().to_vec();
    out.extend(height.to_le_bytes());
    out.extend(encode_rvl(values));
    out
}

/// The depth (metres) of the one frame of the small bag at `path`.
fn small_bag_depth(path: &Path) -> (Vec<f32>, usize) {
    let bag = open_bag(path, &BagOptions::default()).unwrap();
    let frame = bag.read(&bag.frames[0]).unwrap();
    assert_eq!((frame.depth.width, frame.depth.height), (4, 3));
    (frame.depth.depth, frame.invalid_depth_pixels)
}

#[test]
fn compressed_depth_decodes_as_image_transport_encodes() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    // 32FC1: quantised inverse depth with the publisher's defaults
    // (depth_quantization 100, depth_max 10 m); NaN and beyond depth_max are 0.
    let depths: [f32; 12] = [0.25, 0.3, 0.45, 0.6, 0.8, 1.0, 1.7, 2.5, 4.0, 9.5, f32::NAN, 12.0];
    let (z0, depth_max) = (100.0f32, 10.0f32);
    let quant_a = z0 * (z0 + 1.0);
    let quant_b = 1.0 - quant_a / depth_max;
    let stored: Vec<u16> =
        depths.iter().map(|&d| if d < depth_max { (quant_a / d + quant_b) as u16 } else { 0 }).collect();
    let png = png_of(&image::DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(4, 3, stored.clone()).unwrap()));
    for (name, format, codec_bytes) in [
        ("inverse_png.mcap", "32FC1; compressedDepth png", png),
        ("inverse_rvl.mcap", "32FC1; compressedDepth rvl", rvl_bytes(4, 3, &stored)),
    ] {
        small_bag(&p(name), |w| {
            let image = msg::CompressedImage {
                header: header(5.0, OPTICAL),
                format: format.into(),
                data: compressed_depth_data(quant_a, quant_b, &codec_bytes),
            };
            w.write("/d/compressedDepth", msg::COMPRESSED_IMAGE, 5.0, &image);
            w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
        });
        let (decoded, invalid) = small_bag_depth(&p(name));
        assert_eq!(invalid, 2, "{name}");
        for ((&d, &v), &original) in decoded.iter().zip(&stored).zip(&depths) {
            if v == 0 {
                assert_eq!(d, 0.0, "{name}: no return");
                continue;
            }
            // codec.cpp's decode, and within one quantisation step of the original.
            let expected = quant_a / (f32::from(v) - quant_b);
            assert!((d - expected).abs() <= 1e-6 * expected, "{name}: {d} vs {expected}");
            let step = original * original / (quant_a - original);
            assert!(d >= original - 1e-6 && d - original <= step + 1e-5, "{name}: {d} vs {original}");
        }
    }
    // 16UC1 as RVL: the millimetres themselves.
    let mm: Vec<u16> = vec![0, 0, 300, 301, 450, 0, 65535, 1200, 1199, 0, 0, 800];
    small_bag(&p("mm_rvl.mcap"), |w| {
        let image = msg::CompressedImage {
            header: header(5.0, OPTICAL),
            format: "16UC1; compressedDepth rvl".into(),
            data: compressed_depth_data(0.0, 0.0, &rvl_bytes(4, 3, &mm)),
        };
        w.write("/d/compressedDepth", msg::COMPRESSED_IMAGE, 5.0, &image);
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    });
    let (decoded, invalid) = small_bag_depth(&p("mm_rvl.mcap"));
    // The zeros and the driver's 65535 sentinel are no returns.
    assert_eq!(invalid, 6);
    let expected: Vec<f32> =
        mm.iter().map(|&u| if u == u16::MAX { 0.0 } else { (f64::from(u) / 1000.0) as f32 }).collect();
    assert_eq!(decoded, expected);
}

/// A small bag of one 4x3 compressedDepth image of `format` holding `payload`.
fn compressed_depth_bag(path: &Path, format: &str, payload: &[u8]) {
    small_bag(path, |w| {
        let depth = msg::CompressedImage {
            header: header(5.0, OPTICAL),
            format: format.into(),
            data: compressed_depth_data(0.0, 0.0, payload),
        };
        w.write("/d/compressedDepth", msg::COMPRESSED_IMAGE, 5.0, &depth);
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    });
}

/// Asserts that `e` is one line naming all of `parts`.
fn assert_one_line_naming(e: &str, parts: &[&str]) {
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    for part in parts {
        assert!(e.contains(part), "{part:?} not in {e}");
    }
}

#[test]
fn bad_storage_and_compressed_images_fail_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    // A .db3 that is not SQLite, and SQLite that is not a bag.
    std::fs::write(p("junk.db3"), b"not a bag at all, just some bytes").unwrap();
    assert_one_line_naming(&plan_error(&p("junk.db3"), &[]), &["junk.db3", "is not an SQLite database"]);
    let other = rusqlite::Connection::open(p("other.db3")).unwrap();
    other.execute_batch("CREATE TABLE readings(x REAL);").unwrap();
    other.close().unwrap();
    assert_one_line_naming(
        &plan_error(&p("other.db3"), &[]),
        &["other.db3", "without rosbag2's topics and messages tables (it has tables readings)"],
    );
    // A folder holding both storages that metadata.yaml does not choose between.
    let both = p("both");
    std::fs::create_dir_all(&both).unwrap();
    std::fs::write(both.join("metadata.yaml"), "rosbag2_bagfile_information:\n  version: 5\n").unwrap();
    small_bag(&both.join("both_0.mcap"), |_| {});
    small_bag(&both.join("both_0.db3"), |_| {});
    assert_one_line_naming(&plan_error(&both, &[]), &["both", "holds both .mcap and .db3 files"]);
    // Compressed colour that is not an image, and greyscale colour.
    let depth_and_info = |w: &mut BagWriter| {
        w.write("/d", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "32FC1", 4, 3, 4));
        w.write("/d/camera_info", msg::CAMERA_INFO, 5.0, &info(5.0, 4, 3));
    };
    small_bag(&p("i.db3"), |w| {
        depth_and_info(w);
        let junk = msg::CompressedImage {
            header: header(5.0, OPTICAL),
            format: "rgb8; jpeg compressed bgr8".into(),
            data: b"not a jpeg".to_vec(),
        };
        w.write("/c/compressed", msg::COMPRESSED_IMAGE, 5.0, &junk);
    });
    assert_one_line_naming(
        &plan_error(&p("i.db3"), &[]),
        &["i.db3", "/c/compressed at 5.000000 s", "is not a JPEG or PNG image"],
    );
    small_bag(&p("j.mcap"), |w| {
        depth_and_info(w);
        let grey = png_of(&image::DynamicImage::ImageLuma8(image::GrayImage::new(4, 3)));
        let grey = msg::CompressedImage { header: header(5.0, OPTICAL), format: "png".into(), data: grey };
        w.write("/c/compressed", msg::COMPRESSED_IMAGE, 5.0, &grey);
    });
    assert_one_line_naming(&plan_error(&p("j.mcap"), &[]), &["j.mcap", "/c/compressed", "is greyscale"]);
    // A compressedDepth codec image_transport does not have.
    compressed_depth_bag(&p("k.mcap"), "16UC1; compressedDepth zstd", b"whatever");
    assert_one_line_naming(
        &plan_error(&p("k.mcap"), &[]),
        &["k.mcap", "/d/compressedDepth at 5.000000 s", "\"16UC1; compressedDepth zstd\" is neither png nor rvl"],
    );
    // compressedDepth PNG data that is not a PNG.
    compressed_depth_bag(&p("l.mcap"), "16UC1; compressedDepth png", b"not a png");
    assert_one_line_naming(&plan_error(&p("l.mcap"), &[]), &["l.mcap", "/d/compressedDepth", "is not a PNG image"]);
    // A rosbag2 folder whose storage files were left behind.
    let bare = p("bare");
    std::fs::create_dir_all(&bare).unwrap();
    std::fs::write(bare.join("metadata.yaml"), humble_metadata("sqlite3", &[], &["bare_0.db3"], "")).unwrap();
    std::fs::write(bare.join("notes.txt"), "").unwrap();
    assert_one_line_naming(
        &plan_error(&bare, &[]),
        &["bare", "holds no bag storage file (.mcap or .db3), only metadata.yaml, notes.txt"],
    );
}

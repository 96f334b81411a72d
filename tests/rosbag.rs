//! ROS 2 bags through `avplug plan`: bags written here with the same `mcap`
//! and `cdr` crates the reader uses, planned on like the equivalent frame
//! folders, and each way a bag can be wrong.

use std::collections::{BTreeMap, HashMap};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use avplug::backends::Backends;
use avplug::render::color::color_image;
use avplug::scene::SimScene;
use avplug::sensor::frames::{write_frame, write_npy_f32, DepthFormats};
use avplug::sensor::rosbag::msg;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::support::{assert_json_close, avplug, fails, frame_outcomes, ok, plan_recording_json, test_scene, view};

/// Writes ROS 2 messages into an MCAP file as `ros2 bag record` does.
struct BagWriter {
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    channels: HashMap<String, u16>,
    sequence: u32,
}

impl BagWriter {
    fn create(path: &Path) -> Self {
        let file = std::fs::File::create(path).unwrap();
        BagWriter { writer: mcap::Writer::new(BufWriter::new(file)).unwrap(), channels: HashMap::new(), sequence: 0 }
    }

    fn write<T: Serialize>(&mut self, topic: &str, schema: &str, stamp: f64, message: &T) {
        let id = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let schema_id = self.writer.add_schema(schema, "ros2msg", b"").unwrap();
                let id = self.writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new()).unwrap();
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        let data = cdr::serialize::<_, _, cdr::CdrLe>(message, cdr::Infinite).unwrap();
        let time = (stamp * 1e9) as u64;
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        self.writer.write_to_known_channel(&header, &data).unwrap();
    }

    fn finish(mut self) {
        self.writer.finish().unwrap();
    }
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
    let sim = SimScene::load(test_scene("open"), Backends::default().ray_casters).unwrap();
    let i = sim.scene().environment.intrinsics;
    let mut w = BagWriter::create(bag);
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
            DepthEncoding::Millimetres => {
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
        w.write("/camera/depth/image_rect_raw", msg::IMAGE, t, &depth);
        let bgr: Vec<u8> = color.pixels().flat_map(|p| [p.0[2], p.0[1], p.0[0]]).collect();
        let color_msg = msg::Image {
            header: header(t + 0.008, OPTICAL),
            height: i.height as u32,
            width: i.width as u32,
            encoding: "bgr8".into(),
            is_bigendian: 0,
            step: 3 * i.width as u32,
            data: bgr,
        };
        w.write("/camera/color/image_raw", msg::IMAGE, t + 0.008, &color_msg);
        let folder = folders.join(format!("{k:03}"));
        write_frame(&folder, &obs.frame, DepthFormats { png: false, npy: true }).unwrap();
        std::fs::remove_file(folder.join("mask.png")).unwrap();
        write_npy_f32(&folder.join("depth.npy"), i.height, i.width, &folder_depth).unwrap();
        color.save(folder.join("color.png")).unwrap();
    }
    w.finish();
}

fn plan_error(recording: &Path, extra: &[&str]) -> String {
    let mut args = vec!["plan", recording.to_str().unwrap(), "--backends", "pure"];
    args.extend_from_slice(extra);
    fails(&avplug(&args))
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
        w.write("/c", msg::IMAGE, 5.0, &image(OPTICAL, 5.0, "bgr8", 8, 6, 3));
    });
    let e = plan_error(&p("f.mcap"), &[]);
    assert!(e.contains("/c") && e.contains("colour image is 8x6 but the depth image is 4x3"), "{e}");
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
    assert!(e.contains("no .mcap file"), "{e}");
}

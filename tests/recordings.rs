//! Recorded data as robots record it: invalid depth, depth scales, the map's
//! max range, colour and the HSV target detector, TUM RGB-D sequences.

use std::path::Path;

use avplug::backends::{BackendChoice, Backends};
use avplug::map::Occupancy;
use avplug::planner::{insert_observation, PlannerConfig, Workspace};
use avplug::render::color::{base_color, color_image, TARGET_RGB};
use avplug::render::NO_HIT;
use avplug::scene::ENVIRONMENT_ID;
use avplug::scene::{Environment, EnvironmentKind, SimScene};
use avplug::sensor::color::{rgb_to_hsv, HsvDetector, HsvRange};
use avplug::sensor::frames::{read_recorded_frame, write_frame, write_png16, DepthFormats, FrameSelection};
use avplug::sensor::tum::{associate, interpolate_pose};
use avplug::sensor::{DepthImage, Frame, Intrinsics, DEFAULT_NO_RETURN_UNITS};
use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

#[cfg(feature = "cli")]
use crate::support::{assert_json_close, avplug, fails, frame_outcomes, ok, plan_recording_json, render_frame};
use crate::support::{test_scene, view};

/// The backend sets this build has.
fn choices() -> Vec<BackendChoice> {
    if cfg!(feature = "native") {
        vec![BackendChoice::Native, BackendChoice::Pure]
    } else {
        vec![BackendChoice::Pure]
    }
}

// ---------------------------------------------------------------- depth conventions

#[test]
fn invalid_sensor_depths_are_no_returns_and_counted() {
    let raw = vec![0.5, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.1, 0.0, 1e-3, 3.0];
    let (depth, invalid) = DepthImage::from_sensor_metres(4, 2, raw).unwrap();
    assert_eq!(depth.depth, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-3, 3.0]);
    assert_eq!(invalid, 5);
    assert_eq!(depth.no_return_pixels(), 5);
    depth.validate("depth").unwrap();
    let (depth, invalid) = DepthImage::from_sensor_units(3, 1, &[5000, 0, 65535], 5000.0, &[]).unwrap();
    assert_eq!(depth.depth, [1.0, 0.0, 13.107]);
    assert_eq!(invalid, 1);
    // 65535 is the drivers' "too far / invalid" sentinel: no return by default.
    let (depth, invalid) =
        DepthImage::from_sensor_units(3, 1, &[5000, 0, 65535], 5000.0, &DEFAULT_NO_RETURN_UNITS).unwrap();
    assert_eq!(depth.depth, [1.0, 0.0, 0.0]);
    assert_eq!(invalid, 2);
    let e = DepthImage::from_sensor_units(3, 1, &[1, 2, 3], 0.0, &[]).unwrap_err().to_string();
    assert!(e.contains("depth scale"), "{e}");
    let e = DepthImage::from_sensor_metres(3, 2, vec![1.0; 5]).unwrap_err().to_string();
    assert!(e.contains("5 values") && e.contains("3x2"), "{e}");
}

fn small_frame() -> Frame {
    let intrinsics = Intrinsics { width: 4, height: 3, fx: 10.0, fy: 11.0, cx: 1.5, cy: 1.0 };
    let depth = vec![0.0, 0.5, 0.75, 1.0, 1.25, 1.2345, 0.0, 2.0, 3.0, 4.0, 0.001, 6.5];
    let target_mask = depth.iter().map(|d| *d > 1.0).collect();
    let world_from_camera = view(30.0, 10.0).pose().unwrap();
    Frame { intrinsics, world_from_camera, depth: DepthImage { width: 4, height: 3, depth }, target_mask }
}

fn set_camera_key(dir: &Path, key: &str, value: serde_json::Value) {
    let path = dir.join("camera.json");
    let mut cam: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    cam[key] = value;
    std::fs::write(&path, serde_json::to_string(&cam).unwrap()).unwrap();
}

#[test]
fn depth_png_units_come_from_depth_scale() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats { png: true, npy: false }).unwrap();
    // The same depths in TUM's 5000 units per metre.
    let units: Vec<u16> = frame.depth.depth.iter().map(|d| (f64::from(*d) * 5000.0).round() as u16).collect();
    write_png16(&dir.path().join("depth.png"), 4, 3, units).unwrap();
    set_camera_key(dir.path(), "depth_scale", 5000.0.into());
    let read = read_recorded_frame(dir.path()).unwrap();
    for (a, b) in read.depth.depth.iter().zip(&frame.depth.depth) {
        assert!((a - b).abs() <= 1e-4, "{a} vs {b}");
    }
    assert_eq!(read.invalid_depth_pixels, 2);
    assert_eq!(read.mask.as_deref(), Some(&frame.target_mask[..]));
    assert!(read.color.is_none());
    // Read as the default millimetres the same file is five times deeper.
    set_camera_key(dir.path(), "depth_scale", 1000.0.into());
    let mm = read_recorded_frame(dir.path()).unwrap();
    assert!((mm.depth.depth[1] - 2.5).abs() < 1e-6, "{}", mm.depth.depth[1]);
    set_camera_key(dir.path(), "depth_scale", (-5.0).into());
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("camera.json") && e.contains("depth_scale"), "{e}");
}

#[test]
fn returns_beyond_max_range_carve_free_space_only() {
    // A camera at (0, 0, 0.3) looking straight down sees a floor 2 m below.
    let intrinsics = Intrinsics { width: 16, height: 16, fx: 80.0, fy: 80.0, cx: 7.5, cy: 7.5 };
    let world_from_camera = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.3),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    // 2.005 m: the floor's points lie mid-voxel.
    let depth = DepthImage { width: 16, height: 16, depth: vec![2.005; 256] };
    let frame = Frame { intrinsics, world_from_camera, depth, target_mask: vec![false; 256] };
    let workspace = Workspace::of_environment(&Environment::new(EnvironmentKind::Tabletop), None, None, None).unwrap();
    for choice in choices() {
        let backends = choice.backends().unwrap();
        let config = PlannerConfig { limit_to_workspace: false, insert_stride: 1, ..PlannerConfig::default() };
        let mut unlimited = backends.maps.new_map(0.01).unwrap();
        insert_observation(unlimited.as_mut(), &frame, &config, &workspace, 0.0).unwrap();
        // The return of pixel (8, 8), 12.5 mm off the axis.
        let floor = Point3::new(0.0125, -0.0125, -1.705);
        assert_eq!(unlimited.classify(floor).unwrap(), Occupancy::Occupied, "{choice:?}");
        let config = PlannerConfig { max_range: Some(1.0), ..config };
        let mut limited = backends.maps.new_map(0.01).unwrap();
        insert_observation(limited.as_mut(), &frame, &config, &workspace, 0.0).unwrap();
        assert_eq!(limited.classify(floor).unwrap(), Occupancy::Unknown, "{choice:?}: nothing past the range");
        for z in [0.0, -0.3, -0.65] {
            assert_eq!(limited.classify(Point3::new(0.0, 0.0, z)).unwrap(), Occupancy::Free, "{choice:?} z={z}");
        }
        assert_eq!(limited.classify(Point3::new(0.0, 0.0, -0.8)).unwrap(), Occupancy::Unknown, "{choice:?}");
    }
    let bad = PlannerConfig { max_range: Some(0.0), ..PlannerConfig::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("max_range"));
}

// ---------------------------------------------------------------- colour and the detector

#[test]
fn rgb_to_hsv_matches_opencv() {
    // cv::cvtColor(..., COLOR_RGB2HSV) on 8-bit pixels.
    let cases = [
        ([255, 0, 0], (0, 255, 255)),
        ([0, 255, 0], (60, 255, 255)),
        ([0, 0, 255], (120, 255, 255)),
        ([255, 255, 255], (0, 0, 255)),
        ([0, 0, 0], (0, 0, 0)),
        ([128, 64, 32], (10, 191, 128)),
        ([255, 0, 128], (165, 255, 255)),
    ];
    for (rgb, hsv) in cases {
        assert_eq!(rgb_to_hsv(rgb), hsv, "{rgb:?}");
    }
}

#[test]
fn hsv_ranges_parse_check_and_wrap_through_zero() {
    let red: HsvRange = "170,10,100,50".parse().unwrap();
    assert_eq!(red, HsvRange::default());
    assert_eq!(red.to_string(), "170,10,100,50");
    for h in [170, 179, 0, 5, 10] {
        assert!(red.contains((h, 200, 200)), "h={h}");
    }
    for h in [11, 90, 169] {
        assert!(!red.contains((h, 200, 200)), "h={h}");
    }
    assert!(!red.contains((0, 99, 200)) && !red.contains((0, 200, 49)));
    let green: HsvRange = "40,80,50,50".parse().unwrap();
    assert!(green.contains((60, 255, 255)) && !green.contains((0, 255, 255)));
    for (text, problem) in [
        ("170,10,100", "3 values"),
        ("190,10,100,50", "H_MIN 190"),
        ("170,10,300,50", "S_MIN \"300\""),
        ("a,10,100,50", "H_MIN \"a\""),
    ] {
        let e = text.parse::<HsvRange>().unwrap_err().to_string();
        assert!(e.contains(problem) && e.contains("H_MIN,H_MAX,S_MIN,V_MIN"), "{text}: {e}");
    }
}

#[test]
fn the_detector_opening_drops_specks_and_keeps_blobs_on_every_backend() {
    let mut image = RgbImage::from_pixel(40, 30, Rgb([90, 140, 200]));
    for y in 5..20 {
        for x in 8..22 {
            image.put_pixel(x, y, Rgb([200, 20, 30]));
        }
    }
    // A red speck.
    image.put_pixel(33, 25, Rgb([220, 10, 10]));
    let detector = HsvDetector::default();
    assert_eq!(detector.threshold(&image).count(), 14 * 15 + 1);
    let mut masks = Vec::new();
    for choice in choices() {
        let backends = choice.backends().unwrap();
        let mask = detector.detect(&image, backends.contours.as_ref()).unwrap();
        assert!(!mask[25 * 40 + 33], "{choice:?}: the speck survives");
        assert!(mask[12 * 40 + 15], "{choice:?}: the blob's centre is lost");
        // Opening keeps a square's inside and edges but rounds its corners.
        let count = mask.iter().filter(|m| **m).count();
        assert!((14 * 15 - 8..=14 * 15).contains(&count), "{choice:?}: {count}");
        masks.push(mask);
    }
    assert!(masks.windows(2).all(|w| w[0] == w[1]), "backends disagree");
    let no_opening = HsvDetector { opening: 0, ..detector };
    let pure = BackendChoice::Pure.backends().unwrap();
    assert_eq!(no_opening.detect(&image, pure.contours.as_ref()).unwrap().iter().filter(|m| **m).count(), 211);
}

#[test]
fn rendered_colour_finds_the_target_with_the_detector() {
    let sim = SimScene::load(test_scene("open"), Backends::default().ray_casters).unwrap();
    let obs = sim.render(&view(60.0, 0.0)).unwrap();
    let color = color_image(&obs.frame, &obs.ids, sim.target_id()).unwrap();
    // Colours: the target red, the worksurface grey, the background black, shading on.
    assert_eq!(base_color(sim.target_id(), sim.target_id()), TARGET_RGB);
    assert_eq!(base_color(NO_HIT, sim.target_id()), [0, 0, 0]);
    let target_px: Vec<[u8; 3]> =
        obs.ids.iter().zip(color.pixels()).filter(|(id, _)| **id == sim.target_id()).map(|(_, p)| p.0).collect();
    let lightest = target_px.iter().map(|p| p[0]).max().unwrap();
    let darkest = target_px.iter().map(|p| p[0]).min().unwrap();
    assert!(lightest > 180 && darkest < 150, "no shading: red in [{darkest}, {lightest}]");
    let env = obs.ids.iter().position(|&id| id == ENVIRONMENT_ID).unwrap();
    let (_, s, _) = rgb_to_hsv(color.get_pixel((env % 640) as u32, (env / 640) as u32).0);
    assert!(s < 60, "worksurface saturation {s}");
    // No clutter colour passes for red.
    for id in 1..64 {
        if id != sim.target_id() {
            assert!(!HsvRange::default().contains(rgb_to_hsv(base_color(id, sim.target_id()))), "id {id}");
        }
    }
    for choice in choices() {
        let backends = choice.backends().unwrap();
        let mask = HsvDetector::default().detect(&color, backends.contours.as_ref()).unwrap();
        let truth = &obs.frame.target_mask;
        let both = mask.iter().zip(truth).filter(|(a, b)| **a && **b).count();
        let either = mask.iter().zip(truth).filter(|(a, b)| **a || **b).count();
        assert!(both as f64 / either as f64 > 0.97, "{choice:?}: IoU {both}/{either}");
    }
}

// ---------------------------------------------------------------- frame folders through `avplug plan`

#[cfg(feature = "cli")]
fn plan_json(recording: &Path, extra: &[&str]) -> serde_json::Value {
    plan_recording_json(recording, extra)
}

#[cfg(feature = "cli")]
#[test]
fn colour_only_frames_with_nan_holes_plan_like_masked_frames() {
    let dir = tempfile::tempdir().unwrap();
    let masked = dir.path().join("masked");
    let open = test_scene("open");
    render_frame(&open, "60,0", &masked.join("000"));
    assert!(masked.join("000").join("color.png").exists());
    let with_mask = plan_json(&masked, &[]);
    // The robot's version: no mask, float64 depth with NaN for no return.
    let robot = dir.path().join("robot").join("000");
    std::fs::create_dir_all(&robot).unwrap();
    for f in ["camera.json", "color.png"] {
        std::fs::copy(masked.join("000").join(f), robot.join(f)).unwrap();
    }
    let read = read_recorded_frame(masked.join("000")).unwrap();
    let nan_depth: Vec<f64> =
        read.depth.depth.iter().map(|&d| if d == 0.0 { f64::NAN } else { f64::from(d) }).collect();
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    let mut header = "{'descr': '<f8', 'fortran_order': False, 'shape': (480, 640), }".to_string();
    header.push_str(&" ".repeat(64 - (10 + header.len() + 1) % 64));
    header.push('\n');
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend(nan_depth.iter().flat_map(|v| v.to_le_bytes()));
    std::fs::write(robot.join("depth.npy"), bytes).unwrap();
    let from_robot = plan_json(&dir.path().join("robot"), &[]);
    let (a, b) = (&with_mask["records"][0], &from_robot["records"][0]);
    assert_eq!(a["mask_source"], "mask");
    assert_eq!(b["mask_source"], "hsv");
    let holes = read.depth.no_return_pixels() as u64;
    assert!(holes > 1000);
    assert_eq!(a["invalid_depth_pixels"].as_u64(), Some(holes));
    assert_eq!(b["invalid_depth_pixels"].as_u64(), Some(holes));
    let (ta, tb) = (a["target_pixels"].as_u64().unwrap(), b["target_pixels"].as_u64().unwrap());
    assert!(ta > 1000 && ta.abs_diff(tb) < ta / 50, "{ta} vs {tb}");
    assert_eq!(b["plan"]["reasons"]["branch"], "grasp");
    assert_eq!(with_mask["decision"]["kind"], "grasp");
    assert_eq!(from_robot["decision"]["kind"], "grasp");
    let (qa, qb) = (&with_mask["decision"]["grasp"], &from_robot["decision"]["grasp"]);
    assert!((qa["quality"].as_f64().unwrap() - qb["quality"].as_f64().unwrap()).abs() < 0.02, "{qa} vs {qb}");
    assert_eq!(from_robot["max_range_m"].as_f64(), Some(1.2), "the view sphere's diameter");
    // A detector range that excludes red finds no target: the planner searches.
    let green = plan_json(&dir.path().join("robot"), &["--target-hsv", "40,80,200,40"]);
    assert_eq!(green["records"][0]["target_pixels"], 0);
    assert_eq!(green["records"][0]["plan"]["reasons"]["branch"], "hidden-target");
    // The text report says where the mask came from.
    let o = avplug(&["plan", dir.path().join("robot").to_str().unwrap(), "--backends", "pure"]);
    let text = ok(&o);
    assert!(text.contains("(HSV detector)") && text.contains(&format!("{holes} px without depth")), "{text}");
}

#[cfg(feature = "cli")]
#[test]
fn frames_without_mask_or_colour_and_bad_options_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("000");
    write_frame(&frame, &small_frame(), DepthFormats::default()).unwrap();
    std::fs::remove_file(frame.join("mask.png")).unwrap();
    let d = dir.path().to_str().unwrap();
    let e = fails(&avplug(&["plan", d, "--backends", "pure"]));
    assert!(e.contains("000") && e.contains("neither a target mask nor a colour image"), "{e}");
    RgbImage::new(5, 3).save(frame.join("color.png")).unwrap();
    let e = fails(&avplug(&["plan", d, "--backends", "pure"]));
    assert!(e.contains("color.png") && e.contains("5x3") && e.contains("4x3"), "{e}");
    image::GrayImage::new(4, 3).save(frame.join("color.png")).unwrap();
    let e = fails(&avplug(&["plan", d, "--backends", "pure"]));
    assert!(e.contains("color.png") && e.contains("needs colour"), "{e}");
    let e = fails(&avplug(&["plan", d, "--target-hsv", "200,10,100,50"]));
    assert!(e.contains("--target-hsv") && e.contains("H_MIN 200"), "{e}");
    let e = fails(&avplug(&["plan", d, "--max-range=-1"]));
    assert!(e.contains("--max-range"), "{e}");
    let e = fails(&avplug(&["plan", d, "--frames", "3..1"]));
    assert!(e.contains("3..1") && e.contains("empty"), "{e}");
    let e = fails(&avplug(&["plan", d, "--frames", "5.."]));
    assert!(e.contains("selects none of the 1 frames"), "{e}");
}

#[test]
fn frame_selections_pick_ranges_and_strides() {
    let items: Vec<usize> = (0..10).collect();
    assert_eq!(FrameSelection::parse("2..8", 3).unwrap().select(items.clone()).unwrap(), [2, 5]);
    assert_eq!(FrameSelection::parse("7..", 1).unwrap().select(items.clone()).unwrap(), [7, 8, 9]);
    assert_eq!(FrameSelection::parse("..2", 1).unwrap().select(items.clone()).unwrap(), [0, 1]);
    assert_eq!(FrameSelection::parse("8..20", 1).unwrap().select(items.clone()).unwrap(), [8, 9]);
    assert_eq!(FrameSelection { every: 4, ..FrameSelection::default() }.select(items).unwrap(), [0, 4, 8]);
    assert!(FrameSelection::parse("2-8", 1).unwrap_err().to_string().contains("A..B"));
    assert!(FrameSelection::parse("1..3", 0).unwrap_err().to_string().contains("--every"));
}

// ---------------------------------------------------------------- TUM RGB-D

#[test]
fn tum_association_is_greedy_closest_first_within_20_ms() {
    let depth = [1.000, 1.033, 1.066, 1.500];
    let rgb = [0.990, 1.030, 1.045, 1.070, 1.530];
    // 1.033 takes 1.030 (3 ms) before 1.066 can; 1.066 takes 1.070; 1.000
    // takes 0.990; 1.500 has nothing within 20 ms.
    assert_eq!(associate(&depth, &rgb, 0.02), [(0, 0), (1, 1), (2, 3)]);
    // Closest first: 1.045 is 12 ms from 1.033 but 21 ms from 1.066.
    assert_eq!(associate(&[1.033, 1.066], &[1.045], 0.02), [(0, 0)]);
}

#[test]
fn tum_poses_are_interpolated_with_slerp_only_between_close_samples() {
    let a = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.0), UnitQuaternion::identity());
    let b = Isometry3::from_parts(
        Translation3::new(1.0, 2.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4),
    );
    let samples = [(10.0, a), (10.01, b)];
    let mid = interpolate_pose(&samples, 10.0025, 0.02).unwrap();
    assert!((mid.translation.vector - Vector3::new(0.25, 0.5, 0.0)).norm() < 1e-9);
    assert!((mid.rotation.angle() - 0.1).abs() < 1e-9, "{}", mid.rotation.angle());
    assert_eq!(interpolate_pose(&samples, 10.01, 0.02), Some(b));
    assert_eq!(interpolate_pose(&samples, 9.99, 0.02), None, "before the ground truth");
    assert_eq!(interpolate_pose(&samples, 10.02, 0.02), None, "after it");
    let gap = [(10.0, a), (10.1, b)];
    assert_eq!(interpolate_pose(&gap, 10.05, 0.02), None, "a tracking gap");
}

/// `q` as TUM's `qx qy qz qw`.
#[cfg(feature = "cli")]
fn tum_quaternion(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", q.i, q.j, q.k, q.w)
}

/// A TUM sequence of the open scene's frames from `views`, plus the same
/// frames as frame folders (depth in 5000 units per metre, colour, no mask).
#[cfg(feature = "cli")]
fn write_tum(dir: &Path, views: &[(f64, f64)]) -> std::path::PathBuf {
    let sim = SimScene::load(test_scene("open"), Backends::default().ray_casters).unwrap();
    let folders = dir.join("folders");
    let tum = dir.join("tum");
    std::fs::create_dir_all(tum.join("rgb")).unwrap();
    std::fs::create_dir_all(tum.join("depth")).unwrap();
    let (mut rgb_txt, mut depth_txt) = ("# color images\n".to_string(), "# depth maps\n".to_string());
    let mut gt = "# timestamp tx ty tz qx qy qz qw\n".to_string();
    for (k, &(polar, azimuth)) in views.iter().enumerate() {
        let obs = sim.render(&view(polar, azimuth)).unwrap();
        let color = color_image(&obs.frame, &obs.ids, sim.target_id()).unwrap();
        let units: Vec<u16> = obs.depth.depth.iter().map(|d| (f64::from(*d) * 5000.0).round() as u16).collect();
        let t = 1305031102.0 + k as f64;
        let (tc, td) = (format!("{:.6}", t + 0.011), format!("{t:.6}"));
        color.save(tum.join(format!("rgb/{tc}.png"))).unwrap();
        write_png16(&tum.join(format!("depth/{td}.png")), 640, 480, units.clone()).unwrap();
        rgb_txt += &format!("{tc} rgb/{tc}.png\n");
        depth_txt += &format!("{td} depth/{td}.png\n");
        let pose = obs.frame.world_from_camera;
        let p = pose.translation.vector;
        for dt in [-0.004, 0.006] {
            gt += &format!("{:.4} {} {} {} {}\n", t + dt, p.x, p.y, p.z, tum_quaternion(&pose.rotation));
        }
        let folder = folders.join(format!("{k:03}"));
        write_frame(&folder, &obs.frame, DepthFormats { png: true, npy: false }).unwrap();
        std::fs::remove_file(folder.join("mask.png")).unwrap();
        write_png16(&folder.join("depth.png"), 640, 480, units).unwrap();
        set_camera_key(&folder, "depth_scale", 5000.0.into());
        color.save(folder.join("color.png")).unwrap();
    }
    // A depth image with no colour image within 20 ms, and one after the ground truth.
    for t in ["1305031102.500000", "1305031190.000000"] {
        write_png16(&tum.join(format!("depth/{t}.png")), 640, 480, vec![0; 640 * 480]).unwrap();
        depth_txt += &format!("{t} depth/{t}.png\n");
    }
    rgb_txt += "1305031102.530000 rgb/missing.png\n1305031190.000000 rgb/late.png\n";
    std::fs::write(tum.join("rgb.txt"), rgb_txt).unwrap();
    std::fs::write(tum.join("depth.txt"), depth_txt).unwrap();
    std::fs::write(tum.join("groundtruth.txt"), gt).unwrap();
    let i = sim.scene().environment.intrinsics;
    let cam = serde_json::json!({"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy});
    std::fs::write(tum.join("camera.json"), cam.to_string()).unwrap();
    tum
}

#[cfg(feature = "cli")]
#[test]
fn a_tum_sequence_plans_like_its_frame_folders() {
    let dir = tempfile::tempdir().unwrap();
    let tum = write_tum(dir.path(), &[(75.0, 60.0), (60.0, 0.0)]);
    let from_tum = plan_json(&tum, &[]);
    assert_eq!(from_tum["recording"], "tum");
    let a = &from_tum["association"];
    assert_eq!((a["depth_images"].as_u64(), a["without_color"].as_u64()), (Some(4), Some(1)), "{a}");
    assert_eq!((a["without_pose"].as_u64(), a["associated"].as_u64()), (Some(1), Some(2)), "{a}");
    let records = from_tum["records"].as_array().unwrap();
    assert_eq!(records.len(), 2);
    assert!(records[0]["frame"].as_str().unwrap().ends_with("1305031102.000000.png"));
    assert_eq!(records[1]["stamp"].as_f64(), Some(1305031103.0));
    assert!(records.iter().all(|r| r["mask_source"] == "hsv"));
    let from_folders = plan_json(&dir.path().join("folders"), &[]);
    assert_eq!(from_folders["recording"], "frames");
    assert_eq!(frame_outcomes(&from_tum), frame_outcomes(&from_folders));
    assert_json_close(&from_tum["decision"], &from_folders["decision"], 1e-9, "decision");
    assert_eq!(from_tum["decision"]["kind"], "grasp", "{}", from_tum["decision"]);
    // --frames and --every pick frames of the associated list.
    let first = plan_json(&tum, &["--frames", "0..1"]);
    assert_eq!(first["records"].as_array().unwrap().len(), 1);
    let strided = plan_json(&tum, &["--every", "2"]);
    assert_eq!(strided["records"][0]["frame"], records[0]["frame"]);
    assert_eq!(strided["records"].as_array().unwrap().len(), 1);
    // The text report counts the association.
    let text = ok(&avplug(&["plan", tum.to_str().unwrap(), "--backends", "pure"]));
    assert!(
        text.contains("4 depth images, 1 without colour within 20 ms, 1 without ground truth; 2 associated"),
        "{text}"
    );
}

#[cfg(feature = "cli")]
#[test]
fn tum_sequences_need_intrinsics_and_well_formed_lists() {
    let dir = tempfile::tempdir().unwrap();
    let tum = write_tum(dir.path(), &[(60.0, 0.0)]);
    let t = tum.to_str().unwrap();
    std::fs::remove_file(tum.join("camera.json")).unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("--intrinsics FX,FY,CX,CY"), "{e}");
    // --intrinsics stands in for camera.json.
    let plan = plan_json(&tum, &["--intrinsics", "525,525,319.5,239.5"]);
    assert_eq!(plan["records"].as_array().unwrap().len(), 1);
    let e = fails(&avplug(&["plan", t, "--intrinsics", "525,525,319.5"]));
    assert!(e.contains("--intrinsics"), "{e}");
    std::fs::write(tum.join("camera.json"), r#"{"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "depth_scale": 0}"#)
        .unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("camera.json") && e.contains("depth_scale"), "{e}");
    std::fs::write(tum.join("camera.json"), r#"{"fx": 525, "fy": 525, "cx": 319.5}"#).unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("camera.json") && e.contains("only some of fx, fy, cx, cy"), "{e}");
    std::fs::write(tum.join("camera.json"), r#"{"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5}"#).unwrap();
    let gt = tum.join("groundtruth.txt");
    std::fs::write(&gt, "1305031102.0 0 0 0.6 0 0 0\n").unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("groundtruth.txt") && e.contains("line 1") && e.contains("7 fields"), "{e}");
    std::fs::write(&gt, "1305031102.0 0 0 x 0 0 0 1\n").unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("groundtruth.txt") && e.contains("\"x\""), "{e}");
    // Ground truth far from every frame: nothing to plan on, and why.
    std::fs::write(&gt, "1.0 0 0 0.6 0 0 0 1\n").unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("no frame has a colour image") && e.contains("2 without pose"), "{e}");
    std::fs::remove_file(tum.join("rgb.txt")).unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("rgb.txt"), "{e}");
}

#[cfg(feature = "cli")]
#[test]
fn colour_images_at_a_multiple_of_their_depth_are_resampled_and_others_refused() {
    let dir = tempfile::tempdir().unwrap();
    let tum = write_tum(dir.path(), &[(60.0, 0.0)]);
    let rgb = std::fs::read_to_string(tum.join("rgb.txt")).unwrap();
    let first = rgb.lines().nth(1).unwrap().split_whitespace().nth(1).unwrap().to_string();
    let original = plan_json(&tum, &[]);
    // Twice the depth's resolution (each pixel a 2x2 block): averaged back.
    let color = image::open(tum.join(&first)).unwrap().to_rgb8();
    let doubled = RgbImage::from_fn(1280, 960, |x, y| *color.get_pixel(x / 2, y / 2));
    doubled.save(tum.join(&first)).unwrap();
    let plan = plan_json(&tum, &[]);
    let record = &plan["records"][0];
    assert_eq!(record["target_pixels"], original["records"][0]["target_pixels"]);
    let adjustments = record["adjustments"].to_string();
    assert!(adjustments.contains("1280x960 averaged 2x2 to the depth's 640x480"), "{adjustments}");
    RgbImage::new(320, 240).save(tum.join(&first)).unwrap();
    let plan = plan_json(&tum, &[]);
    assert!(plan["records"][0]["adjustments"].to_string().contains("repeated 2x2"), "{}", plan["records"][0]);
    // Another aspect is another field of view: refused with the reason.
    RgbImage::new(320, 200).save(tum.join(&first)).unwrap();
    let e = fails(&avplug(&["plan", tum.to_str().unwrap(), "--backends", "pure"]));
    assert!(e.contains(&first) && e.contains("320x200") && e.contains("640x480") && e.contains("register"), "{e}");
}

#[cfg(feature = "cli")]
#[test]
fn rollouts_can_see_the_target_through_the_detector() {
    let open = test_scene("open");
    let rollout = |extra: &[&str]| {
        let mut args = vec!["rollout", open.as_str(), "--initial", "60,0", "--backends", "pure"];
        args.extend_from_slice(extra);
        ok(&avplug(&args))
    };
    // The log's first step: "step   0 view (...) deg | target px   3198 | ...".
    let pixels = |log: &str| -> u64 {
        let step = log.lines().find(|l| l.starts_with("step   0")).expect("step 0");
        step.split("target px").nth(1).unwrap().split('|').next().unwrap().trim().parse().unwrap()
    };
    let truth = rollout(&[]);
    let hsv = rollout(&["--target-detector", "hsv"]);
    let (t, h) = (pixels(&truth), pixels(&hsv));
    assert!(t > 1000 && t.abs_diff(h) < t / 50, "true mask {t} px, detector {h} px");
    assert!(truth.contains("SUCCESS") && hsv.contains("SUCCESS"), "{truth}\n{hsv}");
    let e = fails(&avplug(&["rollout", open.as_str(), "--target-detector", "hsv", "--target-hsv", "1,2,3"]));
    assert!(e.contains("--target-hsv"), "{e}");
}

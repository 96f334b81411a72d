//! Real sensors' and tools' conventions, each written here as that tool lays
//! it out: tracked poses a little off orthonormal, (H, W, 1) and uint16
//! depth arrays, colour at a multiple of the depth's resolution and in JPEG,
//! the 65535 "no return" sentinel, one camera.json policy for every reader,
//! TUM folders without ground truth; and what every record says about a
//! frame that is misconfigured (diagnostics, warnings, dropped grasps) and
//! the fitted worksurface that fixes the commonest case.

use std::path::Path;

use avplug::geometry::pose::{check_rigid, isometry_of_rows, rows_of_isometry, ROTATION_TOLERANCE};
use avplug::planner::placement::{fit_worksurface, FitCentre, PlaneFitParams};
#[cfg(feature = "cli")]
use avplug::sensor::frames::write_png16;
use avplug::sensor::frames::{read_recorded_frame, write_frame, DepthFormats};
use avplug::sensor::resample::{fit_color, fit_mask, GridFit};
use avplug::sensor::{DepthImage, Frame, Intrinsics};
use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok, plan_recording_json, render_frame};
use crate::support::{test_scene, view};

fn small_frame() -> Frame {
    let intrinsics = Intrinsics { width: 4, height: 2, fx: 10.0, fy: 10.0, cx: 1.5, cy: 0.5 };
    let depth = vec![0.5, 0.6, 0.0, 0.8, 0.9, 1.0, 1.1, 1.2];
    let target_mask = depth.iter().map(|d| *d > 1.0).collect();
    let world_from_camera = view(60.0, 20.0).pose().unwrap();
    Frame { intrinsics, world_from_camera, depth: DepthImage { width: 4, height: 2, depth }, target_mask }
}

fn edit_camera(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join("camera.json");
    let mut cam: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut cam);
    std::fs::write(&path, serde_json::to_string(&cam).unwrap()).unwrap();
}

/// `rows` with its rotation block scaled and sheared by `by` (a tracker's drift).
fn perturbed(rows: [[f64; 4]; 4], by: f64) -> [[f64; 4]; 4] {
    let mut m = rows;
    m[0][0] *= 1.0 + by;
    m[0][1] += by;
    m[2][1] -= by;
    m[1][2] += 0.5 * by;
    m
}

fn deviation(pose: &Isometry3<f64>) -> f64 {
    let r = pose.rotation.to_rotation_matrix().into_inner();
    (r.transpose() * r - Matrix3::identity()).abs().max()
}

#[test]
fn tracked_rotations_are_reorthonormalised_within_the_tolerance_and_refused_beyond() {
    let exact = rows_of_isometry(&view(55.0, -30.0).pose().unwrap());
    let drifted = perturbed(exact, 1e-4);
    let err = check_rigid(&drifted).unwrap();
    assert!(err > 1e-5 && err < 1e-3, "{err}");
    let pose = isometry_of_rows(&drifted);
    assert!(deviation(&pose) < 1e-12);
    // The nearest rotation is within the drift of the true one.
    let truth = isometry_of_rows(&exact);
    assert!(pose.rotation.angle_to(&truth.rotation) < 1e-3, "{}", pose.rotation.angle_to(&truth.rotation));
    // A scale or shear of several percent is not a rotation.
    let e = check_rigid(&perturbed(exact, 5.0 * ROTATION_TOLERANCE)).unwrap_err().to_string();
    assert!(e.contains("not a rotation") && e.contains("re-orthonormalised"), "{e}");
    let mut mirrored = exact;
    for row in mirrored.iter_mut().take(3) {
        row[0] = -row[0];
    }
    assert!(check_rigid(&mirrored).unwrap_err().to_string().contains("det"), "a reflection is refused");

    // In a frame folder the repair is reported.
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    let rows = rows_of_isometry(&frame.world_from_camera);
    edit_camera(dir.path(), |cam| cam["T_world_camera"] = serde_json::json!(perturbed(rows, 1e-4)));
    let read = read_recorded_frame(dir.path()).unwrap();
    assert!(deviation(&read.world_from_camera) < 1e-12);
    let said = read.adjustments.join(" | ");
    assert!(said.contains("T_world_camera's rotation re-orthonormalised"), "{said}");
    edit_camera(dir.path(), |cam| cam["T_world_camera"] = serde_json::json!(perturbed(rows, 0.05)));
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("camera.json") && e.contains("T_world_camera") && e.contains("not a rotation"), "{e}");
    // Printed to six digits: no repair to report.
    let rounded = rows.map(|r| r.map(|v| (v * 1e6).round() / 1e6));
    edit_camera(dir.path(), |cam| cam["T_world_camera"] = serde_json::json!(rounded));
    assert!(read_recorded_frame(dir.path()).unwrap().adjustments.is_empty());
}

/// A `.npy` (format 1.0) of `descr` and `shape` holding `data`.
fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    crate::sensor::npy_bytes(descr, false, shape, data, false)
}

#[test]
fn depth_arrays_of_other_tools_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    let metres = frame.depth.depth.clone();
    // perception's DepthImage.save: float32 of shape (H, W, 1).
    let f4: Vec<u8> = metres.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(dir.path().join("depth.npy"), npy("<f4", "(2, 4, 1)", &f4)).unwrap();
    let read = read_recorded_frame(dir.path()).unwrap();
    assert_eq!(read.depth.depth, metres);
    assert!(read.adjustments.join(" ").contains("shape (2, 4, 1) read as (2, 4)"), "{:?}", read.adjustments);
    // uint16 millimetres, with the sentinel of a driver's "too far".
    let mut mm: Vec<u16> = metres.iter().map(|d| (f64::from(*d) * 1000.0).round() as u16).collect();
    mm[3] = u16::MAX;
    let u2: Vec<u8> = mm.iter().flat_map(|v| v.to_be_bytes()).collect();
    std::fs::write(dir.path().join("depth.npy"), npy(">u2", "(2, 4)", &u2)).unwrap();
    let read = read_recorded_frame(dir.path()).unwrap();
    assert_eq!((read.invalid_depth_pixels, read.sentinel_depth_pixels), (2, 1));
    assert_eq!(read.depth.depth[3], 0.0);
    assert!((read.depth.depth[7] - 1.2).abs() < 1e-6);
    // Channels beyond one are not depth.
    std::fs::write(dir.path().join("depth.npy"), npy("<f4", "(2, 2, 2)", &f4)).unwrap();
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("depth.npy") && e.contains("(height, width, 1)"), "{e}");
}

#[test]
fn images_at_an_exact_multiple_of_the_depth_grid_are_brought_to_it() {
    assert_eq!(GridFit::of((1280, 960), (640, 480)), Some(GridFit::Down(2)));
    assert_eq!(GridFit::of((320, 240), (640, 480)), Some(GridFit::Up(2)));
    assert_eq!(GridFit::of((640, 480), (640, 480)), Some(GridFit::Same));
    // 1280x720 colour over 640x480 depth is another field of view.
    assert_eq!(GridFit::of((1280, 720), (640, 480)), None);
    assert_eq!(GridFit::of((1300, 960), (640, 480)), None);
    let fine = RgbImage::from_fn(4, 2, |x, _| if x < 2 { Rgb([200, 10, 0]) } else { Rgb([0, 0, 100]) });
    let coarse = fit_color(&fine, GridFit::Down(2), (2, 1));
    assert_eq!(coarse.as_raw(), &vec![200, 10, 0, 0, 0, 100]);
    let mixed = RgbImage::from_fn(2, 2, |x, y| if (x + y) % 2 == 0 { Rgb([100, 100, 100]) } else { Rgb([0, 0, 0]) });
    assert_eq!(fit_color(&mixed, GridFit::Down(2), (1, 1)).as_raw(), &vec![50, 50, 50]);
    let back = fit_color(&coarse, GridFit::Up(2), (4, 2));
    assert_eq!(back, fine);
    // A mask block is target when at least half of it is.
    let mask = [true, true, false, false, true, false, false, false];
    assert_eq!(fit_mask(&mask, (4, 2), GridFit::Down(2), (2, 1)), vec![true, false]);
    assert_eq!(
        fit_mask(&[true, false], (2, 1), GridFit::Up(2), (4, 2)),
        vec![true, true, false, false, true, true, false, false]
    );
}

#[test]
fn frame_folders_read_jpeg_and_large_colour_and_masks() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    let red = RgbImage::from_pixel(8, 4, Rgb([220, 20, 20]));
    red.save(dir.path().join("color.jpg")).unwrap();
    let read = read_recorded_frame(dir.path()).unwrap();
    let color = read.color.as_ref().unwrap();
    assert_eq!(color.dimensions(), (4, 2));
    // JPEG is lossy: red stays red.
    let p = color.get_pixel(1, 1).0;
    assert!(p[0] > 180 && p[1] < 60 && p[2] < 60, "{p:?}");
    assert!(read.adjustments.iter().any(|a| a.contains("color.jpg 8x4 averaged 2x2")), "{:?}", read.adjustments);
    red.save(dir.path().join("color.png")).unwrap();
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("both color.png and color.jpg"), "{e}");
    std::fs::remove_file(dir.path().join("color.png")).unwrap();
    // A greyscale "colour" image has no hue for the detector.
    image::GrayImage::new(4, 2).save(dir.path().join("color.jpg")).unwrap();
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("color.jpg") && e.contains("needs colour"), "{e}");
    std::fs::remove_file(dir.path().join("color.jpg")).unwrap();
    // A mask at the colour camera's doubled resolution.
    let mask = image::GrayImage::from_fn(8, 4, |x, _| image::Luma([if x >= 6 { 255 } else { 0 }]));
    mask.save(dir.path().join("mask.png")).unwrap();
    let read = read_recorded_frame(dir.path()).unwrap();
    assert_eq!(read.mask.unwrap(), vec![false, false, false, true, false, false, false, true]);
}

#[test]
fn camera_files_follow_one_policy() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats { png: true, npy: false }).unwrap();
    // K instead of fx, fy, cx, cy; an unknown key and another reader's key are reported.
    edit_camera(dir.path(), |cam| {
        let o = cam.as_object_mut().unwrap();
        for k in ["fx", "fy", "cx", "cy"] {
            o.remove(k);
        }
        o.insert("K".into(), serde_json::json!([[10.0, 0.0, 1.5], [0.0, 10.0, 0.5], [0.0, 0.0, 1.0]]));
        o.insert("serial".into(), "A123".into());
        o.insert("T_world_groundtruth".into(), serde_json::json!(rows_of_isometry(&Isometry3::identity())));
    });
    let read = read_recorded_frame(dir.path()).unwrap();
    assert_eq!(read.intrinsics, frame.intrinsics);
    let said = read.adjustments.join(" ");
    assert!(said.contains("serial unknown") && said.contains("T_world_groundtruth not used here"), "{said}");
    edit_camera(dir.path(), |cam| cam["fx"] = 11.0.into());
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("only some of fx, fy, cx, cy"), "{e}");
    edit_camera(dir.path(), |cam| {
        for (k, v) in [("fx", 11.0), ("fy", 10.0), ("cx", 1.5), ("cy", 0.5)] {
            cam[k] = v.into();
        }
    });
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("disagree with K"), "{e}");
    edit_camera(dir.path(), |cam| {
        cam["fx"] = 10.0.into();
        cam["depth_scale"] = 0.001.into();
    });
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("metres per unit") && e.contains("1000"), "{e}");
    // A byte-order mark, as some Windows tools write, is skipped.
    edit_camera(dir.path(), |cam| cam["depth_scale"] = 1000.0.into());
    let path = dir.path().join("camera.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("\u{feff}{text}")).unwrap();
    read_recorded_frame(dir.path()).unwrap();
    std::fs::remove_file(&path).unwrap();
    let e = read_recorded_frame(dir.path()).unwrap_err().to_string();
    assert!(e.contains("has no camera.json"), "{e}");
}

#[test]
fn the_worksurface_is_fitted_to_a_frame_whose_world_is_elsewhere() {
    use avplug::backends::Backends;
    use avplug::scene::SimScene;
    let sim = SimScene::load(test_scene("open"), Backends::default().ray_casters).unwrap();
    let obs = sim.render(&view(60.0, 0.0)).unwrap();
    // The recording's world: a robot base 0.4 m away, turned 100 deg, 0.7 m below.
    let recording_from_world = Isometry3::from_parts(
        Translation3::new(0.4, -0.1, 0.7),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 100f64.to_radians()),
    );
    let mut frame = obs.frame.clone();
    frame.world_from_camera = recording_from_world * frame.world_from_camera;
    let fit = fit_worksurface(&frame, &PlaneFitParams::default(), 0).unwrap();
    assert_eq!(fit.centred_on, FitCentre::Target);
    let n = Vector3::from(fit.normal);
    assert!((n - recording_from_world * Vector3::z()).norm() < 1e-3, "{n}");
    // The centre lies on the table below the target's visible centroid.
    let centre = recording_from_world.inverse() * fit.recording_from_world() * nalgebra::Point3::origin();
    let target = obs.frame.target_points().unwrap();
    let c = target.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / target.len() as f64;
    assert!(centre.z.abs() < 2e-3 && (centre.coords.xy() - c.xy()).norm() < 1e-3, "{centre} vs {c}");
    assert!(
        (fit.camera_distance_m - (obs.frame.world_from_camera.translation.vector - centre.coords).norm()).abs() < 1e-9
    );
    assert!(fit.inliers * 2 > fit.points && fit.rms_m < 2e-3, "{fit:?}");
    // Hidden target: centred where the optical axis meets the table.
    let mut hidden = frame.clone();
    hidden.target_mask.iter_mut().for_each(|m| *m = false);
    let fit = fit_worksurface(&hidden, &PlaneFitParams::default(), 0).unwrap();
    assert_eq!(fit.centred_on, FitCentre::OpticalAxis);
    let centre = recording_from_world.inverse() * fit.recording_from_world() * nalgebra::Point3::origin();
    assert!(centre.coords.norm() < 5e-3, "the view looks at the origin: {centre}");
    // Nothing to fit.
    let mut empty = frame;
    empty.depth.depth.iter_mut().for_each(|d| *d = 0.0);
    let e = fit_worksurface(&empty, &PlaneFitParams::default(), 0).unwrap_err().to_string();
    assert!(e.contains("returns") && e.contains("--worksurface given"), "{e}");
}

/// A rendered frame of the open scene in `dir/000`.
#[cfg(feature = "cli")]
fn open_frame(dir: &Path) -> std::path::PathBuf {
    let frames = dir.join("frames");
    render_frame(&test_scene("open"), "60,0", &frames.join("000"));
    frames
}

#[cfg(feature = "cli")]
#[test]
fn no_return_sentinels_are_counted_and_configurable() {
    let dir = tempfile::tempdir().unwrap();
    let frames = open_frame(dir.path());
    let f = frames.join("000");
    std::fs::remove_file(f.join("depth.npy")).unwrap();
    let img = image::open(f.join("depth.png")).unwrap().to_luma16();
    let (w, h) = img.dimensions();
    // The driver writes 65535 where it has no return.
    let units: Vec<u16> = img.into_raw().into_iter().map(|u| if u == 0 { u16::MAX } else { u }).collect();
    let holes = units.iter().filter(|&&u| u == u16::MAX).count() as u64;
    write_png16(&f.join("depth.png"), w, h, units).unwrap();
    let plan = plan_recording_json(&frames, &[]);
    let r = &plan["records"][0];
    assert_eq!(r["invalid_depth_pixels"].as_u64(), Some(holes));
    assert_eq!(r["diagnostics"]["sentinel_pixels"].as_u64(), Some(holes));
    assert_eq!(r["diagnostics"]["returns"].as_u64(), Some(u64::from(w * h) - holes));
    assert_eq!(plan["decision"]["kind"], "grasp");
    // Taken as 65.5 m returns, they lie beyond range and carve free space.
    let plan = plan_recording_json(&frames, &["--depth-no-return", "none"]);
    let d = &plan["records"][0]["diagnostics"];
    assert!(d["beyond_range"].as_u64().unwrap() >= holes, "{d}");
    assert_eq!(plan["records"][0]["invalid_depth_pixels"].as_u64(), Some(0));
    let e = fails(&avplug(&["plan", frames.to_str().unwrap(), "--depth-no-return", "70000"]));
    assert!(e.contains("--depth-no-return") && e.contains("16-bit"), "{e}");
}

#[cfg(feature = "cli")]
#[test]
fn records_explain_a_misplaced_world_and_the_fitted_worksurface_fixes_it() {
    let dir = tempfile::tempdir().unwrap();
    let frames = open_frame(dir.path());
    let good = plan_recording_json(&frames, &[]);
    assert_eq!(good["records"][0]["warnings"], serde_json::json!([]));
    assert_eq!(good["worksurface"]["placement"], "given");
    // Calibrated to a robot base: the world origin 0.36 m from the table's
    // centre and 0.5 m below it.
    let shift = Isometry3::translation(0.36, 0.0, 0.5);
    let f = frames.join("000");
    let rows: [[f64; 4]; 4] = {
        let cam: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(f.join("camera.json")).unwrap()).unwrap();
        serde_json::from_value(cam["T_world_camera"].clone()).unwrap()
    };
    let moved = rows_of_isometry(&(shift * isometry_of_rows(&rows)));
    edit_camera(&f, |cam| cam["T_world_camera"] = serde_json::json!(moved));
    let off = plan_recording_json(&frames, &[]);
    let r = &off["records"][0];
    let codes: Vec<&str> = r["warnings"].as_array().unwrap().iter().map(|w| w["code"].as_str().unwrap()).collect();
    assert!(codes.contains(&"worksurface_box_nearly_empty") && codes.contains(&"camera_off_sphere"), "{codes:?}");
    assert!(r["warnings"].to_string().contains("--worksurface fit"), "{}", r["warnings"]);
    assert_eq!(r["diagnostics"]["in_worksurface_box"].as_u64(), Some(0));
    assert!((r["diagnostics"]["camera_distance_m"].as_f64().unwrap() - 1.189).abs() < 0.01, "{}", r["diagnostics"]);
    // The grasps it knows are dropped, and the record says why.
    assert_eq!(off["decision"]["kind"], "fail");
    let drops = &r["plan"]["reasons"]["grasp_drops"];
    let known = r["plan"]["reasons"]["grasps_known"].as_u64().unwrap();
    assert!(known > 0 && drops["off_sphere"].as_u64() == Some(known), "{drops}");
    let text = ok(&avplug(&["plan", frames.to_str().unwrap(), "--backends", "pure"]));
    assert!(text.contains("warning: only 0 of the") && text.contains("off the view sphere"), "{text}");
    assert!(text.contains("next: no candidate remains") && text.contains("grasps dropped:"), "{text}");
    // Fitted: the same grasp as in the true world, reported in both frames.
    let fit = plan_recording_json(&frames, &["--worksurface", "fit"]);
    let r = &fit["records"][0];
    assert_eq!(r["warnings"], serde_json::json!([]), "{}", r["warnings"]);
    assert_eq!(fit["worksurface"]["fit"]["centred_on"], "target");
    assert_eq!(fit["decision"]["kind"], "grasp");
    let contact = |d: &serde_json::Value| -> Vec<f64> {
        d["grasp"]["contact"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()
    };
    let (truth, in_recording) = (contact(&good["decision"]), contact(&fit["decision_in_recording_frame"]));
    for k in 0..3 {
        let expected = truth[k] + [0.36, 0.0, 0.5][k];
        assert!((in_recording[k] - expected).abs() < 5e-3, "{in_recording:?} vs {truth:?} shifted");
    }
    let radius = fit["worksurface"]["sphere_radius_m"].as_f64().unwrap();
    assert!((radius - r["diagnostics"]["camera_distance_m"].as_f64().unwrap()).abs() < 1e-9);
    // --radius keeps its sphere.
    let given = plan_recording_json(&frames, &["--worksurface", "fit", "--radius", "0.7"]);
    assert_eq!(given["worksurface"]["sphere_radius_m"].as_f64(), Some(0.7));
}

#[cfg(feature = "cli")]
#[test]
fn returns_beyond_range_and_cameras_outside_the_bounds_are_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    render_frame(&test_scene("open"), "60,120", &frames.join("000"));
    let f = frames.join("000");
    std::fs::remove_file(f.join("depth.npy")).unwrap();
    let plan = plan_recording_json(&frames, &[]);
    let w = plan["records"][0]["warnings"].to_string();
    assert!(w.contains("camera_outside_bounds") && w.contains("--azimuth"), "{w}");
    // Depth read at a quarter of its scale: every return four times farther,
    // as a desk 2.4 m away looks to a 1.2 m range.
    edit_camera(&f, |cam| cam["depth_scale"] = 250.0.into());
    let plan = plan_recording_json(&frames, &[]);
    let r = &plan["records"][0];
    let w = r["warnings"].to_string();
    assert!(w.contains("beyond_range") && w.contains("--max-range"), "{w}");
    let d = &r["diagnostics"];
    assert!(d["beyond_range"].as_u64().unwrap() * 2 > d["returns"].as_u64().unwrap(), "{d}");
    assert!(d["median_depth_m"].as_f64().unwrap() > 2.0, "{d}");
}

#[cfg(feature = "cli")]
#[test]
fn tum_folders_without_ground_truth_take_a_trajectory_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let tum = dir.path().join("tum");
    std::fs::create_dir_all(tum.join("rgb")).unwrap();
    std::fs::create_dir_all(tum.join("depth")).unwrap();
    let sim =
        avplug::scene::SimScene::load(test_scene("open"), avplug::backends::Backends::default().ray_casters).unwrap();
    let obs = sim.render(&view(60.0, 0.0)).unwrap();
    let color = avplug::render::color::color_image(&obs.frame, &obs.ids, sim.target_id()).unwrap();
    // JPEG colour, as most RGB-D datasets store it.
    color.save(tum.join("rgb/1.000000.jpg")).unwrap();
    let units: Vec<u16> = obs.depth.depth.iter().map(|d| (f64::from(*d) * 5000.0).round() as u16).collect();
    write_png16(&tum.join("depth/1.000000.png"), 640, 480, units).unwrap();
    std::fs::write(tum.join("rgb.txt"), "1.000000 rgb/1.000000.jpg\n").unwrap();
    std::fs::write(tum.join("depth.txt"), "1.000000 depth/1.000000.png\n").unwrap();
    let i = sim.scene().environment.intrinsics;
    let cam = serde_json::json!({"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "camera_model": "kinect"});
    std::fs::write(tum.join("camera.json"), cam.to_string()).unwrap();
    let t = tum.to_str().unwrap();
    let e = fails(&avplug(&["plan", t, "--backends", "pure"]));
    assert!(e.contains("groundtruth.txt") && e.contains("--trajectory") && !e.contains("os error"), "{e}");
    let pose = obs.frame.world_from_camera;
    let (p, q) = (pose.translation.vector, pose.rotation);
    let trajectory = dir.path().join("CameraTrajectory.txt");
    std::fs::write(&trajectory, format!("1.0 {} {} {} {} {} {} {}\n", p.x, p.y, p.z, q.i, q.j, q.k, q.w)).unwrap();
    let plan = plan_recording_json(&tum, &["--trajectory", trajectory.to_str().unwrap()]);
    let r = &plan["records"][0];
    assert_eq!(r["mask_source"], "hsv");
    assert!(r["target_pixels"].as_u64().unwrap() > 2500, "{r}");
    assert_eq!(plan["decision"]["kind"], "grasp");
    // Unknown camera.json keys are ignored and reported, as in frame folders.
    assert!(r["adjustments"].to_string().contains("camera_model unknown"), "{}", r["adjustments"]);
    let missing = dir.path().join("nope.txt");
    let e = fails(&avplug(&["plan", t, "--trajectory", missing.to_str().unwrap()]));
    assert!(e.contains("nope.txt") && e.contains("does not exist"), "{e}");
}

//! `avplug plan`: planning from frames rendered by `avplug render`, run as a user would.

use avplug::backends::Backends;
use avplug::geometry::View;
use std::path::Path;

use avplug::scene::SimScene;
use avplug::sensor::frames::{write_npy_f32, write_png16};
use nalgebra::{Point3, Vector3};

use crate::support::{avplug, fails, ok, render_frame, test_scene};

fn plan_json(frames: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["plan", frames.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = avplug(&args);
    ok(&o);
    serde_json::from_slice(&o.stdout).expect("plan JSON")
}

fn point(v: &serde_json::Value) -> Point3<f64> {
    let a: Vec<f64> = serde_json::from_value(v.clone()).expect("3 numbers");
    Point3::new(a[0], a[1], a[2])
}

fn target_pixels_seen(scene_path: &str, view: &View) -> usize {
    let sim = SimScene::load(scene_path, Backends::default().ray_casters).expect("scene");
    let o = sim.render(view).expect("render");
    o.target_mask.iter().zip(&o.depth.depth).filter(|(m, d)| **m && **d > 0.0).count()
}

fn assert_moves_to_a_view_that_sees_the_target(backends: &str) {
    let dir = tempfile::tempdir().unwrap();
    let hidden = test_scene("hidden");
    // Two frames from the front: the wall hides the bulb in both.
    render_frame(&hidden, "60,0", &dir.path().join("000"));
    render_frame(&hidden, "75,10", &dir.path().join("001"));
    let plan = plan_json(dir.path(), &["--backends", backends]);
    // What ran: each component of the chosen set (native sums with CGAL,
    // pure fills the decomposed sums); planning renders nothing.
    let expected = match backends {
        "native" => serde_json::json!({"map": "octomap", "contours": "opencv", "minkowski": "cgal"}),
        _ => serde_json::json!({"map": "voxel", "contours": "imageproc", "minkowski": "decomposed"}),
    };
    assert_eq!(plan["backends"], expected);
    let records = plan["records"].as_array().unwrap();
    assert_eq!(records.len(), 2);
    for (k, r) in records.iter().enumerate() {
        assert!(r["frame"].as_str().unwrap().ends_with(&format!("00{k}")), "frames out of order: {r}");
        assert_eq!(r["plan"]["reasons"]["branch"], "hidden-target", "frame {k}: {r}");
        assert_eq!(r["plan"]["reasons"]["target_pixels"], 0);
        assert_eq!(r["grasps_found"], 0);
        assert!(r["plan"]["reasons"]["feasible_cells"].as_u64().unwrap() > 0);
        let stages: Vec<&str> =
            r["plan"]["stages"].as_array().unwrap().iter().map(|s| s["stage"].as_str().unwrap()).collect();
        assert_eq!(stages, ["map_update", "grasp_check", "slice", "location", "rays", "score"]);
    }
    // The recorded camera of frame 0 sits on the 0.6 m sphere at polar 60, azimuth 0.
    let p0 = point(&records[0]["view"]["position"]);
    assert!((p0 - Point3::new(0.6 * 60f64.to_radians().sin(), 0.0, 0.6 * 0.5)).norm() < 1e-6, "{p0}");
    let decision = &plan["decision"];
    assert_eq!(decision["kind"], "move", "{decision}");
    let view =
        View { position: point(&decision["view"]["position"]), focal_point: point(&decision["view"]["focal_point"]) };
    assert!((view.position.coords.norm() - 0.6).abs() < 1e-6, "next view off the sphere: {view:?}");
    let a = view.angles().unwrap();
    assert!((0.0..=85.0 + 1e-9).contains(&a.polar_deg) && (-90.0..=90.0).contains(&a.azimuth_deg), "{a:?}");
    // It sees a good part of the bulb (roughly 1,000 to 4,000 px when the
    // whole bulb is in view at 0.6 m), not a sliver.
    let seen = target_pixels_seen(&hidden, &view);
    assert!(seen > 300, "the proposed view {view:?} sees {seen} target pixels");
}

#[test]
#[cfg(feature = "native")]
fn hidden_target_frames_move_to_a_view_that_sees_it_native() {
    assert_moves_to_a_view_that_sees_the_target("native");
}

#[test]
fn hidden_target_frames_move_to_a_view_that_sees_it_pure() {
    assert_moves_to_a_view_that_sees_the_target("pure");
}

#[test]
fn open_target_frame_gives_a_clear_depth_planner_grasp() {
    let dir = tempfile::tempdir().unwrap();
    render_frame(&test_scene("open"), "60,0", &dir.path().join("000"));
    let plan = plan_json(dir.path(), &["--backends", "pure"]);
    let r = &plan["records"][0];
    assert_eq!(r["plan"]["reasons"]["branch"], "grasp", "{r}");
    assert!(r["grasps_found"].as_u64().unwrap() > 0);
    let d = &plan["decision"];
    assert_eq!(d["kind"], "grasp", "{d}");
    let q = d["grasp"]["quality"].as_f64().unwrap();
    assert!(q >= 0.75 && q <= 1.0, "q = {q}");
    assert_eq!(r["best_grasp_quality"].as_f64().unwrap(), q, "the best grasp is clear and proposed");
    // The depth planner keeps normals within 10 deg of the optical axis.
    let approach: Vector3<f64> = point(&d["grasp"]["approach"]).coords;
    let axis = -Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
    let angle = approach.normalize().dot(&axis).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(angle <= 10.0 + 1e-6, "approach {angle} deg off the optical axis");
    // The contact lies on the bulb at the worksurface centre (about 11 cm long).
    let contact = point(&d["grasp"]["contact"]);
    assert!(contact.coords.xy().norm() < 0.07 && contact.z > 0.0 && contact.z < 0.08, "{contact}");
    // The aligned view is on the sphere and looks along the approach.
    let view = View { position: point(&d["view"]["position"]), focal_point: point(&d["view"]["focal_point"]) };
    assert!((view.position.coords.norm() - 0.6).abs() < 1e-6, "{view:?}");
    assert!(view.approach().normalize().dot(&approach.normalize()) > 1.0 - 1e-6, "{view:?} vs {approach}");
}

#[test]
fn the_text_report_names_the_decision_and_png_depth_is_read() {
    let dir = tempfile::tempdir().unwrap();
    render_frame(&test_scene("hidden"), "60,0", &dir.path().join("a"));
    // Depth from the 16-bit millimetre PNG alone.
    std::fs::remove_file(dir.path().join("a").join("depth.npy")).unwrap();
    let o = avplug(&[
        "plan",
        dir.path().to_str().unwrap(),
        "--backends",
        "pure",
        "--polar",
        "45,75",
        "--azimuth",
        "-45,45",
        "--radius",
        "0.5",
    ]);
    let stdout = ok(&o);
    assert!(stdout.contains("branch hidden-target"), "{stdout}");
    let last = stdout.lines().last().unwrap();
    assert!(last.starts_with("next: move the camera to"), "{stdout}");
    // The overrides bound the next view: the robot's 0.5 m sphere, polar 45..75, azimuth -45..45.
    let json =
        plan_json(dir.path(), &["--backends", "pure", "--polar", "45,75", "--azimuth", "-45,45", "--radius", "0.5"]);
    let p = point(&json["decision"]["view"]["position"]);
    let a = avplug::geometry::SphericalAngles::of(&p.coords).unwrap();
    assert!((p.coords.norm() - 0.5).abs() < 1e-6, "{p}");
    assert!(
        (45.0 - 1e-6..=75.0 + 1e-6).contains(&a.polar_deg) && (-45.0 - 1e-6..=45.0 + 1e-6).contains(&a.azimuth_deg),
        "{a:?}"
    );
}

fn plan_error(frames: &Path) -> String {
    fails(&avplug(&["plan", frames.to_str().unwrap(), "--backends", "pure"]))
}

#[test]
fn bad_frames_fail_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope");
    let e = plan_error(&missing);
    assert!(e.contains("nope") && e.contains("does not exist"), "{e}");

    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = plan_error(&empty);
    assert!(e.contains("empty") && e.contains("no frame folders"), "{e}");

    // A single frame folder is a recording of one frame.
    let frames = dir.path().join("frames");
    let frame = frames.join("000");
    render_frame(&test_scene("open"), "60,0", &frame);
    assert_eq!(crate::support::plan_recording_json(&frame, &[])["records"].as_array().unwrap().len(), 1);

    // A depth array of the wrong shape: the error names depth.npy and both sizes.
    let cam: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frame.join("camera.json")).unwrap()).unwrap();
    let (w, h) = (cam["width"].as_u64().unwrap() as usize, cam["height"].as_u64().unwrap() as usize);
    write_npy_f32(&frame.join("depth.npy"), h - 1, w, &vec![0.5f32; w * (h - 1)]).unwrap();
    let e = plan_error(&frames);
    assert!(e.contains("depth.npy") && e.contains(&format!("{w}x{}", h - 1)), "{e}");

    // A mask of the wrong size: the error names mask.png and both sizes.
    write_npy_f32(&frame.join("depth.npy"), h, w, &vec![0.5f32; w * h]).unwrap();
    write_png16(&frame.join("mask.png"), (w - 1) as u32, h as u32, vec![1u16; (w - 1) * h]).unwrap();
    let e = plan_error(&frames);
    assert!(e.contains("mask.png") && e.contains(&format!("{}x{h}", w - 1)) && e.contains(&format!("{w}x{h}")), "{e}");

    // A missing camera file.
    std::fs::remove_file(frame.join("camera.json")).unwrap();
    let e = plan_error(&frames);
    assert!(e.contains("camera.json"), "{e}");
}

#[test]
fn unknown_targets_and_bounds_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    render_frame(&test_scene("open"), "60,0", &dir.path().join("000"));
    let d = dir.path().to_str().unwrap();
    let o = avplug(&["plan", d, "--target", "no-such-object"]);
    assert!(fails(&o).contains("no-such-object"));
    let o = avplug(&["plan", d, "--polar", "75"]);
    assert!(fails(&o).contains("--polar 75"));
    let o = avplug(&["plan", d, "--radius", "0.1"]);
    assert!(fails(&o).contains("sphere radius"));
}

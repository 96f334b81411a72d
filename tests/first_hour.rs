//! A researcher's first hour, run as the README runs it: an own object as
//! the target of an experiment, a rendered recording planned on, a counter
//! scene of an experiment surveyed, rolled out and drawn; and the traps met
//! on the way (units, defaults that differ, step counts that read wrong).

use std::path::Path;

use avplug::experiment::batch::{cell_scene, BatchSpec, SceneSource, Shard};
use avplug::scene::{write_obj, EnvironmentKind, PoseDraw, SceneFile};
use avplug::sim::{PolicyKind, RolloutSetup};

use crate::support::{avplug, cuboid, fails, ok, repo, stderr, test_cache_dir, test_scene, write};

/// A flat 70 x 45 x 25 mm box, written in metres and in millimetres.
fn flat_box(dir: &Path) {
    let mesh = cuboid([0.0; 3], [0.035, 0.0225, 0.0125]);
    write_obj(dir.join("box.obj"), &mesh).unwrap();
    let mm = avplug::geometry::TriangleMesh {
        vertices: mesh.vertices.iter().map(|v| v * 1000.0).collect(),
        triangles: mesh.triangles.clone(),
    };
    write_obj(dir.join("box_mm.obj"), &mm).unwrap();
}

#[test]
fn an_own_target_runs_the_cells_it_can_and_names_the_others() {
    let dir = tempfile::tempdir().unwrap();
    flat_box(dir.path());
    let set = dir.path().join("my_set.toml");
    write(&set, "[[objects]]\nmesh = \"box.obj\"\ntarget = true\n[[objects]]\nbuiltin = \"spray_bottle\"\ncount = 2\n");
    let out_dir = dir.path().join("out");
    let args = [
        "experiment",
        "--objects",
        set.to_str().unwrap(),
        "--rollouts",
        "1",
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ];
    let out = avplug(&args);
    // The lying box has good grasps only on its top, which the counter's
    // side views cannot reach: that cell is reported, the tabletop's runs.
    let err = fails(&out);
    assert!(err.contains("1 cell incomplete: counter set my_set"), "{err}");
    assert!(err.contains("view bounds") && err.contains("--envs tabletop"), "{err}");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(stdout.contains("| tabletop | set my_set | avplug |"), "{stdout}");
    let summary = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    assert!(
        summary.contains("Incomplete cells") && summary.contains("counter set my_set: 0 of 1 scenes ran"),
        "{summary}"
    );
    let missing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("missing_cells.json")).unwrap()).unwrap();
    assert_eq!(missing[0]["env"], "counter");
    assert_eq!(missing[0]["objects"], "my_set");
    assert_eq!(missing[0]["drawn"], 33);
    let rows = std::fs::read_to_string(out_dir.join("rollouts.jsonl")).unwrap();
    assert!(rows.lines().all(|l| l.contains("\"objects\":\"my_set\"") && l.contains("\"env\":\"tabletop\"")), "{rows}");
    // Rerun: the tabletop rows resume, the counter is reported again.
    let again = avplug(&args);
    let err = fails(&again);
    assert!(err.contains("counter set my_set"), "{err}");
    assert!(String::from_utf8_lossy(&again.stdout).contains("(0 run now, 2 resumed)"));
}

#[test]
fn a_mesh_in_millimetres_is_flagged_with_the_likely_scale() {
    let dir = tempfile::tempdir().unwrap();
    flat_box(dir.path());
    let mm = dir.path().join("box_mm.obj");
    let out = avplug(&["objects", "check", mm.to_str().unwrap(), "--count", "0"]);
    let stdout = ok(&out);
    assert!(stdout.contains("larger than the worksurface") && stdout.contains("--scale 0.001"), "{stdout}");
    assert!(stdout.contains("1 of implausible size"), "{stdout}");
    // Read as millimetres it is plausible.
    let fixed = ok(&avplug(&["objects", "check", mm.to_str().unwrap(), "--count", "0", "--scale", "0.001"]));
    assert!(!fixed.contains("warning") && fixed.contains("70.0"), "{fixed}");
    // Wherever the mesh is loaded, the warning shows on stderr.
    let err = stderr(&avplug(&["stable-poses", mm.to_str().unwrap()]));
    assert!(err.contains("--scale 0.001"), "{err}");
    // A metre-sized file as millimetres is too small.
    let tiny = ok(&avplug(&[
        "objects",
        "check",
        dir.path().join("box.obj").to_str().unwrap(),
        "--count",
        "0",
        "--scale",
        "0.001",
    ]));
    assert!(tiny.contains("smaller than a few millimetres") && tiny.contains("--scale 1"), "{tiny}");
}

#[test]
fn scene_sample_index_and_write_scenes_give_the_experiments_scene() {
    let dir = tempfile::tempdir().unwrap();
    let written = dir.path().join("scenes");
    let out = avplug(&[
        "experiment",
        "--envs",
        "counter",
        "--tiers",
        "3",
        "--policies",
        "avplug",
        "--rollouts",
        "1",
        "--seed",
        "5",
        "--write-scenes",
        written.to_str().unwrap(),
        "--out",
        dir.path().join("out").to_str().unwrap(),
        "--quiet",
    ]);
    ok(&out);
    let from_experiment = written.join("counter_tier3_scene000.toml");
    let sampled = dir.path().join("new_folder").join("counter3.toml");
    ok(&avplug(&[
        "scene",
        "sample",
        "--env",
        "counter",
        "--tier",
        "3",
        "--seed",
        "5",
        "--index",
        "0",
        "--out",
        sampled.to_str().unwrap(),
    ]));
    let a = SceneFile::read(&from_experiment).unwrap();
    let b = SceneFile::read(&sampled).unwrap();
    assert_eq!(a, b);
    // And the library's cell scene, which `views --env counter --tier 3 --seed 5` surveys.
    let spec = BatchSpec {
        envs: vec![EnvironmentKind::Counter],
        scenes: SceneSource::Tiers(vec![3]),
        policies: vec![PolicyKind::Gridsearch],
        rollouts: 1,
        seed: 5,
        shard: Shard::WHOLE,
        occluder_poses: PoseDraw::Upright,
        feasible_only: true,
        protocol: Default::default(),
    };
    let setup = RolloutSetup { cache_dir: Some(test_cache_dir().to_path_buf()), ..RolloutSetup::default() };
    let (scene, _) = cell_scene(&spec, &setup, EnvironmentKind::Counter, 3, 0).unwrap();
    assert_eq!(scene.file.objects.len(), a.objects.len());
    assert_eq!(scene.file.environment, a.environment);
    // A raw draw stands its clutter upright by default, as the experiments do.
    let raw = dir.path().join("raw.toml");
    let upright = dir.path().join("upright.toml");
    ok(&avplug(&["scene", "sample", "--env", "counter", "--tier", "3", "--out", raw.to_str().unwrap()]));
    let args = ["scene", "sample", "--env", "counter", "--tier", "3", "--occluders", "upright", "--out"];
    ok(&avplug(&[&args[..], &[upright.to_str().unwrap()]].concat()));
    assert_eq!(SceneFile::read(&raw).unwrap(), SceneFile::read(&upright).unwrap());
}

#[test]
fn plan_takes_the_environment_from_a_rendered_frame_and_plans_with_or_without_its_mask() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("frame");
    ok(&avplug(&["render", &test_scene("open"), "--view", "60,0", "--out", frame.to_str().unwrap()]));
    let camera = std::fs::read_to_string(frame.join("camera.json")).unwrap();
    assert!(camera.contains("\"environment\": \"tabletop\""), "{camera}");
    // One frame folder is a recording of one frame.
    let with_mask = ok(&avplug(&["plan", frame.to_str().unwrap()]));
    assert!(with_mask.contains("environment: tabletop (the recording's camera.json)"), "{with_mask}");
    assert!(with_mask.contains("(recorded mask)") && with_mask.contains("next: "), "{with_mask}");
    let by_colour = ok(&avplug(&["plan", frame.to_str().unwrap(), "--ignore-mask"]));
    assert!(by_colour.contains("(HSV detector)") && by_colour.contains("next: "), "{by_colour}");
    // A counter frame: plan says where the environment came from, and warns when --env disagrees.
    let counter = dir.path().join("counter");
    let counter_scene = repo("scenes/counter_tier1.toml");
    ok(&avplug(&["render", counter_scene.to_str().unwrap(), "--view", "70,0", "--out", counter.to_str().unwrap()]));
    let planned = ok(&avplug(&["plan", counter.to_str().unwrap()]));
    assert!(planned.contains("environment: counter (the recording's camera.json)"), "{planned}");
    let out = avplug(&["plan", counter.to_str().unwrap(), "--env", "tabletop"]);
    assert!(stderr(&out).contains("rendered in the counter environment"), "{}", stderr(&out));
    assert!(ok(&out).contains("environment: tabletop (--env)"));
}

#[test]
fn step_counts_read_the_same_in_the_log_the_trace_and_show() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("hidden.toml");
    std::fs::copy(test_scene("hidden"), &scene).unwrap();
    let trace = dir.path().join("hidden.jsonl");
    let log =
        ok(&avplug(&["rollout", scene.to_str().unwrap(), "--initial", "60,0", "--trace", trace.to_str().unwrap()]));
    // The grasp at step 1 lies beyond psi: its aligning move is step 2.
    let summary = log.lines().last().unwrap();
    assert!(summary.contains("success after 2 steps (1 move to a new view, 1 aligning move beyond psi)"), "{log}");
    assert!(summary.contains(", 1 attempt;"), "{summary}");
    assert!(log.contains("beyond psi: step 2 aligns with it"), "{log}");
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v.get("step").is_some())
        .collect();
    assert_eq!(records.last().unwrap()["align_step"], 2);
    let shown = ok(&avplug(&[
        "show",
        trace.to_str().unwrap(),
        "--step",
        "2",
        "--out",
        dir.path().join("pics").to_str().unwrap(),
    ]));
    assert!(
        shown.contains("step 2 of") && shown.contains("is the aligning move with the grasp planned at step 1"),
        "{shown}"
    );
    assert!(dir.path().join("pics").join("step001_a_depth.png").exists());
    // GridSearch says once that it observes less than the whole frame.
    let grid = ok(&avplug(&["rollout", scene.to_str().unwrap(), "--initial", "60,0", "--policy", "gridsearch"]));
    assert_eq!(grid.matches("(not the whole frame)").count(), 1, "{grid}");
    assert!(!grid.contains(" 1 steps") && !grid.contains(" 1 attempts"), "{grid}");
}

//! The real binary, run as a user would.

use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};
use avplug::render::NO_HIT;
use avplug::scene::environment::box_mesh;
use avplug::scene::{
    sample_scene, write_obj, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene, SceneFile, SimScene,
};
use avplug::sensor::frames::read_frame;
use nalgebra::Point3;

use crate::scene_files::GOOD_OBJECT;
use crate::support::test_scene;
use crate::support::{avplug, fails, ok, repo, stderr, write};

#[test]
#[cfg(feature = "native")]
fn selftest_reports_every_bridge_ok() {
    let out = avplug(&["selftest"]);
    let stdout = ok(&out);
    for lib in ["octomap", "cgal", "opencv", "embree"] {
        assert!(stdout.lines().any(|l| l.starts_with(lib) && l.contains(" ok: ")), "no ok line for {lib}:\n{stdout}");
    }
}

#[test]
fn unknown_subcommands_fail_with_usage() {
    let out = avplug(&["no-such-command"]);
    assert!(fails(&out).contains("Usage"));
}

/// `avplug rollout ... --json` as a JSON value.
#[cfg(feature = "native")]
fn rollout_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["rollout"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = avplug(&all);
    ok(&out);
    serde_json::from_slice(&out.stdout).expect("rollout JSON")
}

#[test]
#[cfg(feature = "native")]
fn a_target_in_the_open_is_grasped_from_the_first_observation() {
    // AVPLUG takes a grasp it sees from the initial view: at most the move
    // that aligns with it (a step only when the grasp lies beyond psi).
    for policy in ["avplug", "visibility"] {
        let r = rollout_json(&[&test_scene("open"), "--policy", policy, "--initial", "45,0"]);
        assert_eq!(r["success"], true, "{policy}: {r}");
        assert_eq!(r["steps"], r["align_steps"], "{policy}: {r}");
        assert!(r["steps"].as_u64().unwrap() <= 1, "{policy}: {r}");
    }
    // GridSearch only takes grasps within psi of a grid view: a few 5 deg
    // moves along the row find one.
    let g = rollout_json(&[&test_scene("open"), "--policy", "gridsearch", "--initial", "45,0"]);
    assert_eq!(g["success"], true, "{g}");
    assert_eq!(g["align_steps"], 0, "{g}");
    assert!(g["steps"].as_u64().unwrap() <= 5, "{g}");
}

#[test]
#[cfg(feature = "native")]
fn a_target_hidden_behind_a_box_is_found_by_avplug_in_one_move_and_by_gridsearch_in_many() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.jsonl");
    let maps = dir.path().join("maps");
    let a = rollout_json(&[
        &test_scene("hidden"),
        "--initial",
        "60,0",
        "--trace",
        trace.to_str().unwrap(),
        "--export-map",
        maps.to_str().unwrap(),
        "--export-steps",
        "0",
    ]);
    // One move reveals the target; aligning with its grasp may add one.
    assert_eq!(a["success"], true, "{a}");
    let (steps, align) = (a["steps"].as_u64().unwrap(), a["align_steps"].as_u64().unwrap());
    assert_eq!(steps - align, 1, "{a}");
    assert!(align <= 1, "{a}");
    // The trace has a header (how to replay it), a record per planning call,
    // then the result; the first record explains the hidden-target branch.
    let mut lines: Vec<serde_json::Value> =
        std::fs::read_to_string(&trace).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.remove(0)["avplug_trace"], 1);
    assert!(lines.len() >= 3);
    assert_eq!(lines[0]["reasons"]["branch"], "hidden-target");
    assert!(lines[0]["reasons"]["feasible_cells"].as_u64().unwrap() > 0);
    assert_eq!(lines.last().unwrap()["success"], true);
    let bt = maps.join("step000.bt");
    assert!(std::fs::metadata(&bt).unwrap().len() > 100, "{}", bt.display());

    let g = rollout_json(&[&test_scene("hidden"), "--policy", "gridsearch", "--initial", "60,0"]);
    assert_eq!(g["success"], true, "{g}");
    assert!(g["steps"].as_u64().unwrap() > 5, "{g}");
}

#[test]
#[cfg(feature = "native")]
fn a_target_behind_a_gap_is_reached_through_it() {
    let r = rollout_json(&[&test_scene("gap"), "--initial", "70,60"]);
    assert_eq!(r["success"], true, "{r}");
    let approach = &r["approach"];
    // The successful approach runs through the gap: toward -x, nearly level in y.
    assert!(approach[0].as_f64().unwrap() < -0.5, "{r}");
    assert!(approach[1].as_f64().unwrap().abs() < 0.35, "{r}");
}

/// Fig. 8 in the gap scene: from the far corner the octree's voxels overhang
/// the gap, so AVPLUG's map check refuses every grasp through it, and it
/// searches on (narrowing its revisit radius) until a view far around finds
/// another way, if any; sweeping the tool through the observed points sees
/// that the tool fits and AVPLUG grasps through the gap after a few moves.
/// Both checks together refuse what the octree refuses.
#[test]
#[cfg(feature = "native")]
fn the_point_check_accepts_the_gap_the_octree_refuses() {
    let run = |check: &str| rollout_json(&[&test_scene("gap"), "--initial", "85,-90", "--grasp-check", check]);
    let points = run("points");
    assert_eq!(points["success"], true, "{points}");
    assert_eq!(points["attempts"], 1, "{points}");
    assert!(points["approach"][0].as_f64().unwrap() < -0.5, "{points}");
    let steps = |r: &serde_json::Value| r["steps"].as_u64().unwrap();
    for check in ["octree", "both"] {
        let r = run(check);
        assert!(r["success"] == false || steps(&r) >= steps(&points) + 10, "{check}: {r}\npoints: {points}");
    }
    let out = avplug(&["rollout", &test_scene("gap"), "--grasp-check", "voxels"]);
    assert!(fails(&out).contains("voxels"));
}

#[test]
#[cfg(feature = "native")]
fn the_same_rollout_command_gives_the_same_rollout() {
    let args = [test_scene("hidden"), "--seed".into(), "4".into()];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (a, b) = (rollout_json(&args), rollout_json(&args));
    for field in ["steps", "distance_m", "success", "ended", "approach", "attempts"] {
        assert_eq!(a[field], b[field], "{field}: {a}\n{b}");
    }
}

/// An experiment's rows with `envs` set, without their wall-clock fields,
/// in key order.
#[cfg(feature = "native")]
fn experiment_rows(args: &str, envs: &[(&str, &str)]) -> Vec<serde_json::Value> {
    let dir = tempfile::tempdir().unwrap();
    let mut command = crate::support::avplug_command();
    command.args(args.split(' ')).args(["--quiet", "--out", dir.path().to_str().unwrap()]).envs(envs.iter().copied());
    ok(&command.output().unwrap());
    let mut rows: Vec<serde_json::Value> = std::fs::read_to_string(dir.path().join("rollouts.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut row: serde_json::Value = serde_json::from_str(l).unwrap();
            let fields = row.as_object_mut().unwrap();
            fields.remove("planning_ms");
            fields.remove("profile");
            row
        })
        .collect();
    let key = |r: &serde_json::Value| format!("{} {} {} {:04}", r["env"], r["tier"], r["policy"], r["scene_index"]);
    rows.sort_by_key(key);
    rows
}

/// Rows are the same under every Embree kernel set this CPU runs and with
/// one rayon and one Embree thread: Embree only picks the triangle, depths
/// and distances are computed in f64 from it (docs/conventions.md §8).
#[test]
#[cfg(feature = "native")]
fn rows_are_the_same_under_every_embree_kernel_set_and_thread_count() {
    let sets = avplug::backends::native::supported_kernel_sets();
    assert!(sets.contains(&"sse2") && sets.contains(&"sse4.2"), "{sets:?}");
    let args = "experiment --envs tabletop,counter --tiers 3 --policies avplug,gridsearch --rollouts 2 --seed 3";
    let reference = experiment_rows(args, &[]);
    assert_eq!(reference.len(), 8);
    assert!(reference.iter().any(|r| r["steps"].as_u64().unwrap() > 1), "some rollout moves: {reference:?}");
    for set in &sets {
        let config = format!("isa={set}");
        let rows = experiment_rows(args, &[("AVPLUG_EMBREE_CONFIG", &config)]);
        assert_eq!(rows.len(), reference.len(), "{config}");
        for (a, b) in reference.iter().zip(&rows) {
            assert_eq!(a, b, "rows differ under {config}");
        }
    }
    let rows = experiment_rows(args, &[("RAYON_NUM_THREADS", "1"), ("AVPLUG_EMBREE_CONFIG", "threads=1")]);
    assert_eq!(reference, rows, "rows differ on one thread (rayon's and Embree's)");
}

#[test]
#[cfg(feature = "native")]
fn an_interrupted_experiment_resumes_without_loss_or_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = || {
        let mut args: Vec<&str> =
            "experiment --envs tabletop --tiers 1 --policies avplug,gridsearch --rollouts 2 --seed 9 --quiet"
                .split(' ')
                .collect();
        args.extend(["--out", out]);
        let o = avplug(&args);
        ok(&o)
    };
    let first = run();
    assert!(first.contains("| tabletop | 1 | avplug |"), "{first}");
    let rows_path = dir.path().join("rollouts.jsonl");
    let full = std::fs::read_to_string(&rows_path).unwrap();
    let mut lines: Vec<&str> = full.lines().collect();
    assert_eq!(lines.len(), 4);
    // Interrupt: drop the last row and leave a torn line behind.
    let dropped = lines.pop().unwrap().to_string();
    let torn = format!("{}\n{}", lines.join("\n"), &dropped[..dropped.len() / 2]);
    std::fs::write(&rows_path, torn).unwrap();
    let second = run();
    // The table without its timing column (the rerun rollout is timed anew).
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with('|'))
            .map(|l| l.split('|').enumerate().filter(|(i, _)| *i != 10).map(|(_, c)| c).collect::<Vec<_>>().join("|"))
            .collect::<Vec<_>>()
    };
    assert_eq!(table(&first), table(&second), "the summary changed on resume");
    let rows: Vec<serde_json::Value> =
        std::fs::read_to_string(&rows_path).unwrap().lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
    assert_eq!(rows.len(), 4, "no loss, no duplicates");
    let dropped: serde_json::Value = serde_json::from_str(&dropped).unwrap();
    assert!(rows.iter().any(|r| r["policy"] == dropped["policy"]
        && r["scene_index"] == dropped["scene_index"]
        && r["steps"] == dropped["steps"]));
    for f in ["summary.md", "summary.csv", "summary.json"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // `compare` of the run with itself: every scene shared, none solved by one side only.
    let md = ok(&avplug(&["compare", out, out, "--labels", "first,again"]));
    assert!(md.contains("Success (first)") && md.contains("Success (again)"), "{md}");
    let cells: Vec<serde_json::Value> =
        serde_json::from_str(&ok(&avplug(&["compare", out, &rows_path.display().to_string(), "--json"]))).unwrap();
    assert_eq!(cells.len(), 2, "{cells:?}");
    for c in &cells {
        assert_eq!(
            (c["shared_scenes"].as_u64(), c["only_a_solved"].as_u64(), c["only_b_solved"].as_u64()),
            (Some(2), Some(0), Some(0))
        );
        assert_eq!(c["a"], c["b"]);
    }
    let missing = dir.path().join("nothing here");
    assert!(fails(&avplug(&["compare", out, missing.to_str().unwrap()])).contains("no rollouts.jsonl"));
    assert!(fails(&avplug(&["compare", out, out, "--labels", "one"])).contains("two names"));
}

/// The batch replaces scenes in which the map check refuses every grasp
/// the ground truth accepts: a map tool twice the real one's width refuses
/// more, so more scenes are replaced, and GridSearch still succeeds in
/// every scene kept.
#[test]
#[cfg(feature = "native")]
fn scenes_whose_clear_grasps_the_map_check_refuses_are_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let wide = dir.path().join("wide.toml");
    std::fs::write(&wide, "tool_radius = 0.03\n").unwrap();
    let run = |name: &str, config: Option<&std::path::Path>| {
        let out = dir.path().join(name);
        let mut args: Vec<String> = "experiment --envs counter --tiers 1 --rollouts 4 --quiet --out"
            .split(' ')
            .map(String::from)
            .chain([out.display().to_string()])
            .collect();
        if let Some(c) = config {
            args.extend(["--config".into(), c.display().to_string()]);
        }
        ok(&avplug(&args.iter().map(String::as_str).collect::<Vec<_>>()));
        let rows: Vec<serde_json::Value> = std::fs::read_to_string(out.join("rollouts.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(rows.len(), 8);
        for r in rows.iter().filter(|r| r["policy"] == "gridsearch") {
            assert_eq!(r["success"], true, "{name}: {r}");
        }
        rows.iter().filter(|r| r["policy"] == "avplug").map(|r| r["scene_redraws"].as_u64().unwrap()).sum::<u64>()
    };
    let (default, refusing) = (run("default", None), run("wide", Some(&wide)));
    assert!(refusing > default, "replaced: {refusing} with the wide map tool, {default} by default");
}

#[test]
#[cfg(feature = "native")]
fn rollout_stages_prints_the_median_of_each_stage_per_branch() {
    let out = avplug(&["rollout", &test_scene("hidden"), "--initial", "60,0", "--stages"]);
    let stdout = ok(&out);
    let summary: Vec<&str> =
        stdout.lines().skip_while(|l| !l.starts_with("median planning time per stage over 2 planning calls")).collect();
    assert_eq!(summary.len(), 3, "{stdout}");
    let hidden = summary.iter().find(|l| l.trim_start().starts_with("hidden-target")).expect("hidden-target line");
    for stage in ["map_update", "slice", "location", "rays"] {
        assert!(hidden.contains(&format!("{stage} ")), "{stage} missing: {hidden}");
    }
    assert!(summary.iter().any(|l| l.trim_start().starts_with("grasp ") && l.contains("1 call")), "{stdout}");
}

#[test]
#[cfg(feature = "native")]
fn location_sums_through_cgal_polygons_give_the_same_rollout() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("decomposed.toml");
    std::fs::write(&config, "location_sums = \"decomposed\"\n").unwrap();
    let hidden = test_scene("hidden");
    for initial in ["60,0", "60,30"] {
        let cgal = rollout_json(&[&hidden, "--initial", initial]);
        assert_eq!(cgal["backends"]["minkowski"], "cgal", "{cgal}");
        let fast = rollout_json(&[&hidden, "--initial", initial, "--config", config.to_str().unwrap()]);
        assert_eq!(fast["backends"]["minkowski"], "decomposed", "{fast}");
        for key in ["success", "steps", "distance_m", "approach"] {
            assert_eq!(fast[key], cgal[key], "{key} from {initial}: decomposed {fast}\npolygon {cgal}");
        }
    }
    std::fs::write(&config, "location_sums = \"raster\"\n").unwrap();
    let out = avplug(&["rollout", &hidden, "--config", config.to_str().unwrap()]);
    let err = fails(&out);
    assert!(err.contains("location_sums"), "{err}");
}

// ---------------------------------------------------------------- scenes: sample, render, inspect

#[test]
fn cli_samples_renders_and_inspects_a_builtin_scene() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("t2.toml");
    let s = scene.to_str().unwrap();
    ok(&avplug(&["scene", "sample", "--env", "counter", "--tier", "2", "--seed", "5", "--out", s]));
    let file = SceneFile::read(&scene).unwrap();
    assert_eq!(file.environment, EnvironmentKind::Counter);
    assert_eq!(
        file,
        sample_scene(
            &Environment::new(EnvironmentKind::Counter),
            &ObjectSet::tier(2).unwrap(),
            5,
            &SamplerOptions::default()
        )
        .unwrap()
    );
    let out = dir.path().join("frame");
    let o = out.to_str().unwrap();
    let stdout = ok(&avplug(&["render", s, "--view", "60,-20", "--focal", "0.05,0", "--out", o]));
    assert!(stdout.contains("target pixels"));
    for f in ["depth.png", "depth.npy", "mask.png", "camera.json", "ids.png", "preview.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let frame = read_frame(&out).unwrap();
    let sim = SimScene::load(&scene, Backends::default().ray_casters).unwrap();
    let v = View::on_sphere(
        &ViewSphere::new(0.6).unwrap(),
        SphericalAngles { polar_deg: 60.0, azimuth_deg: -20.0 },
        Point3::new(0.05, 0.0, 0.0),
    );
    let obs = sim.render(&v).unwrap();
    assert_eq!(frame.depth, obs.depth);
    assert_eq!(frame.target_mask, obs.target_mask);
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    for (a, b) in ids.as_raw().iter().zip(&obs.ids) {
        assert_eq!(*a as u32, if *b == NO_HIT { 65535 } else { *b });
    }
    let preview = image::open(out.join("preview.png")).unwrap().into_rgb8();
    assert_eq!(preview.dimensions(), (640, 480));
    // Target pixels are red in the preview.
    let i = obs.target_mask.iter().position(|m| *m).expect("target visible");
    let px = preview.get_pixel(i as u32 % 640, i as u32 / 640);
    assert!(px[0] > 2 * px[1] && px[0] > 2 * px[2], "{px:?}");
    let stdout = ok(&avplug(&["inspect", s, "--view", "60,-20", "--focal", "0.05,0"]));
    assert!(
        stdout.contains("<- target") && stdout.contains("fire_extinguisher") && stdout.contains("glass bulb"),
        "{stdout}"
    );
    assert!(stdout.contains(&format!("target {} pixels", obs.target_pixels())), "{stdout}");
    // A view inside the counter's cabinet renders, with a warning.
    let out2 = avplug(&["render", s, "--view", "20,0", "--out", dir.path().join("blocked").to_str().unwrap()]);
    ok(&out2);
    assert!(stderr(&out2).contains("outside the scene's bounds"));
}

#[test]
fn cli_works_on_a_user_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // A 5 x 3 x 8 cm block, in millimetres.
    let mesh = box_mesh([-25.0, -15.0, 0.0], [25.0, 15.0, 80.0]);
    write_obj(dir.path().join("block.obj"), &mesh).unwrap();
    let set = dir.path().join("set.toml");
    write(&set, "[[objects]]\nmesh = \"block.obj\"\nscale = 0.001\ntarget = true\n[[objects]]\nbuiltin = \"cfl\"\ncount = 3\n[[objects]]\nmesh = \"block.obj\"\nscale = 0.001\ndensity = 300.0\ncount = 2\n");
    let scene = dir.path().join("sub").join("mine.toml");
    std::fs::create_dir_all(scene.parent().unwrap()).unwrap();
    let s = scene.to_str().unwrap();
    ok(&avplug(&[
        "scene",
        "sample",
        "--env",
        "tabletop",
        "--objects",
        set.to_str().unwrap(),
        "--seed",
        "1",
        "--out",
        s,
    ]));
    let loaded = Scene::load(&scene).unwrap();
    assert_eq!(loaded.objects.len(), 6);
    let size = loaded.target().object.model.size();
    assert!((size.x - 0.05).abs() < 1e-9 && (size.z - 0.08).abs() < 1e-9, "{size:?}");
    let out = dir.path().join("frame");
    ok(&avplug(&["render", s, "--view", "0,0", "--out", out.to_str().unwrap()]));
    let frame = read_frame(&out).unwrap();
    assert!(frame.target_mask.iter().filter(|m| **m).count() > 500);
    let stdout = ok(&avplug(&["inspect", s, "--view", "0,0"]));
    assert!(stdout.contains("block.obj") && stdout.contains("body"), "{stdout}");
    // A scene file with a relative mesh path next to it.
    std::fs::copy(dir.path().join("block.obj"), dir.path().join("sub").join("block.obj")).unwrap();
    let rel = dir.path().join("sub").join("rel.toml");
    write(&rel, "environment = \"tabletop\"\n[[objects]]\nmesh = \"block.obj\"\nscale = 0.001\ntarget = true\npose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 10.0 }\n");
    ok(&avplug(&["inspect", rel.to_str().unwrap()]));
}

#[test]
fn cli_rejects_bad_scene_files_and_arguments_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    write(&bad, &format!("environment = \"tabletop\"\n{GOOD_OBJECT}{GOOD_OBJECT}"));
    let (bad, out_dir) = (bad.to_str().unwrap(), dir.path().to_str().unwrap());
    let good = repo("scenes/test/open.toml");
    let sampled = dir.path().join("x.toml");
    // (arguments, what the error must say)
    let cases: [(Vec<&str>, &[&str]); 4] = [
        (vec!["render", bad, "--view", "30,0", "--out", out_dir], &["bad.toml", "target"]),
        (vec!["inspect", bad], &["bad.toml", "target"]),
        (vec!["render", good.to_str().unwrap(), "--view", "30", "--out", out_dir], &["--view"]),
        (vec!["scene", "sample", "--tier", "7", "--out", sampled.to_str().unwrap()], &["tier"]),
    ];
    for (args, needles) in &cases {
        let err = fails(&avplug(args));
        for needle in needles.iter() {
            assert!(err.contains(needle), "{args:?}: no {needle:?} in {err}");
        }
    }
}

/// Every command that writes a file creates its folders first, as `render
/// --out` does, and an error in writing names the path.
#[test]
fn written_files_get_their_folders_and_write_errors_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("new_folder/deeper/scene.toml");
    let stdout = ok(&avplug(&["scene", "sample", "--tier", "1", "--out", scene.to_str().unwrap()]));
    assert!(stdout.contains("scene.toml") && Scene::load(&scene).is_ok(), "{stdout}");
    // A file where a folder must go.
    let blocked = dir.path().join("new_folder/deeper/scene.toml/x.toml");
    let err = fails(&avplug(&["scene", "sample", "--tier", "1", "--out", blocked.to_str().unwrap()]));
    assert!(err.contains("scene.toml"), "{err}");
    // The I/O error is said once, with the path, not again alone under "Caused by".
    assert!(!err.contains("Caused by"), "{err}");
}

#[test]
fn objects_check_on_a_missing_path_says_it_does_not_exist() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing_folder");
    let err = fails(&avplug(&["objects", "check", missing.to_str().unwrap()]));
    assert!(err.contains("missing_folder") && err.contains("no such file or folder"), "{err}");
    assert!(!err.contains("mesh format"), "{err}");
}

/// `render` cannot render without a view: its help says `--view` is required,
/// and leaving it out is clap's usage error, not a failure after loading.
#[test]
fn render_help_and_behaviour_agree_that_the_view_is_required() {
    let help = ok(&avplug(&["render", "--help"]));
    let usage = help.lines().find(|l| l.starts_with("Usage:")).unwrap_or_else(|| panic!("{help}"));
    let options = usage.split("[OPTIONS]").nth(1).unwrap_or(usage);
    assert!(options.contains("--view <POLAR,AZIMUTH>") && !options.contains("[--view"), "{usage}");
    let dir = tempfile::tempdir().unwrap();
    let out = avplug(&["render", &test_scene("open"), "--out", dir.path().to_str().unwrap()]);
    let err = fails(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("required") && err.contains("--view"), "{err}");
}

/// `rollout --json` names the implementation of every component that ran:
/// the pure set runs no native code and fills the decomposed sums, the
/// native set sums with CGAL, and `location_sums` overrides either.
#[test]
fn rollout_json_reports_the_backends_that_ran() {
    let scene = test_scene("hidden");
    let backends_of = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["rollout", scene.as_str(), "--initial", "60,0", "--json"];
        args.extend_from_slice(extra);
        let json: serde_json::Value = serde_json::from_str(&ok(&avplug(&args))).expect("rollout JSON");
        json["backends"].clone()
    };
    let pure = serde_json::json!({"map": "voxel", "contours": "imageproc", "minkowski": "decomposed", "ray_caster": "parry3d"});
    assert_eq!(backends_of(&["--backends", "pure"]), pure);
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("polygon.toml");
    write(&config, "location_sums = \"polygon\"\n");
    let polygon_pure = backends_of(&["--backends", "pure", "--config", config.to_str().unwrap()]);
    assert_eq!(polygon_pure["minkowski"], "i_overlay");
    if cfg!(feature = "native") {
        let native =
            serde_json::json!({"map": "octomap", "contours": "opencv", "minkowski": "cgal", "ray_caster": "embree"});
        assert_eq!(backends_of(&[]), native);
        write(&config, "location_sums = \"decomposed\"\n");
        assert_eq!(backends_of(&["--config", config.to_str().unwrap()])["minkowski"], "decomposed");
    } else {
        assert_eq!(backends_of(&[]), pure);
        assert!(!fails(&avplug(&["rollout", scene.as_str(), "--backends", "native"])).is_empty());
    }
}

/// `experiment --profile` prints where the time went, `summary.json` holds
/// the same sums, and every row its rollout's stages: GridSearch's
/// observations are all rendered in part, AVPLUG's whole.
#[test]
#[cfg(feature = "native")]
fn experiment_profile_sums_the_stages_of_its_rows() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args =
        ["experiment", "--envs", "tabletop", "--tiers", "1", "--rollouts", "1", "--quiet", "--profile", "--out", out];
    let stdout = ok(&avplug(&args));
    assert!(stdout.contains("time by stage over 2 rollouts"), "{stdout}");
    for stage in ["scene sampling", "feasibility check", "initial view", "rendering", "map updates", "planning"] {
        assert!(stdout.contains(stage), "{stage} missing: {stdout}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    let profile = &summary["profile"];
    assert_eq!(profile["rollouts"], 2);
    let shares: f64 = profile["stages"].as_array().unwrap().iter().map(|s| s["share"].as_f64().unwrap()).sum();
    assert!((shares - 1.0).abs() < 1e-9, "shares sum to {shares}");
    assert!(summary["cells"].as_array().unwrap().len() == 2, "{summary}");
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(dir.path().join("rollouts.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for r in &rows {
        let p = &r["profile"];
        assert!(p["renders"].as_u64().unwrap() >= 1, "{r}");
        let partial = if r["policy"] == "gridsearch" { p["renders"].clone() } else { serde_json::json!(0) };
        assert_eq!(p["partial_renders"], partial, "{r}");
    }
    // The scene's own stages are charged once, to its first rollout.
    let sampled: Vec<f64> = rows.iter().map(|r| r["profile"]["sampling_ms"].as_f64().unwrap()).collect();
    assert!(sampled.iter().filter(|&&ms| ms > 0.0).count() == 1, "{sampled:?}");
}

/// The shelf runs as an experiment environment: both policies, views from its
/// bounds only, and the summary says that the paper has no numbers for it.
#[test]
#[cfg(feature = "native")]
fn a_shelf_experiment_runs_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args =
        ["experiment", "--envs", "shelf", "--tiers", "2", "--rollouts", "1", "--seed", "3", "--quiet", "--out", out];
    let stdout = ok(&avplug(&args));
    for policy in ["avplug", "gridsearch"] {
        let row = stdout.lines().find(|l| l.starts_with(&format!("| shelf | 2 | {policy} |"))).unwrap_or_else(|| {
            panic!("no shelf row for {policy}: {stdout}");
        });
        assert!(row.contains("| – |"), "the paper has no shelf numbers: {row}");
    }
    assert!(stdout.contains("The paper reports no numbers for shelf tier 2"), "{stdout}");
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(dir.path().join("rollouts.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    let bounds = avplug::geometry::ViewBounds::SHELF;
    for r in &rows {
        assert_eq!(r["env"], "shelf");
        let v = &r["initial_view_deg"];
        let angles = SphericalAngles { polar_deg: v[0].as_f64().unwrap(), azimuth_deg: v[1].as_f64().unwrap() };
        assert!(bounds.contains(angles), "initial view {v} outside the shelf's bounds");
    }
    let csv = std::fs::read_to_string(dir.path().join("summary.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.starts_with("shelf,2,") && l.contains(",,,,")), "{csv}");
}

//! Scene files: errors naming the file, object and problem, exact round trips
//! of sampled scenes, stable-pose entries and the shipped scenes.

use std::path::Path;

use avplug::geometry::pose::rows_of_isometry;
use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene, SceneFile};

use crate::support::{repo, write};

/// A scene-file entry for the light bulb as the target, on the worksurface's centre.
pub const GOOD_OBJECT: &str = "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\npose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }\n";

fn load_err(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    write(&path, text);
    let err = Scene::load(&path).expect_err(&format!("{name} should not load")).to_string();
    assert!(err.contains(name), "error does not name the file: {err}");
    err
}

#[test]
fn scene_files_with_defects_get_errors_naming_file_object_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let env = "environment = \"tabletop\"\n";
    // The good object with one edit, in the tabletop environment.
    let edited = |from: &str, to: &str| format!("{env}{}", GOOD_OBJECT.replace(from, to));
    write(&d.join("broken.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let skew = "pose = { transform = [[1.0, 0.5, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] }";
    // (file, text, what its error must say besides the file name)
    let cases: [(&str, String, &[&str]); 12] = [
        (
            "no_target.toml",
            format!(
                "{env}[[objects]]\nbuiltin = \"cfl\"\npose = {{ stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }}\n"
            ),
            &["no object is the target"],
        ),
        (
            "two_targets.toml",
            format!("{env}{GOOD_OBJECT}{}", GOOD_OBJECT.replace("x = 0.0", "x = 0.1")),
            &["[0, 1]", "exactly one"],
        ),
        ("nan.toml", edited("x = 0.0", "x = nan"), &["object 0 (lightbulb)", "NaN"]),
        ("off.toml", edited("x = 0.0", "x = 0.19"), &["object 0 (lightbulb)", "off the worksurface"]),
        (
            "missing.toml",
            edited("builtin = \"lightbulb\"", "mesh = \"nope.obj\""),
            &["object 0 (nope.obj)", "nope.obj"],
        ),
        (
            "bad_mesh.toml",
            edited("builtin = \"lightbulb\"", "mesh = \"broken.obj\""),
            &["object 0 (broken.obj)", "broken.obj"],
        ),
        ("unknown.toml", format!("{env}colour = \"red\"\n{GOOD_OBJECT}"), &["colour"]),
        ("builtin.toml", edited("lightbulb", "teapot"), &["teapot", "not a built-in"]),
        ("index.toml", edited("stable_pose = 0", "stable_pose = 99"), &["stable pose 99 does not exist"]),
        ("halfpose.toml", edited(", yaw_deg = 0.0", ""), &["stable_pose", "together"]),
        ("skew.toml", edited("pose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }", skew), &["not a rotation"]),
        ("env.toml", format!("environment = \"kitchen\"\n{GOOD_OBJECT}"), &["kitchen"]),
    ];
    for (name, text, needles) in &cases {
        let e = load_err(d, name, text);
        for needle in needles.iter() {
            assert!(e.contains(needle), "{name}: no {needle:?} in {e}");
        }
    }
}

#[test]
fn sampled_scene_files_round_trip_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for &kind in EnvironmentKind::ALL {
        let env = Environment::new(kind);
        let file = sample_scene(&env, &ObjectSet::tier(3).unwrap(), 7, &SamplerOptions::default()).unwrap();
        let path = dir.path().join(format!("{kind}.toml"));
        file.write(&path).unwrap();
        let back = SceneFile::read(&path).unwrap();
        assert_eq!(back, file);
        let scene = Scene::load(&path).unwrap();
        assert_eq!(scene.environment, env);
        // Poses are the written transforms, bit for bit.
        for (o, entry) in scene.objects.iter().zip(&file.objects) {
            let written = entry.pose.transform.unwrap();
            let m = rows_of_isometry(&o.pose);
            for r in 0..4 {
                for c in 0..4 {
                    assert!((m[r][c] - written[r][c]).abs() < 1e-15, "{m:?} vs {written:?}");
                }
            }
        }
        // Writing the loaded scene again gives the same text.
        assert_eq!(scene.file.to_toml().unwrap(), std::fs::read_to_string(&path).unwrap());
    }
}

#[test]
fn stable_pose_entries_place_the_centre_of_mass() {
    let file = SceneFile::parse(
        &format!(
            "environment = \"tabletop\"\n{}",
            GOOD_OBJECT.replace("x = 0.0, y = 0.0, yaw_deg = 0.0", "x = 0.05, y = -0.03, yaw_deg = 40.0")
        ),
        Path::new("inline.toml"),
    )
    .unwrap();
    let scene = Scene::from_file(file, Path::new(""), Path::new("inline.toml")).unwrap();
    let com = scene.objects[0].world_center_of_mass();
    assert!((com.x - 0.05).abs() < 1e-12 && (com.y + 0.03).abs() < 1e-12, "{com:?}");
    let lowest = scene.objects[0].world_mesh().bounds().0.z;
    assert!(lowest.abs() < 1e-9, "rests at z = {lowest}");
}

#[test]
fn shipped_scenes_load() {
    for name in [
        "tabletop_tier1",
        "tabletop_tier2",
        "tabletop_tier3",
        "counter_tier1",
        "counter_tier2",
        "counter_tier3",
        "shelf_tier1",
        "shelf_tier2",
        "shelf_tier3",
        "test/open",
        "test/hidden",
        "test/gap",
    ] {
        let scene = Scene::load(repo(&format!("scenes/{name}.toml"))).unwrap();
        assert_eq!(scene.target().label, "lightbulb", "{name}");
    }
}

/// The sampler gives absolute mesh paths; a written scene file stores them
/// relative to its own folder (created if missing), so the folder, moved
/// with its meshes, still loads.
#[test]
fn written_scene_files_keep_mesh_paths_relative_and_survive_a_move() {
    use avplug::scene::environment::box_mesh;
    let root = tempfile::tempdir().unwrap();
    let project = root.path().join("project");
    std::fs::create_dir_all(project.join("meshes")).unwrap();
    avplug::scene::write_obj(project.join("meshes/block.obj"), &box_mesh([-0.025, -0.015, 0.0], [0.025, 0.015, 0.08]))
        .unwrap();
    write(
        &project.join("set.toml"),
        "[[objects]]\nmesh = \"meshes/block.obj\"\ntarget = true\n[[objects]]\nbuiltin = \"cfl\"\ncount = 2\n",
    );
    let set = ObjectSet::read(project.join("set.toml")).unwrap();
    let env = Environment::new(EnvironmentKind::Tabletop);
    let file = sample_scene(&env, &set, 3, &SamplerOptions::default()).unwrap();
    assert!(file.objects[0].mesh.as_ref().unwrap().is_absolute());
    // Two folders that do not exist yet.
    let path = project.join("scenes/new/s.toml");
    file.write(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("mesh = \"../../meshes/block.obj\""), "{text}");
    assert!(!text.contains(project.to_str().unwrap()), "an absolute path is left: {text}");
    let moved = root.path().join("moved");
    std::fs::rename(&project, &moved).unwrap();
    let scene = Scene::load(moved.join("scenes/new/s.toml")).unwrap();
    assert_eq!(scene.objects.len(), 3);
    let size = scene.target().object.model.size();
    assert!((size.z - 0.08).abs() < 1e-6, "{size:?}");
    // The same scene as sampled, the mesh now found in its new place.
    let again = SceneFile::read(moved.join("scenes/new/s.toml")).unwrap();
    assert_eq!(again.objects[1..], file.objects[1..]);
    assert_eq!(again.objects[0].pose, file.objects[0].pose);
}

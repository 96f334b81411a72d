//! The simulated world: environments, scene files, the sampler, rendering,
//! depth noise, recorded frames and the scene/render/inspect CLI.

use std::path::{Path, PathBuf};
use std::process::Command;

use avplug::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use avplug::planner::View;
use avplug::render::bvh::MeshRayCaster;
use avplug::render::{Ray, NO_HIT};
use avplug::scene::environment::box_mesh;
use avplug::scene::file::rows_of_isometry;
use avplug::scene::{
    footprint, object_id, sample_scene, write_obj, Environment, EnvironmentKind, ObjectSet,
    SamplerOptions, Scene, SceneFile, SimScene, ENVIRONMENT_ID,
};
use avplug::sensor::frames::{
    read_frame, read_npy_f32, write_frame, write_npy_f32, DepthFormats, Frame,
};
use avplug::sensor::{DepthImage, DepthNoise, Intrinsics};
use nalgebra::{Isometry3, Point3, Vector3};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn avplug(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_avplug"))
        .args(args)
        .output()
        .expect("run avplug")
}

fn ok(out: &std::process::Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn env_caster(kind: EnvironmentKind) -> MeshRayCaster {
    MeshRayCaster::new(&[Environment::new(kind).mesh().unwrap()]).unwrap()
}

fn sphere_point(polar: f64, azimuth: f64) -> Point3<f64> {
    ViewSphere::new(0.6).unwrap().point(SphericalAngles {
        polar_deg: polar,
        azimuth_deg: azimuth,
    })
}

// ---------------------------------------------------------------- environments

#[test]
fn tabletop_top_is_z0_and_larger_than_the_worksurface() {
    let caster = env_caster(EnvironmentKind::Tabletop);
    for (x, y) in [(0.0, 0.0), (0.2, 0.2), (-0.3, 0.25), (0.5, -0.5)] {
        let hit = caster
            .intersect_one(&Ray::new(Point3::new(x, y, 1.0), -Vector3::z()))
            .expect("table below");
        assert!(
            (hit.distance - 1.0).abs() < 1e-9,
            "top at z = {}",
            1.0 - hit.distance
        );
        assert!((hit.normal - Vector3::z()).norm() < 1e-9);
    }
    // Nothing above the table: every tabletop view sees the origin.
    for polar in [0.0, 30.0, 60.0, 85.0] {
        for az in [-90.0, 0.0, 90.0] {
            let seg = Ray::segment(sphere_point(polar, az), Point3::new(0.0, 0.0, 1e-4));
            assert!(
                !caster.occluded_one(&seg),
                "view ({polar}, {az}) blocked on the tabletop"
            );
        }
    }
}

#[test]
fn counter_cabinet_blocks_exactly_the_views_above_its_bounds() {
    let caster = env_caster(EnvironmentKind::Counter);
    let env = Environment::new(EnvironmentKind::Counter);
    assert_eq!(env.view_bounds, ViewBounds::COUNTER);
    let under = env.cabinet_underside();
    assert!((under - (0.6 * 55f64.to_radians().cos() + 0.005)).abs() < 1e-12);
    let focal_points = [
        Point3::new(0.0, 0.0, 1e-4),
        Point3::new(0.15, 0.15, 1e-4),
        Point3::new(-0.15, -0.15, 1e-4),
    ];
    for az in [-90.0, -45.0, 0.0, 30.0, 90.0] {
        // Allowed views (polar 55..85) see the worksurface under the cabinet.
        for polar in [55.0, 60.0, 70.0, 85.0] {
            for c in &focal_points {
                assert!(
                    !caster.occluded_one(&Ray::segment(sphere_point(polar, az), *c)),
                    "({polar}, {az}) to {c:?} blocked"
                );
            }
        }
        // Higher views put the camera inside the cabinet: blocked.
        for polar in [0.0, 20.0, 40.0, 50.0, 54.0] {
            let p = sphere_point(polar, az);
            assert!(
                p.z > under,
                "polar {polar}: camera at z = {} is under the cabinet",
                p.z
            );
            let seg = Ray::segment(p, focal_points[0]);
            assert!(caster.occluded_one(&seg), "({polar}, {az}) not blocked");
        }
    }
    // The back wall stands behind the worksurface (the -x side).
    let hit = caster
        .intersect_one(&Ray::new(Point3::new(0.0, 0.0, 0.1), -Vector3::x()))
        .unwrap();
    assert!(
        (hit.distance - 0.25).abs() < 1e-9,
        "wall at x = {}",
        -hit.distance
    );
}

// ---------------------------------------------------------------- scene files

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

const GOOD_OBJECT: &str = "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\npose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }\n";

fn load_err(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    write(&path, text);
    let err = Scene::load(&path)
        .expect_err(&format!("{name} should not load"))
        .to_string();
    assert!(err.contains(name), "error does not name the file: {err}");
    err
}

#[test]
fn scene_files_with_defects_get_errors_naming_file_object_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let env = "environment = \"tabletop\"\n";
    let e = load_err(d, "no_target.toml", &format!("{env}[[objects]]\nbuiltin = \"cfl\"\npose = {{ stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }}\n"));
    assert!(e.contains("no object is the target"), "{e}");
    let e = load_err(
        d,
        "two_targets.toml",
        &format!(
            "{env}{GOOD_OBJECT}{}",
            GOOD_OBJECT.replace("x = 0.0", "x = 0.1")
        ),
    );
    assert!(e.contains("[0, 1]") && e.contains("exactly one"), "{e}");
    let e = load_err(
        d,
        "nan.toml",
        &format!("{env}{}", GOOD_OBJECT.replace("x = 0.0", "x = nan")),
    );
    assert!(
        e.contains("object 0 (lightbulb)") && e.contains("NaN"),
        "{e}"
    );
    let e = load_err(
        d,
        "off.toml",
        &format!("{env}{}", GOOD_OBJECT.replace("x = 0.0", "x = 0.19")),
    );
    assert!(
        e.contains("object 0 (lightbulb)") && e.contains("off the worksurface"),
        "{e}"
    );
    let e = load_err(
        d,
        "missing.toml",
        &format!(
            "{env}{}",
            GOOD_OBJECT.replace("builtin = \"lightbulb\"", "mesh = \"nope.obj\"")
        ),
    );
    assert!(
        e.contains("object 0 (nope.obj)") && e.contains("nope.obj"),
        "{e}"
    );
    write(
        &d.join("broken.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let e = load_err(
        d,
        "bad_mesh.toml",
        &format!(
            "{env}{}",
            GOOD_OBJECT.replace("builtin = \"lightbulb\"", "mesh = \"broken.obj\"")
        ),
    );
    assert!(
        e.contains("object 0 (broken.obj)") && e.contains("broken.obj"),
        "{e}"
    );
    let e = load_err(
        d,
        "unknown.toml",
        &format!("{env}colour = \"red\"\n{GOOD_OBJECT}"),
    );
    assert!(e.contains("colour"), "{e}");
    let e = load_err(
        d,
        "builtin.toml",
        &format!("{env}{}", GOOD_OBJECT.replace("lightbulb", "teapot")),
    );
    assert!(e.contains("teapot") && e.contains("not a built-in"), "{e}");
    let e = load_err(
        d,
        "index.toml",
        &format!(
            "{env}{}",
            GOOD_OBJECT.replace("stable_pose = 0", "stable_pose = 99")
        ),
    );
    assert!(e.contains("stable pose 99 does not exist"), "{e}");
    let e = load_err(
        d,
        "halfpose.toml",
        &format!("{env}{}", GOOD_OBJECT.replace(", yaw_deg = 0.0", "")),
    );
    assert!(e.contains("stable_pose") && e.contains("together"), "{e}");
    let skew = "pose = { transform = [[1.0, 0.5, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] }";
    let e = load_err(
        d,
        "skew.toml",
        &format!(
            "{env}{}",
            GOOD_OBJECT.replace(
                "pose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 0.0 }",
                skew
            )
        ),
    );
    assert!(e.contains("not a rotation"), "{e}");
    let e = load_err(
        d,
        "env.toml",
        &format!("environment = \"kitchen\"\n{GOOD_OBJECT}"),
    );
    assert!(e.contains("kitchen"), "{e}");
}

#[test]
fn sampled_scene_files_round_trip_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for kind in EnvironmentKind::ALL {
        let env = Environment::new(kind);
        let file = sample_scene(
            &env,
            &ObjectSet::tier(3).unwrap(),
            7,
            &SamplerOptions::default(),
        )
        .unwrap();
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
                    assert!(
                        (m[r][c] - written[r][c]).abs() < 1e-15,
                        "{m:?} vs {written:?}"
                    );
                }
            }
        }
        // Writing the loaded scene again gives the same text.
        assert_eq!(
            scene.file.to_toml().unwrap(),
            std::fs::read_to_string(&path).unwrap()
        );
    }
}

#[test]
fn stable_pose_entries_place_the_centre_of_mass() {
    let file = SceneFile::parse(
        &format!(
            "environment = \"tabletop\"\n{}",
            GOOD_OBJECT.replace(
                "x = 0.0, y = 0.0, yaw_deg = 0.0",
                "x = 0.05, y = -0.03, yaw_deg = 40.0"
            )
        ),
        Path::new("inline.toml"),
    )
    .unwrap();
    let scene = Scene::from_file(file, Path::new(""), Path::new("inline.toml")).unwrap();
    let com = scene.objects[0].world_center_of_mass();
    assert!(
        (com.x - 0.05).abs() < 1e-12 && (com.y + 0.03).abs() < 1e-12,
        "{com:?}"
    );
    let lowest = scene.objects[0].world_mesh().bounds().0.z;
    assert!(lowest.abs() < 1e-9, "rests at z = {lowest}");
}

// ---------------------------------------------------------------- sampler

/// Whether `p` is strictly inside the convex hull with these vertices (by its faces).
fn inside_hull(hull: &avplug::scene::ConvexHull3, p: &Point3<f64>) -> bool {
    hull.triangles.iter().all(|t| {
        let [a, b, c] = t.map(|k| hull.vertices[k as usize]);
        let n = (b - a).cross(&(c - a)).normalize();
        n.dot(&(p - a)) < -1e-6
    })
}

#[test]
fn tiers_have_the_papers_objects() {
    let count = |set: &ObjectSet, name: &str| {
        set.objects
            .iter()
            .filter(|o| o.builtin.as_deref() == Some(name))
            .map(|o| o.count)
            .sum::<usize>()
    };
    let expect = [
        (
            1,
            [
                ("flashlight", 2),
                ("spray_bottle", 2),
                ("cfl", 5),
                ("fire_extinguisher", 0),
            ],
        ),
        (
            2,
            [
                ("flashlight", 0),
                ("spray_bottle", 2),
                ("cfl", 5),
                ("fire_extinguisher", 2),
            ],
        ),
        (
            3,
            [
                ("flashlight", 2),
                ("spray_bottle", 2),
                ("cfl", 3),
                ("fire_extinguisher", 2),
            ],
        ),
    ];
    for (tier, counts) in expect {
        let set = ObjectSet::tier(tier).unwrap();
        assert_eq!(set.len(), 10, "tier {tier}");
        for (name, n) in counts {
            assert_eq!(count(&set, name), n, "tier {tier} {name}");
        }
        let target: Vec<_> = set.objects.iter().filter(|o| o.target).collect();
        assert_eq!(target.len(), 1);
        assert_eq!(target[0].builtin.as_deref(), Some("lightbulb"));
    }
    assert!(ObjectSet::tier(4).is_err());
}

#[test]
fn sampled_scenes_never_interpenetrate_and_stay_on_the_worksurface() {
    // Each object part's convex hull, placed: no mesh vertex of one object
    // may lie inside a part hull of another (objects are unions of parts).
    for tier in 1..=3 {
        let set = ObjectSet::tier(tier).unwrap();
        for seed in 0..12u64 {
            let kind = if seed % 2 == 0 {
                EnvironmentKind::Tabletop
            } else {
                EnvironmentKind::Counter
            };
            let env = Environment::new(kind);
            let file = sample_scene(&env, &set, seed, &SamplerOptions::default()).unwrap();
            let scene = Scene::from_file(file, Path::new(""), Path::new("sampled")).unwrap();
            assert_eq!(scene.objects.len(), 10);
            assert_eq!(scene.target().label, "lightbulb");
            let meshes: Vec<_> = scene.objects.iter().map(|o| o.world_mesh()).collect();
            let hulls: Vec<Vec<avplug::scene::ConvexHull3>> = scene
                .objects
                .iter()
                .map(|o| {
                    o.object
                        .model
                        .parts
                        .iter()
                        .map(|p| {
                            avplug::scene::convex_hull_3d(
                                "part",
                                &p.mesh.transformed(&o.pose).vertices,
                            )
                            .unwrap()
                        })
                        .collect()
                })
                .collect();
            for (i, mesh) in meshes.iter().enumerate() {
                let (lo, hi) = mesh.bounds();
                assert!(
                    lo.z.abs() < 1e-9,
                    "tier {tier} seed {seed} object {i} rests at z = {}",
                    lo.z
                );
                assert!(
                    lo.x >= -0.2 - 1e-9
                        && hi.x <= 0.2 + 1e-9
                        && lo.y >= -0.2 - 1e-9
                        && hi.y <= 0.2 + 1e-9,
                    "tier {tier} seed {seed} object {i} hangs over the edge: {lo:?} {hi:?}"
                );
                for (j, parts) in hulls.iter().enumerate() {
                    if i == j {
                        continue;
                    }
                    // Every 3rd vertex keeps the test quick; meshes are dense.
                    for v in mesh.vertices.iter().step_by(3) {
                        assert!(
                            !parts.iter().any(|h| inside_hull(h, v)),
                            "tier {tier} seed {seed}: a vertex of object {i} is inside object {j}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn sampling_is_seeded_and_follows_pose_probabilities() {
    let env = Environment::new(EnvironmentKind::Tabletop);
    let set = ObjectSet::tier(1).unwrap();
    let a = sample_scene(&env, &set, 3, &SamplerOptions::default()).unwrap();
    let b = sample_scene(&env, &set, 3, &SamplerOptions::default()).unwrap();
    let c = sample_scene(&env, &set, 4, &SamplerOptions::default()).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    // The target alone on the worksurface: its poses come up with their
    // probabilities and its positions fill the worksurface uniformly.
    let lonely = ObjectSet::parse(
        "[[objects]]\nbuiltin = \"cfl\"\ntarget = true\n",
        Path::new("one.toml"),
        Path::new(""),
    )
    .unwrap();
    let cfl = avplug::scene::PlaceableObject::builtin(avplug::scene::BuiltinObject::Cfl).unwrap();
    let mut hits = vec![0usize; cfl.poses.len()];
    let mut quadrants = [0usize; 4];
    let n = 600;
    for seed in 0..n {
        let file = sample_scene(&env, &lonely, seed, &SamplerOptions::default()).unwrap();
        let scene = Scene::from_file(file, Path::new(""), Path::new("one")).unwrap();
        let o = &scene.objects[0];
        let k = cfl
            .poses
            .iter()
            .position(|p| (o.pose.rotation * p.normal).z < -1.0 + 1e-9)
            .expect("rests on a stable pose");
        hits[k] += 1;
        let com = o.world_center_of_mass();
        quadrants[(com.x > 0.0) as usize + 2 * (com.y > 0.0) as usize] += 1;
    }
    for (k, p) in cfl.poses.iter().enumerate() {
        let expected = p.probability * n as f64;
        let sd = (expected * (1.0 - p.probability)).sqrt();
        assert!(
            (hits[k] as f64 - expected).abs() < 4.0 * sd + 1.0,
            "pose {k}: {} of {n}, expected {expected:.0}",
            hits[k]
        );
    }
    for q in quadrants {
        assert!(
            (q as f64 - n as f64 / 4.0).abs() < 4.0 * (n as f64 * 0.1875).sqrt(),
            "quadrants {quadrants:?}"
        );
    }
}

#[test]
fn an_impossible_object_set_fails_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crowd.toml");
    write(&path, "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\n[[objects]]\nbox = [0.15, 0.15, 0.1]\ncount = 9\n");
    let set = ObjectSet::read(&path).unwrap();
    let options = SamplerOptions { tries_per_object: 50, backtracks: 20, gap: 0.001, ..SamplerOptions::default() };
    let err = sample_scene(
        &Environment::new(EnvironmentKind::Tabletop),
        &set,
        0,
        &options,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("could not place all 10 objects"), "{err}");
    write(&path, "[[objects]]\nbuiltin = \"cfl\"\ncount = 2\n");
    let err = ObjectSet::read(&path).unwrap_err().to_string();
    assert!(
        err.contains("crowd.toml") && err.contains("target"),
        "{err}"
    );
}

// ---------------------------------------------------------------- rendering

fn view(polar: f64, azimuth: f64) -> View {
    View::on_sphere(
        &ViewSphere::new(0.6).unwrap(),
        SphericalAngles {
            polar_deg: polar,
            azimuth_deg: azimuth,
        },
        Point3::origin(),
    )
}

#[test]
fn renders_have_depth_ids_and_a_target_mask_consistent_with_the_geometry() {
    let sim = SimScene::load(repo("scenes/tabletop_tier1.toml")).unwrap();
    let v = view(40.0, 20.0);
    let obs = sim.render(&v).unwrap();
    let i = obs.intrinsics;
    assert_eq!((i.width, i.height), (640, 480));
    assert_eq!(obs.depth.depth.len(), 640 * 480);
    // The mask is exactly the target's id.
    for (m, id) in obs.target_mask.iter().zip(&obs.ids) {
        assert_eq!(*m, *id == sim.target_id());
    }
    assert!(
        obs.target_pixels() > 200,
        "target shows {} pixels",
        obs.target_pixels()
    );
    // Table pixels deproject onto z = 0, object pixels onto their object's box.
    let points = obs.points().unwrap();
    let ids: Vec<u32> = obs
        .ids
        .iter()
        .zip(&obs.depth.depth)
        .filter(|(_, d)| **d != 0.0)
        .map(|(id, _)| *id)
        .collect();
    assert_eq!(points.len(), ids.len());
    let boxes: Vec<_> = sim
        .scene()
        .objects
        .iter()
        .map(|o| o.world_mesh().bounds())
        .collect();
    for (p, id) in points.iter().zip(&ids) {
        if *id == ENVIRONMENT_ID {
            assert!(p.z.abs() < 1e-4, "table point at z = {}", p.z);
        } else {
            let (lo, hi) = boxes[*id as usize - 1];
            assert!(
                p.iter()
                    .zip(lo.iter().zip(hi.iter()))
                    .all(|(c, (l, h))| *c > l - 1e-4 && *c < h + 1e-4),
                "{p:?} outside object {id}"
            );
        }
    }
    let target = obs.target_points().unwrap();
    assert_eq!(target.len(), obs.target_pixels());
    // Depth is the camera z: the principal ray, on the table, meets the focal point.
    let centre = obs.depth.depth[240 * 640 + 320] as f64;
    let pose = v.pose().unwrap();
    let p = pose * Point3::from(i.pixel_ray(320.0, 240.0) * centre);
    assert!(p.z.abs() < 1e-3 || obs.ids[240 * 640 + 320] != ENVIRONMENT_ID);
    // Views from a pose and from a View agree; renders are exact without noise.
    assert_eq!(sim.render_from(&pose).unwrap(), obs);
    assert_eq!(sim.render(&v).unwrap(), obs);
}

#[test]
fn top_down_view_of_the_bare_table_has_depth_equal_to_the_radius() {
    let sim = SimScene::load(repo("scenes/test/hidden.toml")).unwrap();
    // Looking straight down from the pole: nothing stands at the origin.
    let v = view(0.0, 0.0);
    let obs = sim.render(&v).unwrap();
    let c = 240 * 640 + 320;
    assert_eq!(obs.ids[c], ENVIRONMENT_ID);
    assert!(
        (obs.depth.depth[c] - 0.6).abs() < 1e-5,
        "{}",
        obs.depth.depth[c]
    );
    // Looking up sees nothing: no return and no id.
    let up = Isometry3::face_towards(
        &Point3::new(0.0, 0.0, 0.5),
        &Point3::new(0.0, 0.0, 2.0),
        &Vector3::x(),
    );
    let obs = sim.render_from(&up).unwrap();
    assert!(obs.depth.depth.iter().all(|d| *d == DepthImage::NO_RETURN));
    assert!(obs.ids.iter().all(|id| *id == NO_HIT));
}

#[test]
fn test_scenes_hide_and_reveal_the_target_as_documented() {
    let open = SimScene::load(repo("scenes/test/open.toml")).unwrap();
    for (p, a) in [(0.0, 0.0), (45.0, -90.0), (60.0, 0.0), (85.0, 90.0)] {
        assert!(
            open.render(&view(p, a)).unwrap().target_pixels() > 1000,
            "open scene from ({p}, {a})"
        );
    }
    let hidden = SimScene::load(repo("scenes/test/hidden.toml")).unwrap();
    for p in [30.0, 45.0, 60.0, 85.0] {
        assert_eq!(
            hidden.render(&view(p, 0.0)).unwrap().target_pixels(),
            0,
            "hidden scene from polar {p}"
        );
    }
    for (p, a) in [(0.0, 0.0), (60.0, 90.0), (60.0, -90.0)] {
        assert!(
            hidden.render(&view(p, a)).unwrap().target_pixels() > 1000,
            "hidden scene from ({p}, {a})"
        );
    }
    let gap = SimScene::load(repo("scenes/test/gap.toml")).unwrap();
    // Counter views (polar 55..85): only those through the gap see the bulb.
    for (p, a) in [(70.0, 60.0), (60.0, -45.0), (85.0, 90.0), (55.0, -90.0)] {
        assert_eq!(
            gap.render(&view(p, a)).unwrap().target_pixels(),
            0,
            "gap scene from ({p}, {a})"
        );
    }
    for (p, a) in [(70.0, 0.0), (60.0, 5.0), (80.0, -5.0)] {
        assert!(
            gap.render(&view(p, a)).unwrap().target_pixels() > 500,
            "gap scene from ({p}, {a})"
        );
    }
    // Visibility by surface: a lying bulb in the open shows close to half its surface.
    let vis = open.target_visibility(&view(0.0, 0.0), 4000, 1).unwrap();
    assert!(
        vis.surface_fraction > 0.3 && vis.surface_fraction < 0.55,
        "{vis:?}"
    );
    assert_eq!(vis.pixels, vis.parts.iter().map(|p| p.1).sum::<usize>());
    assert_eq!(
        hidden
            .target_visibility(&view(60.0, 0.0), 4000, 1)
            .unwrap()
            .surface_fraction,
        0.0
    );
}

#[test]
fn geometry_ids_are_stable_per_object() {
    let sim = SimScene::load(repo("scenes/tabletop_tier2.toml")).unwrap();
    assert_eq!(sim.target_id(), object_id(sim.scene().target));
    let obs = sim.render(&view(0.0, 0.0)).unwrap();
    let mut seen: Vec<u32> = obs.ids.iter().copied().filter(|&i| i != NO_HIT).collect();
    seen.sort_unstable();
    seen.dedup();
    assert!(seen
        .iter()
        .all(|&id| id as usize <= sim.scene().objects.len()));
    assert!(seen.len() >= 8, "top view sees ids {seen:?}");
    // Each object's id hits only inside its own bounding box.
    let points = obs
        .depth
        .deproject(&obs.intrinsics, &obs.world_from_camera, None)
        .unwrap();
    let ids: Vec<u32> = obs
        .ids
        .iter()
        .zip(&obs.depth.depth)
        .filter(|(_, d)| **d != 0.0)
        .map(|(id, _)| *id)
        .collect();
    for (k, o) in sim.scene().objects.iter().enumerate() {
        let (lo, hi) = o.world_mesh().bounds();
        for (p, _) in points
            .iter()
            .zip(&ids)
            .filter(|(_, id)| **id == object_id(k))
        {
            assert!(
                p.x > lo.x - 1e-4 && p.x < hi.x + 1e-4 && p.y > lo.y - 1e-4 && p.y < hi.y + 1e-4
            );
        }
    }
}

#[test]
fn footprints_of_scene_objects_match_their_meshes() {
    let scene = Scene::load(repo("scenes/tabletop_tier3.toml")).unwrap();
    for o in &scene.objects {
        let fp = o.footprint().unwrap();
        let from_mesh = footprint(&o.object.model.mesh.vertices, &o.pose, 0.0).unwrap();
        assert!((fp.area() - from_mesh.area()).abs() < 1e-9);
    }
}

// ---------------------------------------------------------------- noise

#[test]
fn depth_noise_grows_with_depth_squared_and_drops_pixels() {
    let noise = DepthNoise {
        dropout: 0.0,
        edge_dropout: 0.0,
        ..DepthNoise::default()
    };
    for z in [0.5f32, 1.0, 2.0] {
        let flat = DepthImage {
            width: 400,
            height: 250,
            depth: vec![z; 100_000],
        };
        let noisy = noise.apply(&flat, 9).unwrap();
        let n = noisy.depth.len() as f64;
        let mean = noisy.depth.iter().map(|d| *d as f64).sum::<f64>() / n;
        let sd = (noisy
            .depth
            .iter()
            .map(|d| (*d as f64 - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        let expected = noise.sigma(z as f64);
        assert!(
            (mean - z as f64).abs() < 5.0 * expected / n.sqrt() + 1e-6,
            "mean {mean} at {z}"
        );
        assert!(
            (sd / expected - 1.0).abs() < 0.03,
            "sd {sd} vs {expected} at {z}"
        );
    }
    assert!((noise.sigma(2.0) - (0.0012 + 0.0019 * 1.6f64.powi(2))).abs() < 1e-12);
    // Dropout: random everywhere, more on edges; the same seed gives the same frame.
    let dropping = DepthNoise {
        dropout: 0.1,
        edge_dropout: 1.0,
        ..DepthNoise::default()
    };
    let mut step = vec![1.0f32; 100 * 100];
    for (i, d) in step.iter_mut().enumerate() {
        if i % 100 >= 50 {
            *d = 1.5;
        }
    }
    let image = DepthImage {
        width: 100,
        height: 100,
        depth: step,
    };
    let a = dropping.apply(&image, 1).unwrap();
    assert_eq!(a, dropping.apply(&image, 1).unwrap());
    assert_ne!(a, dropping.apply(&image, 2).unwrap());
    for row in 0..100 {
        assert_eq!(a.depth[row * 100 + 49], 0.0);
        assert_eq!(a.depth[row * 100 + 50], 0.0);
    }
    let interior: Vec<f32> = (0..100 * 100)
        .filter(|i| (i % 100) < 40)
        .map(|i| a.depth[i])
        .collect();
    let dropped = interior.iter().filter(|d| **d == 0.0).count() as f64 / interior.len() as f64;
    assert!((dropped - 0.1).abs() < 0.02, "dropout {dropped}");
    assert!(DepthNoise {
        dropout: 1.5,
        ..DepthNoise::default()
    }
    .apply(&image, 0)
    .is_err());
}

// ---------------------------------------------------------------- recorded frames

fn small_frame() -> Frame {
    let intrinsics = Intrinsics {
        width: 4,
        height: 3,
        fx: 10.0,
        fy: 11.0,
        cx: 1.5,
        cy: 1.0,
    };
    let depth = vec![
        0.0, 0.5, 0.75, 1.0, 1.25, 1.2345, 0.0, 2.0, 3.0, 4.0, 0.001, 65.0,
    ];
    let mask = depth.iter().map(|d| *d > 1.0).collect();
    let world_from_camera = view(30.0, 10.0).pose().unwrap();
    Frame {
        intrinsics,
        world_from_camera,
        depth: DepthImage {
            width: 4,
            height: 3,
            depth,
        },
        mask,
    }
}

#[test]
fn frames_round_trip_through_png_and_npy() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    let back = read_frame(dir.path()).unwrap();
    // depth.npy is read when present: exact.
    assert_eq!(back.depth, frame.depth);
    assert_eq!(back.mask, frame.mask);
    assert_eq!(back.intrinsics, frame.intrinsics);
    assert!(
        (back.world_from_camera.to_homogeneous() - frame.world_from_camera.to_homogeneous())
            .abs()
            .max()
            < 1e-12
    );
    // PNG only: millimetres.
    std::fs::remove_file(dir.path().join("depth.npy")).unwrap();
    let back = read_frame(dir.path()).unwrap();
    for (a, b) in back.depth.depth.iter().zip(&frame.depth.depth) {
        assert!((a - b).abs() <= 0.0005 + 1e-6, "{a} vs {b}");
        assert_eq!(*a == 0.0, *b == 0.0);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("camera.json")).unwrap())
            .unwrap();
    for key in ["width", "height", "fx", "fy", "cx", "cy", "T_world_camera"] {
        assert!(json.get(key).is_some(), "camera.json lacks {key}");
    }
    let (shape, values) = {
        write_npy_f32(&dir.path().join("x.npy"), 3, 4, &frame.depth.depth).unwrap();
        read_npy_f32(&dir.path().join("x.npy")).unwrap()
    };
    assert_eq!(shape, (3, 4));
    assert_eq!(values, frame.depth.depth);
    // The header is numpy's: magic, version 1.0, 64-byte aligned.
    let bytes = std::fs::read(dir.path().join("x.npy")).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + header_len) % 64, 0);
    assert!(std::str::from_utf8(&bytes[10..10 + header_len])
        .unwrap()
        .contains("'shape': (3, 4)"));
}

/// A `.npy` file with the given header fields and data bytes (format 1.0, or
/// 2.0 with `wide`).
fn npy_bytes(descr: &str, fortran: bool, shape: &str, data: &[u8], wide: bool) -> Vec<u8> {
    let fortran = if fortran { "True" } else { "False" };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
    let before = if wide { 12 } else { 10 };
    header.push_str(&" ".repeat((64 - (before + header.len() + 1) % 64) % 64));
    header.push('\n');
    let mut bytes = b"\x93NUMPY".to_vec();
    if wide {
        bytes.extend_from_slice(&[2, 0]);
        bytes.extend_from_slice(&(header.len() as u32).to_le_bytes());
    } else {
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    }
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

#[test]
fn npy_depth_reads_float32_and_float64_in_either_byte_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npy");
    let values: Vec<f64> = (0..6).map(|i| 0.25 * f64::from(i) + 0.1).collect();
    let expected: Vec<f32> = values.iter().map(|&v| v as f32).collect();
    let cases: [(&str, Vec<u8>, bool); 5] = [
        ("<f4", expected.iter().flat_map(|v| v.to_le_bytes()).collect(), false),
        (">f4", expected.iter().flat_map(|v| v.to_be_bytes()).collect(), false),
        ("<f8", values.iter().flat_map(|v| v.to_le_bytes()).collect(), false),
        (">f8", values.iter().flat_map(|v| v.to_be_bytes()).collect(), false),
        ("<f4", expected.iter().flat_map(|v| v.to_le_bytes()).collect(), true),
    ];
    for (descr, data, wide) in cases {
        std::fs::write(&path, npy_bytes(descr, false, "(2, 3)", &data, wide)).unwrap();
        let (shape, read) = read_npy_f32(&path).unwrap();
        assert_eq!(shape, (2, 3), "{descr}");
        assert_eq!(read, expected, "{descr}");
    }
    let f4: Vec<u8> = expected.iter().flat_map(|v| v.to_le_bytes()).collect();
    let bad: [(Vec<u8>, &str); 5] = [
        (npy_bytes("<i4", false, "(2, 3)", &f4, false), "dtype"),
        (npy_bytes("<f4", true, "(2, 3)", &f4, false), "Fortran"),
        (npy_bytes("<f4", false, "(6,)", &f4, false), "not 2-D"),
        (npy_bytes("<f4", false, "(2, 3)", &f4[..20], false), "data bytes"),
        (b"PK\x03\x04 not an npy file".to_vec(), "magic"),
    ];
    for (bytes, what) in bad {
        std::fs::write(&path, bytes).unwrap();
        let err = read_npy_f32(&path).unwrap_err().to_string();
        assert!(err.contains("d.npy") && err.contains(what), "{what}: {err}");
    }
}

#[test]
fn bad_frames_get_errors_naming_the_file_and_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let mut frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    frame.depth.depth[6] = f32::NAN;
    write_npy_f32(&dir.path().join("depth.npy"), 3, 4, &frame.depth.depth).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("depth.npy") && err.contains("pixel (2, 1)") && err.contains("NaN"),
        "{err}"
    );
    write_npy_f32(
        &dir.path().join("depth.npy"),
        4,
        3,
        &small_frame().depth.depth,
    )
    .unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("depth.npy") && err.contains("3x4") && err.contains("4x3"),
        "{err}"
    );
    std::fs::remove_file(dir.path().join("depth.npy")).unwrap();
    image::GrayImage::new(4, 3)
        .save(dir.path().join("depth.png"))
        .unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("depth.png") && err.contains("16-bit"), "{err}");
    write_frame(
        dir.path(),
        &small_frame(),
        DepthFormats {
            png: true,
            npy: false,
        },
    )
    .unwrap();
    image::GrayImage::new(5, 3)
        .save(dir.path().join("mask.png"))
        .unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("mask.png") && err.contains("5x3"), "{err}");
    let cam = dir.path().join("camera.json");
    std::fs::write(&cam, r#"{"width": 4, "height": 3, "fx": 10, "fy": 10, "cx": 1, "cy": 1, "T_world_camera": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("camera.json") && err.contains("T_world_camera"),
        "{err}"
    );
}

// ---------------------------------------------------------------- CLI

#[test]
fn cli_samples_renders_and_inspects_a_builtin_scene() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("t2.toml");
    let s = scene.to_str().unwrap();
    ok(&avplug(&[
        "scene", "sample", "--env", "counter", "--tier", "2", "--seed", "5", "--out", s,
    ]));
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
    let stdout = ok(&avplug(&[
        "render", s, "--view", "60,-20", "--focal", "0.05,0", "--out", o,
    ]));
    assert!(stdout.contains("target pixels"));
    for f in [
        "depth.png",
        "depth.npy",
        "mask.png",
        "camera.json",
        "ids.png",
        "preview.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let frame = read_frame(&out).unwrap();
    let sim = SimScene::load(&scene).unwrap();
    let v = View::on_sphere(
        &ViewSphere::new(0.6).unwrap(),
        SphericalAngles {
            polar_deg: 60.0,
            azimuth_deg: -20.0,
        },
        Point3::new(0.05, 0.0, 0.0),
    );
    let obs = sim.render(&v).unwrap();
    assert_eq!(frame.depth, obs.depth);
    assert_eq!(frame.mask, obs.target_mask);
    let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
    for (a, b) in ids.as_raw().iter().zip(&obs.ids) {
        assert_eq!(*a as u32, if *b == NO_HIT { 65535 } else { *b });
    }
    let preview = image::open(out.join("preview.png")).unwrap().into_rgb8();
    assert_eq!(preview.dimensions(), (640, 480));
    // Target pixels are red in the preview.
    let i = obs
        .target_mask
        .iter()
        .position(|m| *m)
        .expect("target visible");
    let px = preview.get_pixel(i as u32 % 640, i as u32 / 640);
    assert!(px[0] > 2 * px[1] && px[0] > 2 * px[2], "{px:?}");
    let stdout = ok(&avplug(&[
        "inspect", s, "--view", "60,-20", "--focal", "0.05,0",
    ]));
    assert!(
        stdout.contains("<- target")
            && stdout.contains("fire_extinguisher")
            && stdout.contains("glass bulb"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("target {} pixels", obs.target_pixels())),
        "{stdout}"
    );
    // A view inside the counter's cabinet renders, with a warning.
    let out2 = avplug(&[
        "render",
        s,
        "--view",
        "20,0",
        "--out",
        dir.path().join("blocked").to_str().unwrap(),
    ]);
    assert!(out2.status.success());
    assert!(String::from_utf8_lossy(&out2.stderr).contains("outside the scene's bounds"));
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
    assert!(
        (size.x - 0.05).abs() < 1e-9 && (size.z - 0.08).abs() < 1e-9,
        "{size:?}"
    );
    let out = dir.path().join("frame");
    ok(&avplug(&[
        "render",
        s,
        "--view",
        "0,0",
        "--out",
        out.to_str().unwrap(),
    ]));
    let frame = read_frame(&out).unwrap();
    assert!(frame.mask.iter().filter(|m| **m).count() > 500);
    let stdout = ok(&avplug(&["inspect", s, "--view", "0,0"]));
    assert!(
        stdout.contains("block.obj") && stdout.contains("body"),
        "{stdout}"
    );
    // A scene file with a relative mesh path next to it.
    std::fs::copy(
        dir.path().join("block.obj"),
        dir.path().join("sub").join("block.obj"),
    )
    .unwrap();
    let rel = dir.path().join("sub").join("rel.toml");
    write(&rel, "environment = \"tabletop\"\n[[objects]]\nmesh = \"block.obj\"\nscale = 0.001\ntarget = true\npose = { stable_pose = 0, x = 0.0, y = 0.0, yaw_deg = 10.0 }\n");
    ok(&avplug(&["inspect", rel.to_str().unwrap()]));
}

#[test]
fn cli_rejects_bad_scene_files_and_arguments_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    write(
        &bad,
        &format!("environment = \"tabletop\"\n{GOOD_OBJECT}{GOOD_OBJECT}"),
    );
    for cmd in [
        vec![
            "render",
            bad.to_str().unwrap(),
            "--view",
            "30,0",
            "--out",
            dir.path().to_str().unwrap(),
        ],
        vec!["inspect", bad.to_str().unwrap()],
    ] {
        let out = avplug(&cmd);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("bad.toml") && err.contains("target"), "{err}");
    }
    let good = repo("scenes/test/open.toml");
    let out = avplug(&[
        "render",
        good.to_str().unwrap(),
        "--view",
        "30",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--view"));
    let out = avplug(&[
        "scene",
        "sample",
        "--tier",
        "7",
        "--out",
        dir.path().join("x.toml").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("tier"));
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
        "test/open",
        "test/hidden",
        "test/gap",
    ] {
        let scene = Scene::load(repo(&format!("scenes/{name}.toml"))).unwrap();
        assert_eq!(scene.target().label, "lightbulb", "{name}");
    }
}

#[test]
fn upright_clutter_stands_and_the_target_keeps_its_stable_pose() {
    use avplug::scene::PoseDraw;
    let env = Environment::new(EnvironmentKind::Tabletop);
    let options = SamplerOptions { occluder_poses: PoseDraw::Upright, ..SamplerOptions::default() };
    for seed in 0..4 {
        let file = sample_scene(&env, &ObjectSet::tier(2).unwrap(), seed, &options).unwrap();
        let scene = avplug::scene::Scene::from_file(file, std::path::Path::new(""), std::path::Path::new("sampled")).unwrap();
        for (k, o) in scene.objects.iter().enumerate() {
            let tilt = (o.pose.rotation * nalgebra::Vector3::z()).z;
            let has_upright = o.object.poses.iter().any(|p| (p.transform.rotation * nalgebra::Vector3::z()).z > 0.98);
            if k != scene.target && has_upright {
                assert!(tilt > 0.98, "seed {seed}: {} tilted (z . z = {tilt})", o.label);
            }
        }
    }
}

//! The scene sampler: the paper's object tiers, placements without
//! interpenetration, seeding, pose probabilities and impossible object sets.

use std::path::Path;

use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene};
use nalgebra::Point3;

use crate::support::write;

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
        set.objects.iter().filter(|o| o.builtin.as_deref() == Some(name)).map(|o| o.count).sum::<usize>()
    };
    let expect = [
        (1, [("flashlight", 2), ("spray_bottle", 2), ("cfl", 5), ("fire_extinguisher", 0)]),
        (2, [("flashlight", 0), ("spray_bottle", 2), ("cfl", 5), ("fire_extinguisher", 2)]),
        (3, [("flashlight", 2), ("spray_bottle", 2), ("cfl", 3), ("fire_extinguisher", 2)]),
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
            let kind = if seed % 2 == 0 { EnvironmentKind::Tabletop } else { EnvironmentKind::Counter };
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
                        .map(|p| avplug::scene::convex_hull_3d("part", &p.mesh.transformed(&o.pose).vertices).unwrap())
                        .collect()
                })
                .collect();
            for (i, mesh) in meshes.iter().enumerate() {
                let (lo, hi) = mesh.bounds();
                assert!(lo.z.abs() < 1e-9, "tier {tier} seed {seed} object {i} rests at z = {}", lo.z);
                assert!(
                    lo.x >= -0.2 - 1e-9 && hi.x <= 0.2 + 1e-9 && lo.y >= -0.2 - 1e-9 && hi.y <= 0.2 + 1e-9,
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
    let lonely =
        ObjectSet::parse("[[objects]]\nbuiltin = \"cfl\"\ntarget = true\n", Path::new("one.toml"), Path::new(""))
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
        assert!((q as f64 - n as f64 / 4.0).abs() < 4.0 * (n as f64 * 0.1875).sqrt(), "quadrants {quadrants:?}");
    }
}

#[test]
fn an_impossible_object_set_fails_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crowd.toml");
    write(
        &path,
        "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\n[[objects]]\nbox = [0.15, 0.15, 0.1]\ncount = 9\n",
    );
    let set = ObjectSet::read(&path).unwrap();
    let options = SamplerOptions { tries_per_object: 50, backtracks: 20, gap: 0.001, ..SamplerOptions::default() };
    let err = sample_scene(&Environment::new(EnvironmentKind::Tabletop), &set, 0, &options).unwrap_err().to_string();
    assert!(err.contains("could not place all 10 objects"), "{err}");
    write(&path, "[[objects]]\nbuiltin = \"cfl\"\ncount = 2\n");
    let err = ObjectSet::read(&path).unwrap_err().to_string();
    assert!(err.contains("crowd.toml") && err.contains("target"), "{err}");
}

#[test]
fn upright_clutter_stands_and_the_target_keeps_its_stable_pose() {
    use avplug::scene::PoseDraw;
    let env = Environment::new(EnvironmentKind::Tabletop);
    let options = SamplerOptions { occluder_poses: PoseDraw::Upright, ..SamplerOptions::default() };
    for seed in 0..4 {
        let file = sample_scene(&env, &ObjectSet::tier(2).unwrap(), seed, &options).unwrap();
        let scene =
            avplug::scene::Scene::from_file(file, std::path::Path::new(""), std::path::Path::new("sampled")).unwrap();
        for (k, o) in scene.objects.iter().enumerate() {
            let tilt = (o.pose.rotation * nalgebra::Vector3::z()).z;
            let has_upright = o.object.poses.iter().any(|p| (p.transform.rotation * nalgebra::Vector3::z()).z > 0.98);
            if k != scene.target && has_upright {
                assert!(tilt > 0.98, "seed {seed}: {} tilted (z . z = {tilt})", o.label);
            }
        }
    }
}

#[test]
fn sampled_shelf_scenes_keep_every_object_inside_the_bay() {
    use avplug::scene::PoseDraw;
    let env = Environment::new(EnvironmentKind::Shelf);
    let bay = env.shelf_bay();
    let headroom = env.headroom().expect("the board above bounds the shelf");
    assert!(headroom < bay.underside_z);
    let inside = |scene: &Scene, what: &str| {
        for o in &scene.objects {
            let (lo, hi) = o.world_mesh().bounds();
            assert!(
                lo.x > bay.back_x && hi.x < bay.front_x && lo.y > -bay.side_y && hi.y < bay.side_y,
                "{what}: {} reaches past the bay's walls or opening: {lo:?} {hi:?}",
                o.label
            );
            assert!(lo.z > -1e-9 && hi.z <= headroom + 1e-9, "{what}: {} spans z {} to {}", o.label, lo.z, hi.z);
        }
    };
    for tier in 1..=3 {
        for (seed, poses) in [(0, PoseDraw::Upright), (1, PoseDraw::Stable), (2, PoseDraw::Upright)] {
            let options = SamplerOptions { occluder_poses: poses, ..SamplerOptions::default() };
            let file = sample_scene(&env, &ObjectSet::tier(tier).unwrap(), seed, &options).unwrap();
            let scene = Scene::from_file(file, Path::new(""), Path::new("sampled")).unwrap();
            assert_eq!(scene.objects.len(), 10);
            inside(&scene, &format!("tier {tier} seed {seed}"));
        }
    }
    // A post 0.32 m tall stands on the tabletop but must lie down under the
    // board; a 0.32 m cube fits under it in no pose.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tall.toml");
    write(&path, "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\n[[objects]]\nbox = [0.06, 0.06, 0.32]\n");
    let set = ObjectSet::read(&path).unwrap();
    let options = SamplerOptions { occluder_poses: PoseDraw::Upright, ..SamplerOptions::default() };
    let top = |env: &Environment| {
        let file = sample_scene(env, &set, 3, &options).unwrap();
        let scene = Scene::from_file(file, Path::new(""), Path::new("tall")).unwrap();
        if env.kind == EnvironmentKind::Shelf {
            inside(&scene, "the tall post");
        }
        scene.objects[1].world_mesh().bounds().1.z
    };
    assert!((top(&Environment::new(EnvironmentKind::Tabletop)) - 0.32).abs() < 1e-9);
    assert!((top(&env) - 0.06).abs() < 1e-9);
    write(&path, "[[objects]]\nbuiltin = \"lightbulb\"\ntarget = true\n[[objects]]\nbox = [0.32, 0.32, 0.32]\n");
    let set = ObjectSet::read(&path).unwrap();
    assert!(sample_scene(&Environment::new(EnvironmentKind::Tabletop), &set, 0, &options).is_ok());
    let err = sample_scene(&env, &set, 0, &options).unwrap_err().to_string();
    assert!(err.contains("taller than the shelf allows"), "{err}");
}

//! Real-world mesh files: repairs, strict mode, open and multi-body solids,
//! placements at any scale, the grasp cache under concurrency, and
//! `avplug objects check`.

use std::path::Path;

use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::{CacheOutcome, GraspSet, GraspSetParams, RigidBody, SuctionCup, SuctionModel};
use avplug::scene::{
    load_mesh_with, sample_scene, write_obj, BuiltinObject, MassProperties, MassSolid, MeshLoadOptions, ObjectModel,
    ObjectSet, SamplerOptions, Scene,
};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok};
use crate::support::{block, revolution, write};

/// OBJ text of `mesh` (1-based faces).
fn obj_text(mesh: &TriangleMesh) -> String {
    let mut s = String::new();
    for v in &mesh.vertices {
        s += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// The meshes as one, vertices at equal positions welded (as loading does).
fn merged(meshes: &[TriangleMesh]) -> TriangleMesh {
    let mut out = TriangleMesh::default();
    for m in meshes {
        out.append(m);
    }
    avplug::scene::weld(&out.vertices, &triangles_usize(&out.triangles))
}

/// An open cup: a revolved wall with a bottom and no lid (radius 40 mm, 90 mm tall).
fn open_cup(segments: usize) -> TriangleMesh {
    let closed = revolution(&[(0.0, 0.0), (0.04, 0.0), (0.04, 0.09), (0.0, 0.09)], segments);
    // The top pole is the last vertex: drop its fan.
    let top = (closed.vertices.len() - 1) as u32;
    let triangles: Vec<[u32; 3]> = closed.triangles.iter().copied().filter(|t| !t.contains(&top)).collect();
    avplug::scene::weld(&closed.vertices, &triangles_usize(&triangles))
}

fn triangles_usize(t: &[[u32; 3]]) -> Vec<[usize; 3]> {
    t.iter().map(|t| t.map(|k| k as usize)).collect()
}

fn load(path: &Path, strict: bool) -> avplug::Result<avplug::scene::LoadedMesh> {
    load_mesh_with(path, &MeshLoadOptions { scale: 1.0, strict })
}

#[test]
fn a_mesh_with_common_defects_is_repaired_and_the_repairs_are_told() {
    let dir = tempfile::tempdir().unwrap();
    let cube = block([0.0, 0.0, 0.0], [0.1, 0.1, 0.1]);
    let mut text = obj_text(&cube);
    let n = cube.vertices.len();
    // A near-duplicate of vertex 1 (rounding in the 9th digit), used by a
    // copy of face 1 (a duplicate face after welding); a zero-area face on a
    // line; and face 3 written the wrong way round.
    let v = cube.vertices[cube.triangles[0][0] as usize];
    text += &format!("v {} {} {}\n", v.x + 1e-10, v.y, v.z);
    let t0 = cube.triangles[0];
    text += &format!("f {} {} {}\n", n + 1, t0[1] + 1, t0[2] + 1);
    let (a, b) = (cube.triangles[1][0] + 1, cube.triangles[1][1] + 1);
    text += &format!("f {a} {b} {a}\n");
    let t3 = cube.triangles[3];
    text = text.replace(
        &format!("f {} {} {}\n", t3[0] + 1, t3[1] + 1, t3[2] + 1),
        &format!("f {} {} {}\n", t3[0] + 1, t3[2] + 1, t3[1] + 1),
    );
    let path = dir.path().join("defects.obj");
    write(&path, &text);

    let loaded = load(&path, false).unwrap();
    let r = loaded.repairs;
    assert_eq!((r.welded_vertices, r.duplicate_faces, r.degenerate_faces, r.flipped_faces), (1, 1, 1, 1), "{r:?}");
    assert_eq!(loaded.mesh.triangles.len(), 12);
    avplug::scene::check_closed("defects", &loaded.mesh).unwrap();
    assert!((loaded.mesh.signed_volume() / 1e-3 - 1.0).abs() < 1e-6);
    let said = r.to_string();
    assert!(said.contains("1 zero-area faces dropped") && said.contains("1 near-duplicate vertices welded"), "{said}");

    let e = load(&path, true).unwrap_err().to_string();
    assert!(e.contains("defects.obj") && e.contains("strict"), "{e}");
    // A clean file passes strict mode untouched.
    let clean = dir.path().join("clean.obj");
    write(&clean, &obj_text(&cube));
    assert!(load(&clean, true).unwrap().repairs.is_empty());
}

#[test]
fn an_inside_out_closed_mesh_is_turned_outward() {
    let dir = tempfile::tempdir().unwrap();
    let mut cube = block([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]);
    cube.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    let path = dir.path().join("inverted.obj");
    write(&path, &obj_text(&cube));
    let loaded = load(&path, false).unwrap();
    assert_eq!(loaded.repairs.flipped_faces, 12);
    assert!((loaded.mesh.signed_volume() / 0.006 - 1.0).abs() < 1e-6);
}

#[test]
fn what_cannot_be_used_is_still_refused() {
    let dir = tempfile::tempdir().unwrap();
    let check = |name: &str, text: &str, strict: bool, needle: &str| {
        let path = dir.path().join(name);
        write(&path, text);
        let e = load(&path, strict).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    };
    check("line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", false, "no triangle is left");
    check(
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
        true,
        "strict mode): 1 zero-area faces",
    );
    check("huge.obj", "v 0 0 0\nv 1000 0 0\nv 0 1000 0\nf 1 2 3\n", false, "wrong units");
    check("inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", false, "not finite");
    check("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", false, "vertex");
    // A single triangle loads as a surface but is no object: it has no volume.
    let path = dir.path().join("sheet.obj");
    write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let e = ObjectModel::from_file(&path, &MeshLoadOptions::default(), 1000.0).unwrap_err().to_string();
    assert!(e.contains("sheet.obj") && e.contains("no volume"), "{e}");
}

#[test]
fn an_open_cup_is_an_object_with_the_mass_of_its_hull() {
    let cup = open_cup(48);
    assert!(avplug::scene::check_closed("cup", &cup).is_err());
    let object = ObjectModel::from_surface("cup", cup.clone(), "uniform", 100.0).unwrap();
    assert_eq!(object.solid, MassSolid::ConvexHull);
    let hull = avplug::scene::convex_hull_3d("cup", &cup.vertices).unwrap();
    let hull_mesh = TriangleMesh { vertices: hull.vertices, triangles: hull.triangles };
    let expected = MassProperties::of_mesh("hull", &hull_mesh, 100.0).unwrap();
    assert!((object.mass.mass - expected.mass).abs() < 1e-12);
    assert!((object.mass.center_of_mass.z - 0.045).abs() < 1e-6);
    let poses = object.stable_poses().unwrap();
    // Standing on its base and on its rim are equally high (symmetric hull).
    let upright = poses.iter().find(|p| p.normal.z < -0.999).expect("standing on its bottom");
    assert!((upright.com_height - 0.045).abs() < 1e-9);
    // Strict mode refuses it, naming the defect.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cup.obj");
    write_obj(&path, &cup).unwrap();
    let strict = MeshLoadOptions { scale: 1.0, strict: true };
    let e = ObjectModel::from_file(&path, &strict, 100.0).unwrap_err().to_string();
    assert!(e.contains("cup.obj") && e.contains("not watertight") && e.contains("strict"), "{e}");
    // Unstrict, it becomes a placeable scene object.
    avplug::scene::PlaceableObject::new(ObjectModel::from_file(&path, &MeshLoadOptions::default(), 100.0).unwrap())
        .unwrap();
}

#[test]
fn overlapping_closed_bodies_weigh_as_their_union() {
    // Two 10 cm cubes overlapping by half: the union is 1.5 L, not 2 L.
    let a = block([0.0, 0.0, 0.0], [0.1, 0.1, 0.1]);
    let b = block([0.05, 0.0, 0.0], [0.15, 0.1, 0.1]);
    let (a, b) = (merged(&[a]), merged(&[b]));
    let object = ObjectModel::from_surface("pieces", merged(&[a.clone(), b]), "uniform", 1000.0).unwrap();
    assert_eq!(object.solid, MassSolid::UnionOfBodies);
    assert_eq!(object.bodies, 2);
    assert!((object.mass.volume - 1.5e-3).abs() < 1.5e-3 * 0.005, "{}", object.mass.volume);
    let c = object.mass.center_of_mass;
    assert!((c.x - 0.075).abs() < 5e-4 && (c.y - 0.05).abs() < 5e-4 && (c.z - 0.05).abs() < 5e-4, "{c:?}");
    // The union's inertia is a box's: m (b^2 + c^2) / 12 about x.
    let ixx = 1.5 * (0.1f64.powi(2) + 0.1f64.powi(2)) / 12.0;
    assert!((object.mass.inertia[(0, 0)] / ixx - 1.0).abs() < 0.01, "{}", object.mass.inertia[(0, 0)]);

    // Disjoint bodies are exact and called a closed mesh.
    let far = block([0.3, 0.0, 0.0], [0.4, 0.1, 0.1]);
    let object = ObjectModel::from_surface("apart", merged(&[a, far]), "uniform", 1000.0).unwrap();
    assert_eq!(object.solid, MassSolid::ClosedMesh);
    assert!((object.mass.volume - 2e-3).abs() < 1e-15);
    // Unwelded faces are open edges: the hull stands in.
    let soup = block([0.0, 0.0, 0.0], [0.1, 0.1, 0.1]);
    let object = ObjectModel::from_surface("soup", soup, "uniform", 1000.0).unwrap();
    assert_eq!(object.solid, MassSolid::ConvexHull);
}

/// Objects of the tests' shapes written as mesh files in `dir`: closed,
/// open, several bodies.
fn test_mesh_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    let mut put = |name: &str, mesh: &TriangleMesh| {
        let path = dir.join(name);
        write_obj(&path, mesh).unwrap();
        files.push(path);
    };
    put("box.obj", &block([-0.05, -0.015, 0.0], [0.05, 0.015, 0.15]));
    put("cup.obj", &open_cup(32));
    put(
        "pieces.obj",
        &merged(&[block([0.0, 0.0, 0.0], [0.06, 0.04, 0.03]), block([0.03, 0.0, 0.0], [0.09, 0.04, 0.05])]),
    );
    put("bulb.obj", &BuiltinObject::Lightbulb.model_with_segments(24).unwrap().mesh);
    put("flashlight.obj", &BuiltinObject::Flashlight.model_with_segments(24).unwrap().mesh);
    files
}

#[test]
fn sampled_scenes_rest_on_the_table_at_any_scale() {
    let dir = tempfile::tempdir().unwrap();
    let files = test_mesh_files(dir.path());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let env = avplug::scene::Environment::new(avplug::scene::EnvironmentKind::Tabletop);
    for round in 0..12 {
        // One mesh at a random scale from 0.1x to 10x (log-uniform), shrunk
        // to fit the worksurface; four copies, so every pose comes up.
        let file = &files[round % files.len()];
        let mut scale = 10f64.powf(rng.random_range(-1.0..1.0));
        let size = avplug::scene::load_mesh(file, 1.0).unwrap().bounds();
        let extent = (size.1 - size.0).norm();
        scale = scale.min(0.12 / extent);
        let text = format!(
            "[[objects]]\nmesh = {file:?}\nscale = {scale}\ntarget = true\n[[objects]]\nmesh = {file:?}\nscale = {scale}\ncount = 3\n"
        );
        let set = ObjectSet::parse(&text, Path::new("set.toml"), dir.path()).unwrap();
        for seed in 0..4 {
            let scene_file = sample_scene(&env, &set, seed, &SamplerOptions::default()).unwrap();
            let scene = Scene::from_file(scene_file, dir.path(), Path::new("sampled.toml"))
                .unwrap_or_else(|e| panic!("{} at scale {scale}, seed {seed}: {e}", file.display()));
            for o in &scene.objects {
                let lowest = o.world_mesh().vertices.iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
                let tolerance = 1e-9 * extent * scale.max(1.0);
                assert!(
                    lowest.abs() < tolerance,
                    "{} x{scale} seed {seed}: lowest point at {lowest:e} m",
                    file.display()
                );
            }
        }
    }
}

#[test]
fn upside_down_transforms_read_back_exactly() {
    use avplug::geometry::pose::{isometry_of_rows, rows_of_isometry};
    use nalgebra::{Isometry3, UnitQuaternion, Vector3};
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..200 {
        // Half turns about random horizontal axes, then a random yaw.
        let axis =
            nalgebra::Unit::new_normalize(Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0));
        let angle = std::f64::consts::PI - rng.random_range(0.0..1e-6);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(0.0..6.3));
        let pose = Isometry3::from_parts(Default::default(), yaw * UnitQuaternion::from_axis_angle(&axis, angle));
        let back = isometry_of_rows(&rows_of_isometry(&pose));
        let p = Point3::new(0.1, -0.2, 0.3);
        assert!(((back * p) - (pose * p)).norm() < 1e-14, "{pose:?} -> {back:?}");
    }
}

#[test]
fn a_grasp_set_asked_for_by_many_threads_at_once_is_computed_once() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = block([-0.04, -0.04, 0.0], [0.04, 0.04, 0.08]);
    let body = RigidBody::new(mesh, 0.1, Point3::new(0.0, 0.0, 0.04)).unwrap();
    let model = SuctionModel::new(body, SuctionCup::default()).unwrap();
    let params = GraspSetParams { count: 300, ..GraspSetParams::default() };
    let threads = 6;
    let barrier = std::sync::Barrier::new(threads);
    let outcomes: Vec<(GraspSet, CacheOutcome)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    barrier.wait();
                    GraspSet::load_or_compute(&model, &params, dir.path()).unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let computed = outcomes.iter().filter(|(_, how)| *how == CacheOutcome::Computed).count();
    assert_eq!(computed, 1, "{:?}", outcomes.iter().map(|(_, h)| h).collect::<Vec<_>>());
    assert!(outcomes.iter().all(|(set, _)| set.grasps == outcomes[0].0.grasps));
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(files.len(), 1, "only the cache file is left: {files:?}");
}

#[cfg(feature = "cli")]
#[test]
fn objects_check_tells_what_each_file_gives() {
    let dir = tempfile::tempdir().unwrap();
    test_mesh_files(dir.path());
    write(&dir.path().join("broken.stl"), "solid x\nendsolid x\n");
    write(&dir.path().join("notes.txt"), "not a mesh");
    let d = dir.path().to_str().unwrap();
    let out = avplug(&["objects", "check", d, "--count", "40", "--density", "packaged", "--json"]);
    let rows: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 6, "mesh files only");
    let row = |name: &str| rows.iter().find(|r| r["file"].as_str().unwrap().ends_with(name)).unwrap();
    let bad = row("broken.stl");
    assert_eq!(bad["loads"], false);
    assert!(bad["error"].as_str().unwrap().contains("STL"), "{bad}");
    let cup = row("cup.obj");
    assert_eq!((cup["loads"].as_bool(), cup["watertight"].as_bool()), (Some(true), Some(false)));
    assert_eq!(cup["mass_solid"], "convex_hull");
    let boxed = row("box.obj");
    assert_eq!(boxed["mass_solid"], "closed_mesh");
    assert!((boxed["mass_kg"].as_f64().unwrap() / (200.0 * 0.1 * 0.03 * 0.15) - 1.0).abs() < 1e-6, "{boxed}");
    assert_eq!(boxed["grasps"], 40);
    let share = boxed["good_grasp_share"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&share));
    assert_eq!(row("pieces.obj")["mass_solid"], "union_of_bodies");
    assert_eq!(row("pieces.obj")["bodies"], 2);
    assert!(row("bulb.obj")["stable_poses"].as_u64().unwrap() >= 2);

    let out = avplug(&["objects", "check", d, "--count", "0"]);
    let table = ok(&out);
    assert!(table.contains("6 files, 5 load, 1 refused"), "{table}");
    assert!(table.contains("convex hull") && table.contains("union of closed bodies"), "{table}");
    let out = avplug(&["objects", "check", d, "--strict-meshes", "--count", "0", "--json"]);
    let rows: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let cup = rows.as_array().unwrap().iter().find(|r| r["file"].as_str().unwrap().ends_with("cup.obj")).unwrap();
    assert!(cup["error"].as_str().unwrap().contains("strict"), "{cup}");
    let out = avplug(&["objects", "check", d, "--density", "feathers"]);
    assert!(fails(&out).contains("feathers"));
}

#[cfg(feature = "cli")]
#[test]
fn grasps_take_a_density_or_a_mass() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("box.obj");
    write_obj(&path, &block([-0.05, -0.015, 0.0], [0.05, 0.015, 0.15])).unwrap();
    let p = path.to_str().unwrap();
    let out = avplug(&["grasps", p, "--count", "30", "--density", "200"]);
    assert!(ok(&out).contains("90.0 g of closed mesh at 200 kg/m^3"), "{}", ok(&out));
    let out = avplug(&["grasps", p, "--count", "30", "--mass", "0.05"]);
    assert!(ok(&out).contains("50.0 g"), "{}", ok(&out));
    let out = avplug(&["grasps", p, "--density", "200", "--mass", "0.05"]);
    assert!(fails(&out).contains("cannot be used with"));
}

#[test]
fn the_shipped_household_meshes_load_as_documented() {
    let dir = crate::support::repo("assets/meshes/robosuite");
    let expect = [
        ("cereal.obj", MassSolid::ConvexHull, 1),
        ("milk.obj", MassSolid::ConvexHull, 7),
        ("bottle.obj", MassSolid::ConvexHull, 0),
        ("can.obj", MassSolid::ClosedMesh, 0),
        ("bread.obj", MassSolid::ClosedMesh, 0),
        ("lemon.obj", MassSolid::ClosedMesh, 0),
    ];
    for (file, solid, dropped) in expect {
        let path = dir.join(file);
        let object = ObjectModel::from_file(&path, &MeshLoadOptions::default(), 1000.0).unwrap();
        assert_eq!((object.solid, object.repairs.degenerate_faces), (solid, dropped), "{file}");
        assert!(!object.stable_poses().unwrap().is_empty());
        let strict = ObjectModel::from_file(&path, &MeshLoadOptions { scale: 1.0, strict: true }, 1000.0);
        assert_eq!(strict.is_ok(), solid == MassSolid::ClosedMesh, "{file}");
    }
    let set = ObjectSet::read(crate::support::repo("scenes/objects/household.toml")).unwrap();
    let env = avplug::scene::Environment::new(avplug::scene::EnvironmentKind::Tabletop);
    let file = sample_scene(&env, &set, 7, &SamplerOptions::default()).unwrap();
    let scene = Scene::from_file(file, Path::new(""), Path::new("household")).unwrap();
    assert_eq!(scene.objects.len(), 8);
}

#[test]
fn broken_stl_files_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let binary = |count: u32, triangles: &[[[f32; 3]; 3]], extra: &[u8]| {
        let mut bytes = vec![0u8; 80];
        bytes.extend(count.to_le_bytes());
        for t in triangles {
            bytes.extend([0f32; 3].iter().flat_map(|c| c.to_le_bytes()));
            for v in t {
                bytes.extend(v.iter().flat_map(|c| c.to_le_bytes()));
            }
            bytes.extend([0u8, 0u8]);
        }
        bytes.extend(extra);
        bytes
    };
    let tri = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]];
    let line = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]];
    let nan = [[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 0.1, 0.0]];
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.stl", Vec::new(), "STL"),
        ("header_only.stl", vec![0u8; 80], "STL"),
        ("truncated.stl", binary(3, &[tri], &[]), "STL"),
        ("no_facets.stl", b"solid x\nendsolid x\n".to_vec(), "STL"),
        ("garbage.stl", b"solid x\nfacet banana\n".to_vec(), "STL"),
        ("nan.stl", binary(1, &[nan], &[]), "not finite"),
        ("line.stl", binary(1, &[line], &[]), "no triangle is left"),
        ("huge.stl", binary(1, &[[[0.0, 0.0, 0.0], [1e6, 0.0, 0.0], [0.0, 1e6, 0.0]]], &[]), "wrong units"),
    ];
    for (name, bytes, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = load(&path, false).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    }
    // A valid one-facet binary STL loads as a surface (and is no object).
    let path = dir.path().join("sheet.stl");
    std::fs::write(&path, binary(1, &[tri], &[])).unwrap();
    assert_eq!(load(&path, false).unwrap().mesh.triangles.len(), 1);
}

#[cfg(feature = "cli")]
#[test]
fn inspect_says_which_solid_weighs_and_what_was_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("household.toml");
    let set = crate::support::repo("scenes/objects/household.toml");
    ok(&avplug(&[
        "scene",
        "sample",
        "--objects",
        set.to_str().unwrap(),
        "--seed",
        "3",
        "--out",
        scene.to_str().unwrap(),
    ]));
    let out = ok(&avplug(&["inspect", scene.to_str().unwrap()]));
    assert!(out.contains("mass of its convex hull (1 bodies); repaired: 1 zero-area faces dropped"), "{out}");
    assert!(out.contains("repaired: 7 zero-area faces dropped"), "{out}");
}

#[test]
fn a_flat_cereal_box_is_reachable_on_the_tabletop_only_where_its_top_has_x_at_least_0() {
    // Why household_cereal.toml's scenes are so often infeasible (README):
    // the box lies flat, its grasps approach along face normals, and the
    // tabletop's views are the x >= 0 half of the view sphere.
    let path = crate::support::repo("assets/meshes/robosuite/cereal.obj");
    let object = ObjectModel::from_file(&path, &MeshLoadOptions::default(), 200.0).unwrap();
    let poses = object.stable_poses().unwrap();
    let flat = poses.iter().max_by(|a, b| a.probability.total_cmp(&b.probability)).unwrap();
    let height = (flat.transform * object.mass.center_of_mass).z;
    assert!(height < 0.016, "the most likely pose lies flat: centre of mass {height} m up");
    let model = SuctionModel::new(object.rigid_body().unwrap(), SuctionCup::default()).unwrap();
    let set = GraspSet::compute(&model, &GraspSetParams { count: 200, seed: 0, ..GraspSetParams::default() }).unwrap();
    let env = avplug::scene::Environment::new(avplug::scene::EnvironmentKind::Tabletop);
    let sphere = avplug::geometry::ViewSphere::new(env.sphere_radius).unwrap();
    let good: Vec<_> = set.grasps.iter().filter(|g| g.quality >= 0.75).collect();
    assert!(good.len() > 60);
    let reachable_at = |x: f64| {
        let pose = nalgebra::Translation3::new(x, 0.0, 0.0) * flat.transform;
        good.iter()
            .filter(|g| {
                let out = -(pose.rotation * g.approach).normalize();
                let Some((exit, _)) = sphere.exit_point(&(pose * g.contact), &out) else { return false };
                env.view_bounds.contains(avplug::geometry::SphericalAngles::of(&exit.coords).unwrap())
            })
            .count()
    };
    // Every good grasp is vertical (top face) or horizontal (sides, too low).
    for x in [-0.1, -0.06] {
        assert_eq!(reachable_at(x), 0, "box centre at x = {x}");
    }
    assert!(reachable_at(0.06) > 20, "{}", reachable_at(0.06));
}

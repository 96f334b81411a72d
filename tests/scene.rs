//! The object world: mesh files, mass properties, stable poses, built-in
//! objects, footprints and the `stable-poses` / `objects` commands.

use std::f64::consts::PI;
use std::path::Path;

use avplug::geometry::TriangleMesh;
use avplug::scene::shapes::{cuboid, prism_xz, revolve, uv_sphere};
use avplug::scene::{
    check_closed, footprint, load_mesh, stable_poses, write_obj, BuiltinObject, MassProperties, ObjectModel, Scene,
    StablePose,
};
use avplug::Error;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok};
use crate::support::{repo, write};

fn unit_box(x: f64, y: f64, z: f64) -> TriangleMesh {
    cuboid(Point3::new(-x / 2.0, -y / 2.0, -z / 2.0), Point3::new(x / 2.0, y / 2.0, z / 2.0)).unwrap()
}

fn poses_of(mesh: &TriangleMesh, com: Point3<f64>) -> Vec<StablePose> {
    stable_poses("test mesh", mesh, &com).unwrap()
}

/// Checks what every pose list promises: sorted, summing to 1, each transform
/// resting the mesh on z = 0 with the face down and the COM above the origin.
fn check_pose_invariants(mesh: &TriangleMesh, com: &Point3<f64>, poses: &[StablePose]) {
    let total: f64 = poses.iter().map(|p| p.probability).sum();
    assert!((total - 1.0).abs() < 1e-9, "probabilities sum to {total}");
    assert!(poses.windows(2).all(|w| w[0].probability >= w[1].probability));
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).norm();
    // Hull triangles within COPLANAR_ANGLE of each other are merged into
    // one face, so its vertices may stand that far (relative) off its plane,
    // and the lowest of them that far below the table.
    let allowed = avplug::scene::stable_poses::COPLANAR_ANGLE * size + 1e-9 * size;
    for p in poses {
        let min_z = mesh.vertices.iter().map(|v| (p.transform * v).z).fold(f64::INFINITY, f64::min);
        assert!(min_z.abs() < allowed, "lowest point at {min_z} (size {size}, allowed {allowed:e})");
        let c = p.transform * com;
        assert!(c.x.abs() < 1e-9 && c.y.abs() < 1e-9, "COM at {c:?}");
        assert!((c.z - p.com_height).abs() < 1e-9);
        assert!((p.transform.rotation * p.normal + Vector3::z()).norm() < 1e-9);
        let off = p.face.iter().map(|v| (p.transform * v).z.abs()).fold(0.0, f64::max);
        assert!(off < allowed, "face not on the table: a vertex {off:e} off (size {size}, allowed {allowed:e})");
    }
}

/// Monte Carlo estimate (independent of the solid-angle formula) of the chance
/// that a random direction from `com` leaves a convex polytope, given by its
/// face planes (unit normal, offset), through each face.
fn exit_fractions(planes: &[(Vector3<f64>, f64)], com: &Point3<f64>, samples: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut counts = vec![0usize; planes.len()];
    for _ in 0..samples {
        let d = loop {
            let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let n = v.norm();
            if n > 1e-3 && n <= 1.0 {
                break v / n;
            }
        };
        let mut best = (f64::INFINITY, 0);
        for (i, (n, offset)) in planes.iter().enumerate() {
            let along = n.dot(&d);
            if along > 0.0 {
                let t = (offset - n.dot(&com.coords)) / along;
                if t < best.0 {
                    best = (t, i);
                }
            }
        }
        counts[best.1] += 1;
    }
    counts.into_iter().map(|c| c as f64 / samples as f64).collect()
}

fn pose_with_normal<'a>(poses: &'a [StablePose], n: Vector3<f64>) -> Option<&'a StablePose> {
    poses.iter().find(|p| (p.normal - n).norm() < 1e-6)
}

// ---------------------------------------------------------------- mass

#[test]
fn box_mass_properties_match_the_closed_form() {
    let (a, b, c, density) = (0.3, 0.2, 0.1, 500.0);
    let mesh = cuboid(Point3::new(1.0, 2.0, 3.0), Point3::new(1.0 + a, 2.0 + b, 3.0 + c)).unwrap();
    let m = MassProperties::of_mesh("box", &mesh, density).unwrap();
    let mass = density * a * b * c;
    assert!((m.volume - a * b * c).abs() < 1e-12);
    assert!((m.mass - mass).abs() < 1e-10);
    assert!((m.center_of_mass - Point3::new(1.0 + a / 2.0, 2.0 + b / 2.0, 3.0 + c / 2.0)).norm() < 1e-12);
    let expected = [mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0, mass * (a * a + b * b) / 12.0];
    for i in 0..3 {
        assert!((m.inertia[(i, i)] - expected[i]).abs() < 1e-9 * expected[i].max(1e-9), "I{i}{i}");
        for j in 0..3 {
            if i != j {
                assert!(m.inertia[(i, j)].abs() < 1e-12, "I{i}{j} = {}", m.inertia[(i, j)]);
            }
        }
    }
}

#[test]
fn sphere_mass_properties_converge_to_the_closed_form() {
    let (r, density) = (0.05, 1000.0);
    let mesh = uv_sphere(Point3::new(0.1, -0.2, 0.3), r, 256).unwrap();
    let m = MassProperties::of_mesh("sphere", &mesh, density).unwrap();
    let volume = 4.0 / 3.0 * PI * r.powi(3);
    assert!((m.volume / volume - 1.0).abs() < 1e-3, "volume {} vs {volume}", m.volume);
    assert!((m.center_of_mass - Point3::new(0.1, -0.2, 0.3)).norm() < 1e-9);
    let inertia = 0.4 * density * volume * r * r;
    for i in 0..3 {
        assert!((m.inertia[(i, i)] / inertia - 1.0).abs() < 2e-3, "I{i}{i} {} vs {inertia}", m.inertia[(i, i)]);
    }
}

#[test]
fn combined_parts_equal_the_whole() {
    let whole =
        MassProperties::of_mesh("whole", &cuboid(Point3::origin(), Point3::new(2.0, 1.0, 1.0)).unwrap(), 3.0).unwrap();
    let left =
        MassProperties::of_mesh("left", &cuboid(Point3::origin(), Point3::new(1.0, 1.0, 1.0)).unwrap(), 3.0).unwrap();
    let right =
        MassProperties::of_mesh("right", &cuboid(Point3::new(1.0, 0.0, 0.0), Point3::new(2.0, 1.0, 1.0)).unwrap(), 3.0)
            .unwrap();
    let both = MassProperties::combine(&[left, right]).unwrap();
    assert!((both.mass - whole.mass).abs() < 1e-12);
    assert!((both.center_of_mass - whole.center_of_mass).norm() < 1e-12);
    assert!((both.inertia - whole.inertia).norm() < 1e-12);
}

#[test]
fn mass_properties_reject_bad_density_and_open_meshes() {
    let mesh = unit_box(1.0, 1.0, 1.0);
    assert!(matches!(MassProperties::of_mesh("box", &mesh, f64::NAN), Err(Error::InvalidInput { .. })));
    assert!(matches!(MassProperties::of_mesh("box", &mesh, -1.0), Err(Error::InvalidInput { .. })));
    let mut open = mesh.clone();
    open.triangles.pop();
    let e = MassProperties::of_mesh("open box", &open, 1.0).unwrap_err().to_string();
    assert!(e.contains("open box") && e.contains("not watertight"), "{e}");
}

// ---------------------------------------------------------------- files

fn cube_obj_text(extra: &str) -> String {
    let mesh = unit_box(2.0, 2.0, 2.0);
    let mut s = String::new();
    for v in &mesh.vertices {
        s += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    s += extra;
    for t in &mesh.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// The mesh file `name` with contents `text`, written to `dir` and loaded at
/// `scale`; it must be closed.
fn load_closed(dir: &Path, name: &str, text: &str, scale: f64) -> TriangleMesh {
    let path = dir.join(name);
    write(&path, text);
    let loaded = load_mesh(&path, scale).unwrap();
    check_closed(name, &loaded).unwrap();
    loaded
}

#[test]
fn obj_round_trip_keeps_the_solid_and_applies_the_scale() {
    let dir = tempfile::tempdir().unwrap();
    let bulb = BuiltinObject::Lightbulb.model_with_segments(24).unwrap();
    let path = dir.path().join("bulb.obj");
    write_obj(&path, &bulb.mesh).unwrap();
    let loaded = load_mesh(&path, 1.0).unwrap();
    assert_eq!(loaded.triangles.len(), bulb.mesh.triangles.len());
    assert!((loaded.signed_volume() / bulb.mesh.signed_volume() - 1.0).abs() < 1e-6);

    let scaled = load_closed(dir.path(), "cube.OBJ", &cube_obj_text(""), 0.5);
    let (lo, hi) = scaled.bounds();
    assert!(((hi - lo) - Vector3::new(1.0, 1.0, 1.0)).norm() < 1e-12);
}

#[test]
fn builtin_objects_survive_an_obj_round_trip_closed() {
    let dir = tempfile::tempdir().unwrap();
    for object in BuiltinObject::ALL {
        let model = object.model().unwrap();
        let path = dir.path().join(format!("{}.obj", object.name()));
        write_obj(&path, &model.mesh).unwrap();
        let loaded = load_mesh(&path, 1.0).unwrap();
        check_closed(object.name(), &loaded).unwrap();
        let user = ObjectModel::from_mesh(object.name(), loaded, "uniform", 1000.0).unwrap();
        assert!((user.mass.volume / model.mass.volume - 1.0).abs() < 1e-6, "{}", object.name());
    }
}

#[test]
fn stl_triangle_soup_is_welded_into_a_closed_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = unit_box(0.1, 0.2, 0.3);
    let mut s = String::from("solid cube\n");
    for t in &mesh.triangles {
        s += "facet normal 0 0 0\nouter loop\n";
        for &k in t {
            let v = mesh.vertices[k as usize];
            s += &format!("vertex {} {} {}\n", v.x, v.y, v.z);
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid cube\n";
    let loaded = load_closed(dir.path(), "cube.stl", &s, 1.0);
    assert_eq!(loaded.vertices.len(), 8, "STL vertices welded");
    assert_eq!(loaded.triangles.len(), 12);
    assert!((loaded.signed_volume() - 0.006).abs() < 1e-8);
}

#[test]
fn ply_quads_are_triangulated() {
    let dir = tempfile::tempdir().unwrap();
    let ply = "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n\
               element face 6\nproperty list uchar int vertex_indices\nend_header\n\
               0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n\
               4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
    let loaded = load_closed(dir.path(), "cube.ply", ply, 2.0);
    assert_eq!(loaded.triangles.len(), 12);
    assert!((loaded.signed_volume() - 8.0).abs() < 1e-9);
}

#[test]
fn bad_mesh_files_get_errors_naming_file_and_defect() {
    let dir = tempfile::tempdir().unwrap();
    let check = |name: &str, text: &str, needle: &str| {
        let path = dir.path().join(name);
        write(&path, text);
        let e = load_mesh(&path, 1.0).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    };
    check("nan.obj", &cube_obj_text("v nan 0 0\nf 1 2 9\n"), "not finite");
    check("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "no triangle is left");
    check("garbage.ply", "ply\nformat ascii 1.0\nelement vertex banana\n", "PLY");
    check("empty.stl", "solid x\nendsolid x\n", "STL");
    let e = load_mesh(dir.path().join("mesh.xyz"), 1.0).unwrap_err().to_string();
    assert!(e.contains("mesh.xyz") && e.contains("unknown mesh format"), "{e}");
    let e = load_mesh(dir.path().join("missing.obj"), 1.0).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    assert!(matches!(load_mesh(dir.path().join("x.obj"), 0.0), Err(Error::InvalidInput { .. })));
}

#[test]
fn closedness_defects_are_told_apart() {
    let cube = unit_box(1.0, 1.0, 1.0);
    check_closed("cube", &cube).unwrap();
    let mut open = cube.clone();
    open.triangles.remove(3);
    let e = check_closed("open", &open).unwrap_err().to_string();
    assert!(e.contains("not watertight"), "{e}");
    let mut flipped = cube.clone();
    flipped.triangles[5].swap(0, 1);
    let e = check_closed("flipped", &flipped).unwrap_err().to_string();
    assert!(e.contains("inconsistent orientation"), "{e}");
    let mut inside_out = cube.clone();
    inside_out.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    let e = check_closed("inverted", &inside_out).unwrap_err().to_string();
    assert!(e.contains("inside out"), "{e}");
    let mut doubled = cube.clone();
    doubled.triangles.push(cube.triangles[0]);
    doubled.triangles.push([cube.triangles[0][0], cube.triangles[0][2], cube.triangles[0][1]]);
    let e = check_closed("doubled", &doubled).unwrap_err().to_string();
    assert!(e.contains("more than two faces"), "{e}");
    assert!(cube.is_watertight() && !open.is_watertight() && !flipped.is_watertight());
}

// ---------------------------------------------------------------- stable poses

#[test]
fn cube_has_six_equal_poses() {
    let mesh = unit_box(0.1, 0.1, 0.1);
    let com = Point3::origin();
    let poses = poses_of(&mesh, com);
    assert_eq!(poses.len(), 6);
    for p in &poses {
        assert!((p.probability - 1.0 / 6.0).abs() < 1e-9);
        assert_eq!(p.face.len(), 4, "coplanar hull triangles merged");
        assert!((p.com_height - 0.05).abs() < 1e-12);
    }
    check_pose_invariants(&mesh, &com, &poses);
}

/// Solid angle of an `2a x 2b` rectangle seen from a point `d` above its centre.
fn rectangle_solid_angle(a: f64, b: f64, d: f64) -> f64 {
    4.0 * (a * b / (d * (a * a + b * b + d * d).sqrt())).atan()
}

#[test]
fn long_box_poses_follow_face_solid_angles() {
    let (x, y, z) = (0.4, 0.2, 0.1);
    let mesh = unit_box(x, y, z);
    let com = Point3::origin();
    let poses = poses_of(&mesh, com);
    assert_eq!(poses.len(), 6);
    check_pose_invariants(&mesh, &com, &poses);
    let expect = |n: Vector3<f64>, a: f64, b: f64, d: f64| {
        let p = pose_with_normal(&poses, n).unwrap().probability;
        let want = rectangle_solid_angle(a / 2.0, b / 2.0, d / 2.0) / (4.0 * PI);
        assert!((p - want).abs() < 1e-9, "{n:?}: {p} vs {want}");
        p
    };
    let big = expect(Vector3::z(), x, y, z);
    let mid = expect(Vector3::y(), x, z, y);
    let small = expect(Vector3::x(), y, z, x);
    expect(-Vector3::z(), x, y, z);
    // The two largest faces are the most likely poses.
    assert!(big > mid && mid > small);
    assert!(poses[0].normal.z.abs() > 0.99 && poses[1].normal.z.abs() > 0.99);
    // And an independent Monte Carlo drop agrees.
    let planes: Vec<(Vector3<f64>, f64)> = [(Vector3::x(), x / 2.0), (Vector3::y(), y / 2.0), (Vector3::z(), z / 2.0)]
        .iter()
        .flat_map(|&(n, o)| [(n, o), (-n, o)])
        .collect();
    let mc = exit_fractions(&planes, &com, 200_000);
    for (i, (n, _)) in planes.iter().enumerate() {
        let p = pose_with_normal(&poses, *n).unwrap().probability;
        assert!((p - mc[i]).abs() < 0.005, "{n:?}: {p} vs Monte Carlo {}", mc[i]);
    }
}

#[test]
fn faceted_cylinder_caps_and_sides_follow_solid_angles() {
    let (r, h, segments) = (0.03, 0.2, 48);
    let mesh = revolve(&[(0.0, -h / 2.0), (r, -h / 2.0), (r, h / 2.0), (0.0, h / 2.0)], segments, |r, _, _| r).unwrap();
    let com = Point3::origin();
    let poses = poses_of(&mesh, com);
    check_pose_invariants(&mesh, &com, &poses);
    // Each side facet is its own pose: 48 sides + 2 caps.
    assert_eq!(poses.len(), segments + 2);
    let cap = pose_with_normal(&poses, Vector3::z()).unwrap().probability;
    assert!((cap - pose_with_normal(&poses, -Vector3::z()).unwrap().probability).abs() < 1e-12);
    // The cap is the inscribed 48-gon: between the disc solid angles of the
    // inscribed and circumscribed circles.
    let disc = |radius: f64| (1.0 - (h / 2.0) / ((h / 2.0).powi(2) + radius * radius).sqrt()) / 2.0;
    let apothem = r * (PI / segments as f64).cos();
    assert!(cap < disc(r) && cap > disc(apothem), "cap {cap}");
    let sides: Vec<f64> = poses.iter().filter(|p| p.normal.z.abs() < 1e-9).map(|p| p.probability).collect();
    assert_eq!(sides.len(), segments);
    assert!(sides.iter().all(|s| (s - sides[0]).abs() < 1e-9));
    assert!((sides.iter().sum::<f64>() - (1.0 - 2.0 * cap)).abs() < 1e-9);
    // A tall cylinder lies on its side far more often than it stands.
    assert!(2.0 * cap < 0.1);
}

#[test]
fn off_centre_mass_shifts_probability_toward_near_faces() {
    let mesh = unit_box(1.0, 1.0, 1.0);
    let com = Point3::new(0.3, 0.0, 0.0);
    let poses = poses_of(&mesh, com);
    check_pose_invariants(&mesh, &com, &poses);
    assert_eq!(poses.len(), 6);
    let near = pose_with_normal(&poses, Vector3::x()).unwrap().probability;
    let far = pose_with_normal(&poses, -Vector3::x()).unwrap().probability;
    let side = pose_with_normal(&poses, Vector3::y()).unwrap().probability;
    assert!((near - rectangle_solid_angle(0.5, 0.5, 0.2) / (4.0 * PI)).abs() < 1e-9);
    assert!((far - rectangle_solid_angle(0.5, 0.5, 0.8) / (4.0 * PI)).abs() < 1e-9);
    assert!(near > side && side > far);
    assert_eq!(poses[0].normal, Vector3::x());
}

#[test]
fn a_face_whose_com_projection_falls_outside_topples_onto_its_neighbour() {
    // Prism over the obtuse triangle (0,0), (4,0), (5,1) in x-z: the COM
    // (3, 1/3) projects beyond the short face's end at (4,0), so a drop onto
    // that face rolls onto the bottom face.
    let outline = [(0.0, 0.0), (4.0, 0.0), (5.0, 1.0)];
    let mesh = prism_xz(&outline, -1.0, 1.0).unwrap();
    let com = MassProperties::of_mesh("prism", &mesh, 1.0).unwrap().center_of_mass;
    assert!((com - Point3::new(3.0, 0.0, 1.0 / 3.0)).norm() < 1e-12);
    let poses = poses_of(&mesh, com);
    check_pose_invariants(&mesh, &com, &poses);
    assert_eq!(poses.len(), 4, "one of five faces is unstable");
    let short_normal = Vector3::new(1.0, 0.0, -1.0).normalize();
    assert!(pose_with_normal(&poses, short_normal).is_none());
    let long_normal = Vector3::new(-1.0, 0.0, 5.0).normalize();
    let planes = vec![
        (-Vector3::z(), 0.0),
        (short_normal, short_normal.dot(&Vector3::new(4.0, 0.0, 0.0))),
        (long_normal, 0.0),
        (Vector3::y(), 1.0),
        (-Vector3::y(), 1.0),
    ];
    let mc = exit_fractions(&planes, &com, 200_000);
    let bottom = pose_with_normal(&poses, -Vector3::z()).unwrap().probability;
    assert!((bottom - (mc[0] + mc[1])).abs() < 0.005, "bottom {bottom} vs {} + {}", mc[0], mc[1]);
    let long = pose_with_normal(&poses, long_normal).unwrap().probability;
    assert!((long - mc[2]).abs() < 0.005, "long face {long} vs {}", mc[2]);
}

#[test]
fn stable_poses_reject_open_meshes_and_outside_com() {
    let mut open = unit_box(1.0, 1.0, 1.0);
    open.triangles.pop();
    let e = stable_poses("open box", &open, &Point3::origin()).unwrap_err().to_string();
    assert!(e.contains("open box") && e.contains("not watertight"), "{e}");
    let cube = unit_box(1.0, 1.0, 1.0);
    let e = stable_poses("cube", &cube, &Point3::new(0.0, 0.0, 0.7)).unwrap_err().to_string();
    assert!(e.contains("not inside the convex hull"), "{e}");
    assert!(stable_poses("cube", &cube, &Point3::new(f64::NAN, 0.0, 0.0)).is_err());
}

// ---------------------------------------------------------------- footprints

/// A round object's 128-gon footprint, simplified: a convex subsequence of
/// its vertices, every dropped vertex within the tolerance of the ring, far
/// fewer vertices, and the ring unchanged at tolerance 0.
#[test]
fn simplified_footprints_keep_within_the_tolerance_and_stay_convex() {
    use avplug::geometry::Polygon;
    let circle = Polygon {
        vertices: (0..128)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 128.0;
                nalgebra::Point2::new(0.03 * a.cos() + 0.01, 0.02 * a.sin())
            })
            .collect(),
    };
    assert_eq!(circle.simplified(0.0), circle);
    for tolerance in [0.0001, 0.0005, 0.002] {
        let simple = circle.simplified(tolerance);
        assert!(simple.is_convex(), "{tolerance}");
        assert!(simple.vertices.len() < circle.vertices.len() / 2, "{} vertices", simple.vertices.len());
        let mut next = 0;
        for v in &simple.vertices {
            next += circle.vertices[next..].iter().position(|c| c == v).expect("a vertex of the original") + 1;
        }
        let n = simple.vertices.len();
        for c in &circle.vertices {
            let gap = (0..n)
                .map(|i| {
                    let (a, b) = (simple.vertices[i], simple.vertices[(i + 1) % n]);
                    let t = ((c - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                    (c - (a + (b - a) * t)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(gap <= tolerance + 1e-12, "{c} is {gap} off at tolerance {tolerance}");
        }
    }
}

#[test]
fn footprints_are_ccw_hulls_turned_by_yaw() {
    let mesh = unit_box(0.4, 0.2, 0.1);
    let poses = poses_of(&mesh, Point3::origin());
    let flat = pose_with_normal(&poses, -Vector3::z()).unwrap();
    for yaw in [0.0, 0.3, PI / 4.0, 2.0] {
        let f = footprint(&mesh.vertices, &flat.transform, yaw).unwrap();
        assert!((f.signed_area() - 0.08).abs() < 1e-12, "yaw {yaw}: area {}", f.signed_area());
        let centroid = f.vertices.iter().fold(Vector3::zeros(), |a, v| a + Vector3::new(v.x, v.y, 0.0)) / 4.0;
        assert!(centroid.norm() < 1e-12, "footprint centred under the COM");
    }
    // At 90 degrees of yaw the long side runs along y.
    let turned = flat.footprint(&mesh.vertices, PI / 2.0).unwrap();
    let ys: Vec<f64> = turned.vertices.iter().map(|v| v.y).collect();
    let span = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - ys.iter().cloned().fold(f64::INFINITY, f64::min);
    // Resting on its bottom face needs no rotation, so the 0.4 m side turns onto y.
    assert!(flat.transform.rotation.angle() < 1e-12);
    assert!((span - 0.4).abs() < 1e-12, "span {span}");
    assert!(footprint(&mesh.vertices, &flat.transform, f64::NAN).is_err());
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

// ---------------------------------------------------------------- built-in objects

#[test]
fn builtin_objects_are_closed_and_real_sized() {
    let mut models = std::collections::HashMap::new();
    for object in BuiltinObject::ALL {
        let model = object.model().unwrap();
        assert_eq!(BuiltinObject::from_name(object.name()).unwrap(), object);
        for part in &model.parts {
            check_closed(&format!("{} {}", object.name(), part.name), &part.mesh).unwrap();
        }
        let n = model.mesh.triangles.len();
        assert!((8_000..=22_000).contains(&n), "{}: {n} triangles", object.name());
        let (lo, _) = model.mesh.bounds();
        assert!(lo.z.abs() < 1e-12, "{} stands on z = 0", object.name());
        let c = model.mass.center_of_mass;
        assert!(c.x.abs() < 0.02 && c.y.abs() < 0.01, "{} COM near the axis: {c:?}", object.name());
        models.insert(object, model);
    }
    let size = |o: BuiltinObject| models[&o].size();
    let mass = |o: BuiltinObject| models[&o].mass.mass;
    let bulb = size(BuiltinObject::Lightbulb);
    assert!(
        (bulb.x - 0.060).abs() < 0.001 && (bulb.y - 0.060).abs() < 0.001 && (bulb.z - 0.110).abs() < 0.001,
        "{bulb:?}"
    );
    assert!((0.02..0.05).contains(&mass(BuiltinObject::Lightbulb)));
    assert!((0.03..0.09).contains(&mass(BuiltinObject::Cfl)));
    assert!((0.1..0.4).contains(&mass(BuiltinObject::Flashlight)));
    assert!((0.03..0.2).contains(&mass(BuiltinObject::SprayBottle)));
    assert!((0.8..2.5).contains(&mass(BuiltinObject::FireExtinguisher)));
    // Fire extinguisher: 1.6x taller, 1.7x wider (cylinder; y has no hose or handle).
    let (torch, ext) = (size(BuiltinObject::Flashlight), size(BuiltinObject::FireExtinguisher));
    assert!((ext.z / torch.z - 1.6).abs() < 0.01, "height ratio {}", ext.z / torch.z);
    assert!((ext.y / torch.y - 1.7).abs() < 0.01, "width ratio {}", ext.y / torch.y);
    // Flashlight head wider than its body.
    let flashlight = &models[&BuiltinObject::Flashlight].mesh;
    let radius_at = |mesh: &TriangleMesh, z0: f64, z1: f64| {
        mesh.vertices.iter().filter(|v| v.z > z0 && v.z < z1).map(|v| v.x.hypot(v.y)).fold(0.0, f64::max)
    };
    assert!(radius_at(flashlight, 0.150, 0.160) > 1.3 * radius_at(flashlight, 0.050, 0.090));
    // Spray bottle: the trigger head and nozzle reach out past the bottle.
    let spray = &models[&BuiltinObject::SprayBottle];
    let (lo, hi) = spray.mesh.bounds();
    assert!(hi.x > 0.040 && lo.x > -0.034, "nozzle forward: {lo:?} {hi:?}");
    assert!(spray.parts.iter().any(|p| p.name == "nozzle") && spray.parts.iter().any(|p| p.name == "trigger lever"));
}

#[test]
fn cfl_tube_is_a_double_helix() {
    let cfl = BuiltinObject::Cfl.model().unwrap();
    let tube = &cfl.parts.iter().find(|p| p.name == "spiral tube").unwrap().mesh;
    // Within the coil (62.5–106 mm up) the tube keeps clear of the axis ...
    let coil: Vec<&Point3<f64>> = tube.vertices.iter().filter(|v| v.z > 0.066 && v.z < 0.104).collect();
    assert!(coil.iter().all(|v| v.x.hypot(v.y) > 0.008), "hollow centre");
    // ... and its cross-section turns with height: the doubled angle (both
    // helices alike) advances by 2 x 90 degrees over a quarter pitch of 22 mm.
    let doubled_angle = |z: f64| {
        let (s, c) = coil
            .iter()
            .filter(|v| (v.z - z).abs() < 0.001)
            .fold((0.0, 0.0), |(s, c), v| (s + (2.0 * v.y.atan2(v.x)).sin(), c + (2.0 * v.y.atan2(v.x)).cos()));
        assert!(s.hypot(c) > 1.0, "tube present at {z}");
        s.atan2(c)
    };
    for z in [0.070, 0.080, 0.090] {
        let turn = (doubled_angle(z + 0.0055) - doubled_angle(z)).rem_euclid(2.0 * PI);
        assert!((turn - PI).abs() < 0.35, "at {z}: doubled angle turned {turn}");
    }
}

#[test]
fn builtin_stable_poses_are_consistent_and_the_bulb_lies_on_its_side() {
    for object in BuiltinObject::ALL {
        let model = object.model().unwrap();
        let poses = model.stable_poses().unwrap();
        check_pose_invariants(&model.mesh, &model.mass.center_of_mass, &poses);
        let footprint = poses[0].footprint(&model.mesh.vertices, 0.7).unwrap();
        assert!(footprint.signed_area() > 0.0);
    }
    let prepared = BuiltinObject::Lightbulb.prepared().unwrap();
    let (bulb, poses) = (&prepared.model, &prepared.poses);
    assert!(std::ptr::eq(prepared, BuiltinObject::Lightbulb.prepared().unwrap()), "built once");
    assert_eq!(*poses, bulb.stable_poses().unwrap());
    for (i, pose) in poses.iter().enumerate().take(5) {
        let from_hull = pose.footprint(&prepared.hull_vertices, 0.4).unwrap();
        let from_mesh = pose.footprint(&bulb.mesh.vertices, 0.4).unwrap();
        assert_eq!(from_hull.vertices.len(), from_mesh.vertices.len(), "pose {i}");
        assert!((from_hull.area() - from_mesh.area()).abs() < 1e-12);
        // Placed at (0.1, -0.05) with a yaw: COM above that point, resting on z = 0.
        let world = pose.placement(0.1, -0.05, 1.2);
        let c = world * bulb.mass.center_of_mass;
        assert!((c.x - 0.1).abs() < 1e-12 && (c.y + 0.05).abs() < 1e-12 && (c.z - pose.com_height).abs() < 1e-12);
        let low = bulb.mesh.vertices.iter().map(|v| (world * v).z).fold(f64::INFINITY, f64::min);
        assert!(low.abs() < 1e-12);
    }
    // Tilt of the bulb's axis from vertical in each pose: lying poses dominate.
    let lying: f64 = poses.iter().filter(|p| p.normal.z.abs() < 0.9).map(|p| p.probability).sum();
    assert!(lying > 0.8, "lying on the side: {lying}");
    // A lying bulb's footprint is about its 110 mm length.
    let f = poses[0].footprint(&bulb.mesh.vertices, 0.0).unwrap();
    let span =
        f.vertices.iter().map(|a| f.vertices.iter().map(|b| (a - b).norm()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(span > 0.1 && span < 0.13, "footprint diameter {span}");
    // The fire extinguisher stands upright on its flat bottom with some chance.
    let ext = BuiltinObject::FireExtinguisher.model().unwrap().stable_poses().unwrap();
    assert!(ext.iter().any(|p| (p.normal + Vector3::z()).norm() < 1e-9));
}

#[test]
fn user_meshes_become_objects() {
    let model = ObjectModel::from_mesh("brick", unit_box(0.2, 0.1, 0.05), "clay", 1800.0).unwrap();
    assert!((model.mass.mass - 1.8).abs() < 1e-9);
    assert_eq!(model.stable_poses().unwrap().len(), 6);
    assert!(BuiltinObject::from_name("teapot").unwrap_err().to_string().contains("lightbulb"));
    assert!(BuiltinObject::Lightbulb.model_with_segments(4).is_err());
}

// ---------------------------------------------------------------- CLI

#[cfg(feature = "cli")]
#[test]
fn cli_stable_poses_of_a_builtin_and_a_mesh_file() {
    let out = avplug(&["stable-poses", "lightbulb"]);
    ok(&out);
    let poses: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let poses = poses.as_array().unwrap();
    assert!(poses.len() > 2);
    let total: f64 = poses.iter().map(|p| p["probability"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-9);
    let m = &poses[0]["transform"];
    assert_eq!(m.as_array().unwrap().len(), 4);
    let last: Vec<f64> = m[3].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(last, vec![0.0, 0.0, 0.0, 1.0]);

    // A 2 m OBJ cube given in centimetres-as-metres, scaled to 2 cm.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.obj");
    write(&path, &cube_obj_text(""));
    let out = avplug(&["stable-poses", path.to_str().unwrap(), "--scale", "0.01"]);
    ok(&out);
    let poses: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let poses = poses.as_array().unwrap();
    assert_eq!(poses.len(), 6);
    for p in poses {
        assert!((p["probability"].as_f64().unwrap() - 1.0 / 6.0).abs() < 1e-9);
        // Rows: the z row lifts the cube's centre to 1 cm.
        assert!((p["transform"][2][3].as_f64().unwrap() - 0.01).abs() < 1e-12);
    }
}

#[cfg(feature = "cli")]
#[test]
fn cli_reports_bad_meshes_and_lists_objects() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("open.obj");
    write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n");
    let out = avplug(&["stable-poses", path.to_str().unwrap(), "--strict-meshes"]);
    let err = fails(&out);
    assert!(err.contains("open.obj") && err.contains("not watertight"), "{err}");
    // Without strict mode an open mesh is an object whose mass is of its hull.
    let out = avplug(&["stable-poses", path.to_str().unwrap()]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("convex hull"));
    let out = avplug(&["stable-poses", "no_such_object"]);
    assert!(fails(&out).contains("neither an existing mesh file nor a built-in object"));

    let out = avplug(&["objects", "--json", "--segments", "24"]);
    ok(&out);
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = rows.as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["lightbulb", "cfl", "flashlight", "spray_bottle", "fire_extinguisher"]);
}

#[test]
fn poses_equal_up_to_yaw_merge() {
    use avplug::scene::merge_similar_poses;
    let cube = unit_box(0.1, 0.1, 0.1);
    let merged = merge_similar_poses(&poses_of(&cube, Point3::origin()), &cube.vertices, 0.01).unwrap();
    assert_eq!(merged.len(), 1);
    assert!((merged[0].probability - 1.0).abs() < 1e-9);

    let brick = unit_box(0.4, 0.2, 0.1);
    let poses = poses_of(&brick, Point3::origin());
    let merged = merge_similar_poses(&poses, &brick.vertices, 0.01).unwrap();
    assert_eq!(merged.len(), 3, "opposite faces pair up");
    let flat = pose_with_normal(&poses, Vector3::z()).unwrap().probability;
    assert!((merged[0].probability - 2.0 * flat).abs() < 1e-9);

    let (r, h, segments) = (0.03, 0.2, 48);
    let cylinder =
        revolve(&[(0.0, -h / 2.0), (r, -h / 2.0), (r, h / 2.0), (0.0, h / 2.0)], segments, |r, _, _| r).unwrap();
    let poses = poses_of(&cylinder, Point3::origin());
    let merged = merge_similar_poses(&poses, &cylinder.vertices, 0.01).unwrap();
    assert_eq!(merged.len(), 2, "sides and caps");
    let sides: f64 = poses.iter().filter(|p| p.normal.z.abs() < 1e-9).map(|p| p.probability).sum();
    assert!((merged[0].probability - sides).abs() < 1e-9);
    // An off-centre COM tells the caps apart.
    let com = Point3::new(0.0, 0.0, 0.03);
    let merged = merge_similar_poses(&poses_of(&cylinder, com), &cylinder.vertices, 0.01).unwrap();
    assert_eq!(merged.len(), 3);
}

/// The pose invariants on a random point cloud: `count` points in a box
/// flattened by `flat`, drawn with `seed`, around a tetrahedron that keeps
/// the COM inside.
fn check_random_hull(seed: u64, count: usize, flat: f64) {
    use avplug::scene::stable_poses_of_points;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points: Vec<Point3<f64>> = (0..count)
        .map(|_| {
            Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), flat * rng.random_range(-1.0..1.0))
        })
        .collect();
    points.extend([
        Point3::new(1.5, 0.0, -flat),
        Point3::new(-1.0, 1.2, -flat),
        Point3::new(-1.0, -1.2, -flat),
        Point3::new(0.0, 0.0, 1.5 * flat),
    ]);
    let com = Point3::new(0.0, 0.0, 0.0);
    let poses = stable_poses_of_points("cloud", &points, &com).unwrap();
    assert!(!poses.is_empty());
    let hull = TriangleMesh { vertices: points, triangles: vec![[0, 1, 2]] };
    check_pose_invariants(&hull, &com, &poses);
}

/// Cases proptest once shrank to (its regression file is not found from a
/// module of the one test binary, so they are replayed here).
#[test]
fn random_hull_regressions_keep_their_promises() {
    for (seed, count, flat) in [(543_877, 73, 0.05), (573_478, 74, 0.587_740_771_945_151_6), (892_931, 32, 0.05)] {
        check_random_hull(seed, count, flat);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5ca1_ab1e),
        ..Default::default()
    })]
    /// Random point clouds: whatever the hull, the poses keep their promises
    /// and every face's solid angle ends up somewhere.
    #[test]
    fn random_hulls_give_consistent_poses(seed in 0u64..1_000_000, count in 4usize..200, flat in 0.05f64..1.0) {
        check_random_hull(seed, count, flat);
    }
}

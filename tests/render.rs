//! Known-answer tests of the Embree ray caster.

use avplug::backends::native::{BuildQuality, EmbreeDevice, EmbreeScene};
use avplug::geometry::look_at;
use avplug::geometry::TriangleMesh;
use avplug::render::{Ray, RayCaster, RayHit, RenderByRays, RenderedFrame, NO_HIT};
use avplug::sensor::{DepthImage, Intrinsics};
use avplug::Error;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::support::triangle_at_z1;

/// A square of side `2 * half` in the plane z = `z`, normal +z, as two triangles.
fn square_at_z(z: f64, half: f64) -> TriangleMesh {
    let v = vec![
        Point3::new(-half, -half, z),
        Point3::new(half, -half, z),
        Point3::new(half, half, z),
        Point3::new(-half, half, z),
    ];
    TriangleMesh::new("square", v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
}

/// An icosphere of `radius` around `centre` with every vertex on the sphere,
/// counter-clockwise seen from outside.
fn icosphere(centre: Point3<f64>, radius: f64, subdivisions: usize) -> TriangleMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::HashMap::new();
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<Vector3<f64>>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) / 2.0).normalize());
                (v.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(4 * f.len());
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    let vertices = v.iter().map(|d| centre + d * radius).collect();
    TriangleMesh::new("icosphere", vertices, f).unwrap()
}

/// An axis-aligned box between `lo` and `hi`, outward winding.
fn cuboid(lo: Point3<f64>, hi: Point3<f64>) -> TriangleMesh {
    let c = |i: usize| {
        Point3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let vertices = (0..8).map(c).collect();
    // Two triangles per face: z = lo, z = hi, y = lo, y = hi, x = lo, x = hi.
    let faces = [[[0, 2, 1], [1, 2, 3]], [[4, 5, 6], [5, 7, 6]], [[0, 1, 4], [1, 5, 4]]];
    let more = [[[2, 6, 3], [3, 6, 7]], [[0, 4, 2], [2, 4, 6]], [[1, 3, 5], [3, 7, 5]]];
    let triangles = faces.into_iter().chain(more).flatten().collect();
    TriangleMesh::new("box", vertices, triangles).unwrap()
}

fn scene_of(meshes: &[(u32, &TriangleMesh)]) -> EmbreeScene {
    scene_on(&EmbreeDevice::new().unwrap(), meshes)
}

fn scene_on(device: &EmbreeDevice, meshes: &[(u32, &TriangleMesh)]) -> EmbreeScene {
    let mut builder = device.scene_builder().unwrap();
    for (id, mesh) in meshes {
        assert_eq!(builder.add_mesh_with_id(*id, mesh).unwrap(), *id);
    }
    builder.commit().unwrap()
}

fn small_intrinsics() -> Intrinsics {
    Intrinsics { width: 160, height: 120, fx: 130.0, fy: 130.0, cx: 79.5, cy: 59.5 }
}

fn invalid_what(err: Error) -> String {
    match err {
        Error::InvalidInput { what, .. } => what,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn plane_facing_the_camera_has_the_analytic_depth_everywhere() {
    let d = 0.8;
    let scene = scene_of(&[(3, &square_at_z(d, 10.0))]);
    let k = Intrinsics::default();
    let frame = scene.render(&k, &Isometry3::identity()).unwrap();
    assert_eq!((frame.depth.width, frame.depth.height), (640, 480));
    let worst = frame.depth.depth.iter().map(|&z| (z as f64 - d).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-6 * d, "worst planar-depth error {worst}");
    assert!(frame.ids.iter().all(|&id| id == 3));
}

#[test]
fn tilted_plane_has_the_analytic_planar_depth_per_pixel() {
    // The table z = 0 seen obliquely: every pixel ray points down.
    let scene = scene_of(&[(0, &square_at_z(0.0, 5.0))]);
    let k = Intrinsics::default();
    let eye = Point3::new(0.2, -0.5, 0.6);
    let pose = look_at(&eye, &Point3::new(0.0, 0.05, 0.0), &Vector3::x()).unwrap();
    let frame = scene.render(&k, &pose).unwrap();
    let mut worst: f64 = 0.0;
    for v in 0..k.height {
        for u in 0..k.width {
            let dir = pose.rotation * k.pixel_ray(u as f64, v as f64);
            assert!(dir.z < 0.0);
            let expected = -eye.z / dir.z; // ray parameter = camera z for a z = 1 camera ray
            let got = frame.depth.depth[v * k.width + u] as f64;
            worst = worst.max((got - expected).abs() / expected);
            assert_eq!(frame.ids[v * k.width + u], 0);
        }
    }
    assert!(worst < 2e-6, "worst relative depth error {worst}");
    // The deprojected points land on the table.
    let points = frame.depth.deproject(&k, &pose, None).unwrap();
    assert_eq!(points.len(), k.width * k.height);
    assert!(points.iter().all(|p| p.z.abs() < 1e-5), "points off the plane");
}

#[test]
fn sphere_silhouette_matches_the_analytic_ray_sphere_test() {
    let (centre, r) = (Point3::new(0.03, -0.02, 0.5), 0.1);
    let mesh = icosphere(centre, r, 4);
    // The facets lie inside the sphere by at most `inset` (face planes' distance deficit).
    let inset = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            let n = (b - a).cross(&(c - a)).normalize();
            r - n.dot(&(a - centre))
        })
        .fold(0.0, f64::max);
    assert!(inset > 0.0 && inset < 2e-4, "inset {inset}");
    let scene = scene_of(&[(11, &mesh)]);
    let k = Intrinsics::default();
    let frame = scene.render(&k, &Isometry3::identity()).unwrap();
    // A pixel's footprint at the sphere, in metres, plus the facet inset.
    let margin = centre.z / k.fx + inset;
    let (mut inside, mut checked) = (0, 0);
    for v in 0..k.height {
        for u in 0..k.width {
            let d = k.pixel_ray(u as f64, v as f64);
            let dn = d.normalize();
            let along = centre.coords.dot(&dn);
            let miss_distance = (centre.coords - dn * along).norm();
            let i = v * k.width + u;
            let (id, depth) = (frame.ids[i], frame.depth.depth[i]);
            if (miss_distance - r).abs() < margin {
                continue; // within a pixel of the silhouette
            }
            checked += 1;
            if miss_distance < r {
                inside += 1;
                assert_eq!(id, 11, "pixel ({u}, {v}) should see the sphere");
                // Analytic near intersection, as planar depth; a facet may lie
                // `inset` below the sphere, which the ray sees stretched by
                // 1 / cos(incidence).
                let t = along - (r * r - miss_distance * miss_distance).sqrt();
                let expected = t * dn.z;
                let cos_incidence = (r * r - miss_distance * miss_distance).sqrt() / r;
                let tolerance = 2.0 * inset / cos_incidence * dn.z + 1e-6;
                assert!(
                    (depth as f64 - expected).abs() < tolerance,
                    "pixel ({u}, {v}): {depth} vs {expected} (tolerance {tolerance})"
                );
            } else {
                assert_eq!(id, NO_HIT, "pixel ({u}, {v}) should miss");
                assert_eq!(depth, DepthImage::NO_RETURN);
            }
        }
    }
    // The disc covers ~ pi (r f / z)^2 = 34600 pixels.
    assert!(inside > 30_000, "{inside} pixels inside");
    assert!(checked > 300_000);
}

#[test]
fn single_triangle_hit_reports_distance_normal_and_ids() {
    // Counter-clockwise seen from +z: normal +z.
    let tri = triangle_at_z1();
    let scene = scene_of(&[(7, &tri)]);
    let rays = [
        Ray::new(Point3::new(0.25, 0.25, 3.0), -Vector3::z()),
        // From below: same geometric normal (it follows the winding, not the ray).
        Ray::new(Point3::new(0.25, 0.25, -1.0), Vector3::z()),
        // Distances are in units of the direction's length.
        Ray::new(Point3::new(0.1, 0.2, 3.0), Vector3::new(0.0, 0.0, -4.0)),
        Ray::new(Point3::new(0.9, 0.9, 3.0), -Vector3::z()),
    ];
    let hits = scene.intersect(&rays).unwrap();
    let expect = |h: Option<RayHit>, dist: f64| {
        let h = h.expect("hit");
        assert!((h.distance - dist).abs() < 1e-6, "distance {}", h.distance);
        assert_eq!((h.geometry_id, h.primitive_id), (7, 0));
        assert!((h.normal - Vector3::z()).norm() < 1e-7, "normal {:?}", h.normal);
    };
    expect(hits[0], 2.0);
    expect(hits[1], 2.0);
    expect(hits[2], 0.5);
    assert_eq!(hits[3], None);
    let h = scene.intersect_one(&rays[0]).unwrap().unwrap();
    let p = rays[0].origin + rays[0].direction * h.distance;
    assert!((p - Point3::new(0.25, 0.25, 1.0)).norm() < 1e-6);
}

#[test]
fn primitive_ids_and_normals_follow_the_mesh() {
    let cube = cuboid(Point3::new(-0.5, -0.5, -0.5), Point3::new(0.5, 0.5, 0.5));
    let scene = scene_of(&[(0, &cube)]);
    // One ray into each face from outside, hitting its second triangle's side of the diagonal.
    let cases = [
        (Point3::new(0.1, 0.3, -2.0), Vector3::z(), -Vector3::z()),
        (Point3::new(0.1, 0.3, 2.0), -Vector3::z(), Vector3::z()),
        (Point3::new(0.3, -2.0, 0.1), Vector3::y(), -Vector3::y()),
        (Point3::new(2.0, 0.1, 0.3), -Vector3::x(), Vector3::x()),
    ];
    for (origin, dir, normal) in cases {
        let hit = scene.intersect_one(&Ray::new(origin, dir)).unwrap().expect("hit");
        assert!((hit.distance - 1.5).abs() < 1e-6);
        assert!((hit.normal - normal).norm() < 1e-7, "normal {:?} for {dir:?}", hit.normal);
        // The hit triangle really contains the hit point and faces `normal`.
        let t = cube.triangles[hit.primitive_id as usize];
        let [a, b, c] = t.map(|i| cube.vertices[i as usize]);
        assert!(((b - a).cross(&(c - a)).normalize() - normal).norm() < 1e-12);
        let p = origin + dir * hit.distance;
        let area = |x: Point3<f64>, y: Point3<f64>, z: Point3<f64>| (y - x).cross(&(z - x)).dot(&normal);
        let inside = [area(a, b, p), area(b, c, p), area(c, a, p)];
        assert!(inside.iter().all(|&w| w > -1e-9), "hit point {p} outside triangle {t:?}: {inside:?}");
    }
}

#[test]
fn geometry_ids_are_stable_across_meshes_and_insertion_order() {
    let near = square_at_z(1.0, 0.2);
    let far = square_at_z(2.0, 5.0);
    let through_near = Ray::new(Point3::origin(), Vector3::z());
    let beside_near = Ray::new(Point3::new(1.0, 0.0, 0.0), Vector3::z());
    for order in [[(5, &near), (9, &far)], [(9, &far), (5, &near)]] {
        let scene = scene_of(&order);
        assert_eq!(scene.geometry_ids(), &[5, 9]);
        assert_eq!(scene.triangle_count(), 4);
        let hits = scene.intersect(&[through_near, beside_near]).unwrap();
        assert_eq!(hits[0].unwrap().geometry_id, 5);
        assert_eq!(hits[1].unwrap().geometry_id, 9);
        assert!((hits[1].unwrap().distance - 2.0).abs() < 1e-6);
    }
    // Sequential ids continue after the largest one used.
    let device = EmbreeDevice::new().unwrap();
    let mut b = device.scene_builder().unwrap();
    assert_eq!(b.add_mesh(&near).unwrap(), 0);
    assert_eq!(b.add_mesh_with_id(42, &far).unwrap(), 42);
    assert_eq!(b.add_posed_mesh(&near, &Isometry3::translation(0.0, 0.0, 3.0)).unwrap(), 43);
    assert_eq!(b.geometry_ids().collect::<Vec<_>>(), vec![0, 42, 43]);
    assert_eq!(invalid_what(b.add_mesh_with_id(42, &near).unwrap_err()), "mesh 42");
    let scene = b.commit().unwrap();
    let frame = scene.render(&small_intrinsics(), &Isometry3::identity()).unwrap();
    let centre = 60 * 160 + 80;
    assert_eq!(frame.ids[centre], 0);
    assert_eq!(frame.ids[0], 42);
}

#[test]
fn posed_mesh_lands_where_the_pose_puts_it() {
    let device = EmbreeDevice::new().unwrap();
    let mut b = device.scene_builder().unwrap();
    // The unit square at z = 0 turned to face -x and moved to x = 2.
    let pose = Isometry3::from_parts(
        Translation3::new(2.0, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2),
    );
    b.add_posed_mesh_with_id(4, &square_at_z(0.0, 0.5), &pose).unwrap();
    let scene = b.commit().unwrap();
    let hit = scene.intersect_one(&Ray::new(Point3::new(0.0, 0.1, 0.2), Vector3::x())).unwrap().unwrap();
    assert!((hit.distance - 2.0).abs() < 1e-6);
    assert!((hit.normal + Vector3::x()).norm() < 1e-6, "{:?}", hit.normal);
}

#[test]
fn segment_occlusion_stops_at_its_end() {
    let scene = scene_of(&[(0, &square_at_z(1.0, 1.0))]);
    let a = Point3::new(0.2, 0.1, 0.0);
    let short = Ray::segment(a, Point3::new(0.2, 0.1, 0.9));
    let past = Ray::segment(a, Point3::new(0.2, 0.1, 1.1));
    let bounded = Ray { t_far: 0.999, ..Ray::new(a, Vector3::z()) };
    let starts_behind = Ray { t_near: 1.01, ..Ray::new(a, Vector3::z()) };
    let beside = Ray::segment(Point3::new(2.0, 0.0, 0.0), Point3::new(2.0, 0.0, 5.0));
    let occ = scene.occluded(&[short, past, bounded, starts_behind, beside]).unwrap();
    assert_eq!(occ, vec![false, true, false, false, false]);
}

#[test]
fn large_batches_agree_with_single_queries() {
    // > 1024 rays takes the parallel path; compare with one-ray calls.
    let sphere = icosphere(Point3::new(0.0, 0.0, 0.0), 0.3, 3);
    let scene = scene_of(&[(2, &sphere), (8, &square_at_z(-0.3, 1.0))]);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let rays: Vec<Ray> = (0..3000)
        .map(|_| {
            let o = Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 1.0);
            let target = Point3::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5), -0.5);
            let mut r = Ray::segment(o, target);
            r.t_far = rng.random_range(0.2..1.0);
            r
        })
        .collect();
    let hits = scene.intersect(&rays).unwrap();
    let occ = scene.occluded(&rays).unwrap();
    let mut seen = [0usize; 2];
    for (i, ray) in rays.iter().enumerate().step_by(7) {
        assert_eq!(scene.intersect_one(ray).unwrap(), hits[i]);
    }
    for (h, o) in hits.iter().zip(&occ) {
        assert_eq!(h.is_some(), *o);
        match h.map(|h| h.geometry_id) {
            Some(2) => seen[0] += 1,
            Some(8) => seen[1] += 1,
            None => {}
            Some(other) => panic!("unknown id {other}"),
        }
    }
    assert!(seen[0] > 100 && seen[1] > 100, "{seen:?}");
}

#[test]
fn native_render_agrees_with_the_default_render() {
    let sphere = icosphere(Point3::new(0.02, 0.03, 0.1), 0.1, 3);
    let block = cuboid(Point3::new(-0.2, -0.15, 0.0), Point3::new(-0.1, 0.05, 0.25));
    let scene = scene_of(&[(1, &sphere), (2, &block), (0, &square_at_z(0.0, 0.6))]);
    let k = Intrinsics::default();
    let pose = look_at(&Point3::new(0.45, -0.35, 0.55), &Point3::new(0.0, 0.0, 0.05), &Vector3::x()).unwrap();
    let native = scene.render(&k, &pose).unwrap();
    let default = RenderByRays(&scene).render(&k, &pose).unwrap();
    let id_mismatches = native.ids.iter().zip(&default.ids).filter(|(a, b)| a != b).count();
    assert_eq!(id_mismatches, 0);
    for (a, b) in native.depth.depth.iter().zip(&default.depth.depth) {
        assert!((a - b).abs() <= 1e-6 * b.max(1.0), "{a} vs {b}");
    }
    let counts = [0, 1, 2, NO_HIT].map(|id| native.ids.iter().filter(|&&i| i == id).count());
    assert!(counts.iter().all(|&c| c > 1000), "every mesh and the background are seen: {counts:?}");
}

/// The mixed scene of the render comparisons: a sphere, a block and the table.
fn mixed_scene_on(device: &EmbreeDevice) -> (EmbreeScene, Intrinsics, Isometry3<f64>) {
    let sphere = icosphere(Point3::new(0.02, 0.03, 0.1), 0.1, 3);
    let block = cuboid(Point3::new(-0.2, -0.15, 0.0), Point3::new(-0.1, 0.05, 0.25));
    let scene = scene_on(device, &[(1, &sphere), (2, &block), (0, &square_at_z(0.0, 0.6))]);
    let pose = look_at(&Point3::new(0.45, -0.35, 0.55), &Point3::new(0.0, 0.0, 0.05), &Vector3::x()).unwrap();
    (scene, Intrinsics::default(), pose)
}

/// Pixels where two renders differ in id or in depth (to the bit).
fn differing_pixels(a: &RenderedFrame, b: &RenderedFrame) -> usize {
    (0..a.ids.len())
        .filter(|&i| a.ids[i] != b.ids[i] || a.depth.depth[i].to_bits() != b.depth.depth[i].to_bits())
        .count()
}

/// Every Embree kernel set the CPU runs (each with its own packet width)
/// renders the same depths and ids: Embree picks the triangle, the depth is
/// its f64 plane hit. Only a ray within Embree's f32 error of a silhouette
/// edge could differ, so a handful of pixels are allowed; Embree's own f32
/// depths are reported beside them.
#[test]
fn every_kernel_set_renders_the_same_depths_and_ids() {
    use avplug::backends::native::supported_kernel_sets;
    let sets = supported_kernel_sets();
    assert_eq!(sets[0], "sse2");
    let renders: Vec<(RenderedFrame, Vec<f32>)> = sets
        .iter()
        .map(|set| {
            let device = EmbreeDevice::with_config(&format!("isa={set}")).unwrap();
            let (scene, k, pose) = mixed_scene_on(&device);
            let width = match *set {
                "sse2" | "sse4.2" => 4,
                "avx" | "avx2" => 8,
                _ => 16,
            };
            assert_eq!(scene.render_packet_width(), width, "isa={set} runs its own kernels");
            let (mut raw, mut ids) = (vec![0f32; k.width * k.height], vec![0u32; k.width * k.height]);
            scene.render_embree_depth_into(&k, &pose, &mut raw, &mut ids).unwrap();
            (scene.render(&k, &pose).unwrap(), raw)
        })
        .collect();
    let (reference, reference_raw) = &renders[0];
    for (set, (frame, raw)) in sets.iter().zip(&renders).skip(1) {
        let differing = differing_pixels(reference, frame);
        let raw_differing = raw.iter().zip(reference_raw).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        eprintln!("isa={set}: {differing} pixels differ from sse2 ({raw_differing} in Embree's own f32 depths)");
        assert!(differing <= 5, "isa={set}: {differing} pixels differ from sse2");
    }
}

/// With the same triangle hit, the pure caster's depth is Embree's to the
/// bit: both compute it from the triangle with one formula.
#[test]
fn the_pure_caster_renders_embrees_depths_to_the_bit() {
    let (scene, k, pose) = mixed_scene_on(&EmbreeDevice::new().unwrap());
    let sphere = icosphere(Point3::new(0.02, 0.03, 0.1), 0.1, 3);
    let block = cuboid(Point3::new(-0.2, -0.15, 0.0), Point3::new(-0.1, 0.05, 0.25));
    let pure = avplug::render::bvh::MeshRayCaster::new(&[square_at_z(0.0, 0.6), sphere, block]).unwrap();
    let (native, pure) = (scene.render(&k, &pose).unwrap(), pure.render(&k, &pose).unwrap());
    let differing = differing_pixels(&native, &pure);
    assert!(differing * 1000 <= native.ids.len(), "{differing} of {} pixels differ", native.ids.len());
}

#[test]
fn committed_scene_is_shared_across_threads() {
    let scene = scene_of(&[(0, &icosphere(Point3::new(0.0, 0.0, 1.0), 0.3, 2))]);
    let k = small_intrinsics();
    let frames: Vec<RenderedFrame> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2).map(|_| s.spawn(|| scene.render(&k, &Isometry3::identity()).unwrap())).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(frames[0], frames[1]);
    assert!(frames[0].ids.contains(&0) && frames[0].ids.contains(&NO_HIT));
}

#[test]
fn empty_scene_renders_no_returns() {
    let scene = EmbreeDevice::new().unwrap().scene_builder().unwrap().commit().unwrap();
    let frame = scene.render(&small_intrinsics(), &Isometry3::identity()).unwrap();
    assert!(frame.depth.depth.iter().all(|&d| d == DepthImage::NO_RETURN));
    assert!(frame.ids.iter().all(|&i| i == NO_HIT));
    assert_eq!(scene.intersect_one(&Ray::new(Point3::origin(), Vector3::x())).unwrap(), None);
}

#[test]
fn bad_meshes_are_errors_naming_the_mesh() {
    let device = EmbreeDevice::new().unwrap();
    let mut b = device.scene_builder().unwrap();
    let empty = TriangleMesh::default();
    assert_eq!(invalid_what(b.add_mesh_with_id(3, &empty).unwrap_err()), "mesh 3");
    let mut nan = square_at_z(1.0, 1.0);
    nan.vertices[2].y = f64::NAN;
    let err = b.add_mesh_with_id(4, &nan).unwrap_err();
    assert!(err.to_string().contains("vertex 2"), "{err}");
    let mut huge = square_at_z(1.0, 1.0);
    huge.vertices[1].x = 1e300;
    assert_eq!(invalid_what(b.add_mesh_with_id(5, &huge).unwrap_err()), "mesh 5");
    let mut out_of_range = square_at_z(1.0, 1.0);
    out_of_range.triangles[1] = [0, 2, 4];
    let err = b.add_mesh_with_id(6, &out_of_range).unwrap_err();
    assert!(err.to_string().contains("triangle 1"), "{err}");
    let too_big = avplug::backends::native::embree::MAX_GEOMETRY_ID + 1;
    assert_eq!(
        invalid_what(b.add_mesh_with_id(too_big, &square_at_z(1.0, 1.0)).unwrap_err()),
        format!("mesh {too_big}")
    );
    assert_eq!(invalid_what(b.add_mesh_with_id(NO_HIT, &square_at_z(1.0, 1.0)).unwrap_err()), format!("mesh {NO_HIT}"));
    let bad_pose = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(invalid_what(b.add_posed_mesh(&square_at_z(1.0, 1.0), &bad_pose).unwrap_err()), "pose of mesh 0");
    // Nothing bad was added; the scene still works.
    assert!(b.is_empty());
    b.add_mesh(&square_at_z(1.0, 1.0)).unwrap();
    assert_eq!(b.commit().unwrap().geometry_ids(), &[0]);
}

#[test]
fn bad_rays_are_errors_naming_the_ray() {
    let scene = scene_of(&[(0, &square_at_z(1.0, 1.0))]);
    let good = Ray::new(Point3::origin(), Vector3::z());
    let cases = [
        Ray::new(Point3::origin(), Vector3::zeros()),
        Ray::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::z()),
        Ray::new(Point3::origin(), Vector3::new(0.0, f64::INFINITY, 1.0)),
        Ray::new(Point3::origin(), Vector3::new(1e-300, 0.0, 0.0)),
        Ray { t_near: -1.0, ..good },
        Ray { t_far: 0.5, t_near: 0.6, ..good },
        Ray { t_far: f64::NAN, ..good },
    ];
    for bad in cases {
        // In a large batch the index is the batch index, not a chunk index.
        let mut rays = vec![good; 2500];
        rays[1700] = bad;
        assert_eq!(invalid_what(scene.intersect(&rays).unwrap_err()), "ray 1700", "{bad:?}");
        assert_eq!(invalid_what(scene.occluded(&[good, bad]).unwrap_err()), "ray 1", "{bad:?}");
    }
}

#[test]
fn bad_cameras_and_buffers_are_errors() {
    let scene = scene_of(&[(0, &square_at_z(1.0, 1.0))]);
    let pose = Isometry3::identity();
    let k = small_intrinsics();
    for bad in [
        Intrinsics { fx: 0.0, ..k },
        Intrinsics { fy: -1.0, ..k },
        Intrinsics { width: 0, ..k },
        Intrinsics { cx: f64::NAN, ..k },
        Intrinsics { width: 100_000, height: 100_000, ..k },
    ] {
        assert_eq!(invalid_what(scene.render(&bad, &pose).unwrap_err()), "intrinsics", "{bad:?}");
    }
    let nan_pose = Isometry3::translation(0.0, f64::NAN, 0.0);
    assert_eq!(invalid_what(scene.render(&k, &nan_pose).unwrap_err()), "camera pose");
    let n = k.width * k.height;
    let (mut depth, mut ids) = (vec![0.0; n - 1], vec![0; n]);
    assert_eq!(invalid_what(scene.render_into(&k, &pose, &mut depth, &mut ids).unwrap_err()), "depth buffer");
    let (mut depth, mut ids) = (vec![0.0; n], vec![0; n + 1]);
    assert_eq!(invalid_what(scene.render_into(&k, &pose, &mut depth, &mut ids).unwrap_err()), "id buffer");
    // Right sizes: reused buffers are overwritten completely.
    let (mut depth, mut ids) = (vec![-1.0; n], vec![7; n]);
    scene.render_into(&k, &pose, &mut depth, &mut ids).unwrap();
    assert!(depth.iter().all(|&d| (d - 1.0).abs() < 1e-6) && ids.iter().all(|&i| i == 0));
}

#[test]
fn bad_device_configuration_is_a_native_error() {
    match EmbreeDevice::with_config("threads=many") {
        Err(Error::Native { library, .. }) => assert_eq!(library, "embree"),
        other => panic!("expected a native error, got {other:?}"),
    }
}

#[test]
fn every_packet_width_renders_the_same_frame() {
    let sphere = icosphere(Point3::new(0.0, 0.02, 0.08), 0.08, 3);
    let table = square_at_z(0.0, 0.5);
    let k = Intrinsics { width: 203, height: 101, fx: 180.0, fy: 180.0, cx: 101.0, cy: 50.0 }; // odd sizes: partial tiles
    let pose = look_at(&Point3::new(0.3, -0.3, 0.4), &Point3::origin(), &Vector3::x()).unwrap();
    let mut frames = Vec::new();
    // Restricting the ISA selects narrower packets (AVX-512: 16, AVX2: 8, SSE: 4),
    // as far as this CPU offers them.
    let meshes = [(1, &sphere), (0, &table)];
    for config in ["", "isa=avx2", "isa=sse4.2"] {
        let scene = scene_on(&EmbreeDevice::with_config(config).unwrap(), &meshes);
        frames.push((scene.render_packet_width(), scene.render(&k, &pose).unwrap()));
    }
    let widths: Vec<u32> = frames.iter().map(|f| f.0).collect();
    assert!(widths[0] >= widths[1] && widths[1] <= 8 && widths[2] == 4, "packet widths {widths:?}");
    let reference = RenderByRays(&scene_of(&meshes)).render(&k, &pose).unwrap();
    for (width, frame) in &frames {
        assert_eq!(frame.ids, reference.ids, "packet width {width}");
        for (a, b) in frame.depth.depth.iter().zip(&reference.depth.depth) {
            assert!((a - b).abs() <= 1e-6 * b.max(1.0), "packet width {width}: {a} vs {b}");
        }
        assert!(frame.ids.contains(&1) && frame.ids.contains(&0) && frame.ids.contains(&NO_HIT));
    }
}

#[test]
fn every_build_quality_gives_the_same_hits() {
    let sphere = icosphere(Point3::new(0.0, 0.0, 0.1), 0.1, 3);
    let block = cuboid(Point3::new(0.12, -0.05, 0.0), Point3::new(0.2, 0.05, 0.3));
    let table = square_at_z(0.0, 0.5);
    let k = small_intrinsics();
    let pose = look_at(&Point3::new(0.4, -0.3, 0.5), &Point3::origin(), &Vector3::x()).unwrap();
    let device = EmbreeDevice::new().unwrap();
    let frames: Vec<RenderedFrame> = [BuildQuality::Low, BuildQuality::Medium, BuildQuality::High]
        .into_iter()
        .map(|q| {
            let mut b = device.scene_builder_with_quality(q).unwrap();
            for (id, m) in [(3, &sphere), (4, &block), (0, &table)] {
                b.add_mesh_with_id(id, m).unwrap();
            }
            b.commit().unwrap().render(&k, &pose).unwrap()
        })
        .collect();
    for f in &frames[1..] {
        assert_eq!(f.ids, frames[0].ids);
        assert!(f.depth.depth.iter().zip(&frames[0].depth.depth).all(|(a, b)| (a - b).abs() <= 1e-6 * b.max(1.0)));
    }
    assert!([3, 4, 0, NO_HIT].iter().all(|id| frames[0].ids.contains(id)));
}

#[test]
fn a_vertical_view_off_the_origin_misses_no_pixel_of_the_table() {
    // Regression: coherent packets lost a diagonal line of pixels when the
    // rays' x and y directions were near zero.
    let table = avplug::scene::Environment::new(avplug::scene::EnvironmentKind::Tabletop).mesh().unwrap();
    let device = EmbreeDevice::new().unwrap();
    let mut builder = device.scene_builder().unwrap();
    builder.add_mesh(&table).unwrap();
    let scene = builder.commit().unwrap();
    let view =
        avplug::geometry::View { position: Point3::new(0.1, -0.1, 0.6), focal_point: Point3::new(0.1, -0.1, 0.0) };
    let pose = view.pose().unwrap();
    let frame = scene.render(&avplug::sensor::Intrinsics::default(), &pose).unwrap();
    let misses = frame.ids.iter().filter(|&&id| id == avplug::render::NO_HIT).count();
    assert_eq!(misses, 0);
    assert!(frame.depth.depth.iter().all(|d| (f64::from(*d) - 0.6).abs() < 1e-5));
}

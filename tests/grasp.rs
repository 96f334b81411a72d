//! Known-answer tests of the pure-Rust ray caster, the suction quality model,
//! grasp sets and the expected grasp quality map.

use std::f64::consts::PI;

use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::model::in_suction_wrench_space;
use avplug::grasp::quality_map::{quality_colour, AZIMUTH_BINS, POLAR_BINS};
use avplug::grasp::{
    CacheOutcome, GraspSet, GraspSetParams, Gravity, QualityMap, RigidBody, SealFailure, SuctionCup, SuctionGrasp,
    SuctionModel, WeightedPose,
};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::{Ray, RayCaster};
use avplug::Error;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::support::{cuboid, revolution, triangle_at_z1};

// ---------------------------------------------------------------- shapes

fn merge(meshes: &[TriangleMesh]) -> TriangleMesh {
    let mut out = TriangleMesh::default();
    for m in meshes {
        let base = out.vertices.len() as u32;
        out.vertices.extend(&m.vertices);
        out.triangles.extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    out
}

fn sphere(radius: f64, segments: usize, stacks: usize) -> TriangleMesh {
    let profile: Vec<(f64, f64)> = (0..=stacks)
        .map(|k| {
            let t = PI * (1.0 - k as f64 / stacks as f64);
            (if k == 0 || k == stacks { 0.0 } else { radius * t.sin() }, radius * t.cos())
        })
        .collect();
    revolution(&profile, segments)
}

/// A cylinder about z, `length` long, centred at the origin.
fn cylinder(radius: f64, length: f64, segments: usize) -> TriangleMesh {
    let h = length / 2.0;
    let mut profile = vec![(0.0, -h), (radius, -h)];
    for k in 1..20 {
        profile.push((radius, -h + length * k as f64 / 20.0));
    }
    profile.extend([(radius, h), (0.0, h)]);
    revolution(&profile, segments)
}

fn model(mesh: TriangleMesh, mass_kg: f64, com: Point3<f64>) -> SuctionModel {
    SuctionModel::new(RigidBody::new(mesh, mass_kg, com).unwrap(), SuctionCup::default()).unwrap()
}

/// A 10 cm cube of 50 g (a cardboard box) centred at the origin.
fn cube_model() -> SuctionModel {
    model(cuboid([0.0; 3], [0.05; 3]), 0.05, Point3::origin())
}

fn q(m: &SuctionModel, contact: [f64; 3], approach: [f64; 3]) -> f64 {
    m.quality_seeded(&Point3::from(contact), &Vector3::from(approach), Gravity::AlongApproach, 7).unwrap()
}

// ---------------------------------------------------------------- ray caster

/// Reference: every triangle tested, nearest hit kept.
fn brute_force(mesh: &TriangleMesh, ray: &Ray) -> Option<(f64, u32)> {
    let mut best: Option<(f64, u32)> = None;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = ray.direction.cross(&e2);
        let det = e1.dot(&p);
        if det.abs() < 1e-300 {
            continue;
        }
        let s = ray.origin - a;
        let u = s.dot(&p) / det;
        let q = s.cross(&e1);
        let v = ray.direction.dot(&q) / det;
        let t = e2.dot(&q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t >= ray.t_near && t <= ray.t_far && best.map_or(true, |b| t < b.0) {
            best = Some((t, i as u32));
        }
    }
    best
}

#[test]
fn ray_hits_a_triangle_at_the_known_point_with_the_winding_normal() {
    let tri = triangle_at_z1();
    let caster = MeshRayCaster::new(&[tri]).unwrap();
    let down = Ray::new(Point3::new(0.25, 0.25, 3.0), Vector3::new(0.0, 0.0, -2.0));
    let hit = caster.intersect_one(&down).unwrap();
    // t is in units of the direction's length: 2 m away at |d| = 2 is t = 1.
    assert!((hit.distance - 1.0).abs() < 1e-15);
    assert_eq!((hit.geometry_id, hit.primitive_id), (0, 0));
    // Counter-clockwise seen from +z: normal +z, also when hit from below.
    assert_eq!(hit.normal, Vector3::z());
    let up = Ray::new(Point3::new(0.25, 0.25, -1.0), Vector3::z());
    let hit_up = caster.intersect_one(&up).unwrap();
    assert!((hit_up.distance - 2.0).abs() < 1e-15);
    assert_eq!(hit_up.normal, Vector3::z());
    // Outside the triangle, beyond t_far, and a parallel ray: misses.
    assert!(caster.intersect_one(&Ray::new(Point3::new(0.6, 0.6, 3.0), -Vector3::z())).is_none());
    assert!(caster.intersect_one(&Ray { t_far: 1.9, ..Ray::new(Point3::new(0.2, 0.2, 3.0), -Vector3::z()) }).is_none());
    assert!(caster.intersect_one(&Ray::new(Point3::new(-1.0, 0.2, 1.0), Vector3::x())).is_none());
    // Exactly on the hypotenuse and on a vertex: hit.
    assert!(caster.intersect_one(&Ray::new(Point3::new(0.5, 0.5, 3.0), -Vector3::z())).is_some());
    assert!(caster.intersect_one(&Ray::new(Point3::new(0.0, 0.0, 3.0), -Vector3::z())).is_some());
    assert_eq!(
        caster.occluded(&[down, Ray::segment(Point3::new(0.2, 0.2, 3.0), Point3::new(0.2, 0.2, 1.5))]).unwrap(),
        vec![true, false]
    );
}

#[test]
fn rays_hit_the_faces_of_a_box_and_ids_follow_insertion_order() {
    let a = cuboid([0.0; 3], [0.5, 1.0, 2.0]);
    let b = cuboid([10.0, 0.0, 0.0], [1.0; 3]);
    let caster = MeshRayCaster::new(&[a, b]).unwrap();
    assert_eq!(caster.mesh_count(), 2);
    let rays = [
        Ray::new(Point3::new(-5.0, 0.1, 0.2), Vector3::x()),
        Ray::new(Point3::new(0.1, 0.2, 9.0), -Vector3::z()),
        Ray::new(Point3::new(0.0, 0.0, 0.0), Vector3::y()),
        Ray::new(Point3::new(5.0, 0.3, -0.4), Vector3::x()),
        Ray::new(Point3::new(5.0, 5.0, 5.0), Vector3::x()),
    ];
    let hits = caster.intersect(&rays).unwrap();
    let h: Vec<_> = hits.iter().map(|h| h.map(|h| (h.distance, h.geometry_id, h.normal))).collect();
    assert_eq!(h[0], Some((4.5, 0, -Vector3::x())));
    assert_eq!(h[1], Some((7.0, 0, Vector3::z())));
    // From inside: the far face, its normal pointing along the ray (outward).
    assert_eq!(h[2], Some((1.0, 0, Vector3::y())));
    assert_eq!(h[3], Some((4.0, 1, -Vector3::x())));
    assert_eq!(h[4], None);
    // A ray along the box's top face diagonal edge region hits exactly.
    let diag = caster.intersect_one(&Ray::new(Point3::new(0.25, 0.5, 5.0), -Vector3::z())).unwrap();
    assert_eq!(diag.distance, 3.0);
}

#[test]
fn sphere_hits_match_brute_force_and_the_radius() {
    let r = 0.3;
    let mesh = sphere(r, 48, 24);
    let caster = MeshRayCaster::new(std::slice::from_ref(&mesh)).unwrap();
    assert_eq!(caster.triangle_count(), mesh.triangles.len());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut hits = 0;
    for _ in 0..2000 {
        let o = Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let target = Point3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
        let ray = Ray::new(o, target - o);
        let got = caster.intersect_one(&ray);
        let want = brute_force(&mesh, &ray);
        match (got, want) {
            (Some(g), Some((t, _))) => {
                assert!((g.distance - t).abs() < 1e-12, "{ray:?}: {} vs {t}", g.distance);
                let p = ray.origin + ray.direction * g.distance;
                // Inscribed facets: within the tessellation sag of the radius.
                assert!(p.coords.norm() <= r + 1e-12 && p.coords.norm() > r * 0.99);
                hits += 1;
            }
            (None, None) => {}
            (g, w) => panic!("{ray:?}: caster {g:?}, brute force {w:?}"),
        }
    }
    assert!(hits > 500);
    // Straight at the centre from 1 m: the pole is a vertex at exactly r.
    let top = caster.intersect_one(&Ray::new(Point3::new(0.0, 0.0, 1.0), -Vector3::z())).unwrap();
    assert!((top.distance - (1.0 - r)).abs() < 1e-12);
    assert!(top.normal.z > 0.99);
}

#[test]
fn degenerate_inputs_build_a_usable_tree() {
    // 3000 copies of one triangle (coincident centroids), a zero-area
    // triangle, and triangles spaced geometrically along x (lopsided splits).
    let mut vertices = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
    let mut triangles = vec![[0, 1, 2]; 3000];
    vertices.push(Point3::new(5.0, 5.0, 5.0));
    triangles.push([3, 3, 3]);
    for k in 0..200 {
        let x = 2.0 + 1.1f64.powi(k);
        let b = vertices.len() as u32;
        vertices.extend([Point3::new(x, -1.0, -1.0), Point3::new(x, 1.0, -1.0), Point3::new(x, 0.0, 1.0)]);
        triangles.push([b, b + 1, b + 2]);
    }
    let mesh = TriangleMesh::new("degenerate", vertices, triangles).unwrap();
    let caster = MeshRayCaster::new(std::slice::from_ref(&mesh)).unwrap();
    assert_eq!(caster.triangle_count(), 3200);
    let down = caster.intersect_one(&Ray::new(Point3::new(0.2, 0.2, 1.0), -Vector3::z())).unwrap();
    assert_eq!(down.distance, 1.0);
    assert!(down.primitive_id < 3000);
    let along = Ray::new(Point3::new(0.5, 0.0, 0.0), Vector3::x());
    let hit = caster.intersect_one(&along).unwrap();
    assert_eq!(Some((hit.distance, hit.primitive_id)), brute_force(&mesh, &along).map(|(t, i)| (t, i)));
    assert!((hit.distance - 2.5).abs() < 1e-12);
    let far = Ray { t_near: 100.0, ..along };
    let h = caster.intersect_one(&far).unwrap();
    assert_eq!(Some((h.distance, h.primitive_id)), brute_force(&mesh, &far));
    assert!(caster.occluded_one(&far) && !caster.occluded_one(&Ray { t_far: 1.9, ..along }));
}

#[test]
fn bad_rays_and_meshes_are_errors() {
    let caster = MeshRayCaster::new(&[cuboid([0.0; 3], [1.0; 3])]).unwrap();
    let zero = Ray::new(Point3::origin(), Vector3::zeros());
    let nan = Ray::new(Point3::new(f64::NAN, 0.0, 0.0), Vector3::x());
    assert!(matches!(caster.intersect(&[zero]), Err(Error::InvalidInput { .. })));
    assert!(matches!(caster.occluded(&[nan]), Err(Error::InvalidInput { .. })));
    assert!(caster.intersect_one(&zero).is_none());
    assert!(matches!(MeshRayCaster::new(&[TriangleMesh::default()]), Err(Error::Mesh { .. })));
}

// ---------------------------------------------------------------- seal and wrench

#[test]
fn the_centre_of_a_flat_face_seals_with_quality_near_one() {
    let m = cube_model();
    let seal = m.seal(&Point3::new(0.0, 0.0, 0.05), &-Vector3::z()).unwrap().unwrap();
    assert!(seal.max_strain < 1e-12);
    assert_eq!(seal.ring.len(), 8);
    assert!((seal.apex - Point3::new(0.0, 0.0, 0.07)).norm() < 1e-12);
    let quality = q(&m, [0.0, 0.0, 0.05], [0.0, 0.0, -1.0]);
    assert!(quality >= 0.95, "q = {quality}");
    let nominal = SuctionModel::new(m.object().clone(), m.cup().without_perturbation()).unwrap();
    assert_eq!(q(&nominal, [0.0, 0.0, 0.05], [0.0, 0.0, -1.0]), 1.0);
    // Every face, approached along its inward normal.
    for (c, a) in [([0.05, 0.0, 0.0], [-1.0, 0.0, 0.0]), ([0.0, -0.05, 0.0], [0.0, 1.0, 0.0])] {
        assert!(q(&m, c, a) >= 0.95);
    }
}

#[test]
fn a_tilted_approach_seals_up_to_the_cone_spring_limit() {
    // On a plane tilted by a from the cup, vertex i lands r tan(a) cos(theta_i)
    // off the contact plane; the cone springs (h = 20 mm, r = 7.5 mm) reach
    // 10 % strain at tan(a) = 0.303, a = 16.9 deg.
    let m = cube_model();
    let tilted = |deg: f64| Vector3::new(0.0, deg.to_radians().sin(), -deg.to_radians().cos());
    let seal = m.seal(&Point3::new(0.0, 0.0, 0.05), &tilted(16.0)).unwrap().unwrap();
    assert!(seal.max_strain > 0.08 && seal.max_strain < 0.1, "{}", seal.max_strain);
    assert!(matches!(
        m.seal(&Point3::new(0.0, 0.0, 0.05), &tilted(17.5)).unwrap(),
        Err(SealFailure::SpringStrain { .. })
    ));
}

#[test]
fn edges_and_corners_do_not_seal() {
    let m = cube_model();
    let edge = Point3::new(0.05, 0.0, 0.05);
    assert!(matches!(m.seal(&edge, &-Vector3::z()).unwrap(), Err(SealFailure::RingOffSurface { .. })));
    let bisector = Vector3::new(-1.0, 0.0, -1.0);
    assert!(matches!(m.seal(&edge, &bisector).unwrap(), Err(SealFailure::SpringStrain { .. })));
    // The object pose error (0.1 rad about the centre of mass, 7 cm away)
    // shifts the grasp by up to a cup radius, so a rare sample still seals.
    assert!(q(&m, [0.05, 0.0, 0.05], [0.0, 0.0, -1.0]) <= 0.05);
    assert!(q(&m, [0.05, 0.0, 0.05], [-1.0, 0.0, -1.0]) <= 0.05);
    let corner = [0.05, 0.05, 0.05];
    assert!(m.seal(&Point3::from(corner), &Vector3::new(-1.0, -1.0, -1.0)).unwrap().is_err());
    assert!(q(&m, corner, [-1.0, -1.0, -1.0]) <= 0.05);
    assert!(q(&m, corner, [0.0, 0.0, -1.0]) <= 0.05);
    // 4 mm from the edge the ring (7.5 mm) hangs over it.
    assert!(m.seal(&Point3::new(0.046, 0.0, 0.05), &-Vector3::z()).unwrap().is_err());
}

#[test]
fn a_cylinder_narrower_than_the_cup_does_not_seal() {
    let m = model(cylinder(0.003, 0.1, 32), 0.01, Point3::origin());
    let side = Point3::new(0.003, 0.0, 0.0);
    assert!(matches!(m.seal(&side, &-Vector3::x()).unwrap(), Err(SealFailure::RingOffSurface { .. })));
    assert_eq!(q(&m, [0.003, 0.0, 0.0], [-1.0, 0.0, 0.0]), 0.0);
    // Its 6 mm end cap is smaller than the cup too.
    assert_eq!(q(&m, [0.0, 0.0, 0.05], [0.0, 0.0, -1.0]), 0.0);
}

#[test]
fn spheres_seal_when_much_larger_than_the_cup_only() {
    let big = model(sphere(0.05, 96, 48), 0.1, Point3::origin());
    let q_big = q(&big, [0.0, 0.0, 0.05], [0.0, 0.0, -1.0]);
    assert!(q_big >= 0.9, "q = {q_big}");
    // Off the pole too (the contact lies on a facet, approach toward the centre).
    let dir = Vector3::new(1.0, 0.5, 0.3).normalize();
    let hit = big.caster().intersect_one(&Ray::new(Point3::from(dir * 0.2), -dir)).unwrap();
    let contact = Point3::from(dir * (0.2 - hit.distance));
    assert!(big.quality_seeded(&contact, &-dir, Gravity::AlongApproach, 1).unwrap() >= 0.9);
    // Radius 9 mm: the ring lands on it, the seated cone fits, but the
    // surface under the lip is inclined 56 deg, beyond what the lip bends to.
    let mid = model(sphere(0.009, 96, 48), 0.01, Point3::origin());
    assert!(matches!(
        mid.seal(&Point3::new(0.0, 0.0, 0.009), &-Vector3::z()).unwrap(),
        Err(SealFailure::LipSlope { angle_rad, .. }) if (angle_rad.to_degrees() - 56.4).abs() < 2.0
    ));
    let small = model(sphere(0.004, 48, 24), 0.01, Point3::origin());
    assert!(matches!(
        small.seal(&Point3::new(0.0, 0.0, 0.004), &-Vector3::z()).unwrap(),
        Err(SealFailure::RingOffSurface { .. })
    ));
    assert_eq!(q(&small, [0.0, 0.0, 0.004], [0.0, 0.0, -1.0]), 0.0);
}

#[test]
fn an_overhang_inside_the_cone_blocks_the_seal() {
    // A floor with a thin bar 9-11 mm above it, 3.5-4.5 mm to the side: no
    // perimeter vertex lies under it, but the cone's edges pass through it.
    let floor = cuboid([0.0, 0.0, -0.01], [0.05, 0.05, 0.01]);
    let bar = cuboid([0.0, 0.004, 0.01], [0.02, 0.0005, 0.001]);
    let m = model(merge(&[floor.clone(), bar]), 0.1, Point3::new(0.0, 0.0, -0.01));
    assert!(matches!(m.seal(&Point3::origin(), &-Vector3::z()).unwrap(), Err(SealFailure::ConeCollides { .. })));
    let open = model(floor, 0.1, Point3::new(0.0, 0.0, -0.01));
    assert!(open.seal(&Point3::origin(), &-Vector3::z()).unwrap().is_ok());
}

#[test]
fn a_heavy_object_held_far_from_its_centre_of_mass_is_not_resisted() {
    // A 30 x 4 x 4 cm bar; the cup on its top face.
    let bar = cuboid([0.0; 3], [0.15, 0.02, 0.02]);
    // 500 g is heavy for a 15 mm cup: half its vacuum force.
    let heavy = model(bar.clone(), 0.5, Point3::origin());
    let light = model(bar, 0.05, Point3::origin());
    let (far, centre, down) = (Point3::new(0.13, 0.0, 0.02), Point3::new(0.0, 0.0, 0.02), -Vector3::z());
    let w = heavy.wrench(&far, &down, &Point3::origin(), &down).unwrap();
    let mg = 0.5 * 9.81;
    // The cup pulls the object toward itself (-z of the contact frame) by its
    // weight and holds the 0.13 m lever's moment, beyond the bending limit.
    assert!((w.force - Vector3::new(0.0, 0.0, -mg)).norm() < 1e-12);
    assert!((w.torque.norm() - 0.13 * mg).abs() < 1e-12 && w.torque.z.abs() < 1e-12);
    assert!(!w.resisted);
    assert!(heavy.wrench(&centre, &down, &Point3::origin(), &down).unwrap().resisted);
    assert!(q(&heavy, [0.13, 0.0, 0.02], [0.0, 0.0, -1.0]) <= 0.05);
    assert!(q(&heavy, [0.0, 0.0, 0.02], [0.0, 0.0, -1.0]) >= 0.95);
    // Even the light one cannot be held by its end (0.13 m x 0.49 N > 0.04 N m).
    assert!(q(&light, [0.13, 0.0, 0.02], [0.0, 0.0, -1.0]) <= 0.05);
    assert!(q(&light, [0.05, 0.0, 0.02], [0.0, 0.0, -1.0]) >= 0.95);
    assert!(q(&light, [0.0, 0.0, 0.02], [0.0, 0.0, -1.0]) >= 0.95);
    // Both seal: the failure is the wrench, not the seal.
    assert!(heavy.seal(&far, &down).unwrap().is_ok());
}

#[test]
fn the_wrench_space_limits_are_the_published_inequalities() {
    let cup = SuctionCup::default();
    let v = cup.vacuum_force_n;
    assert!((v - 60_000.0 * PI * 0.0075 * 0.0075).abs() < 1e-12);
    // Pulling off: up to the vacuum force.
    assert!(in_suction_wrench_space(&cup, &Vector3::new(0.0, 0.0, -0.99 * v), &Vector3::zeros()));
    assert!(!in_suction_wrench_space(&cup, &Vector3::new(0.0, 0.0, -1.01 * v), &Vector3::zeros()));
    // Shear: sqrt3 |f_x| <= mu (f_z + V).
    let shear = cup.friction * v / 3f64.sqrt();
    assert!(in_suction_wrench_space(&cup, &Vector3::new(0.99 * shear, 0.0, 0.0), &Vector3::zeros()));
    assert!(!in_suction_wrench_space(&cup, &Vector3::new(0.0, 1.01 * shear, 0.0), &Vector3::zeros()));
    // Pressing the object into the cup raises the friction limit.
    assert!(in_suction_wrench_space(&cup, &Vector3::new(1.5 * shear, 0.0, v), &Vector3::zeros()));
    // Torsion and bending.
    let torsion = cup.radius_m * cup.friction * v / 3f64.sqrt();
    assert!(!in_suction_wrench_space(&cup, &Vector3::zeros(), &Vector3::new(0.0, 0.0, 1.01 * torsion)));
    let bend = PI * cup.radius_m * cup.bending_kappa_n / 2f64.sqrt();
    assert!(in_suction_wrench_space(&cup, &Vector3::zeros(), &Vector3::new(0.99 * bend, 0.0, 0.0)));
    assert!(!in_suction_wrench_space(&cup, &Vector3::zeros(), &Vector3::new(0.0, -1.01 * bend, 0.0)));
    // A side grasp on a 1 cm plate holds by friction: 200 g yes, 500 g no
    // (the 5 mm lever keeps the bending moment within its limit for both).
    let side = |mass| {
        let m = model(cuboid([0.0; 3], [0.005, 0.05, 0.05]), mass, Point3::origin());
        m.wrench(&Point3::new(0.005, 0.0, 0.0), &-Vector3::x(), &Point3::origin(), &-Vector3::z()).unwrap().resisted
    };
    assert!(side(0.2) && !side(0.5));
    // On a 10 cm cube the 5 cm lever of the same 200 g bends the cup off.
    let cube = model(cuboid([0.0; 3], [0.05; 3]), 0.2, Point3::origin());
    let w = cube.wrench(&Point3::new(0.05, 0.0, 0.0), &-Vector3::x(), &Point3::origin(), &-Vector3::z()).unwrap();
    assert!(!w.resisted && (w.torque.norm() - 0.05 * 0.2 * 9.81).abs() < 1e-12);
    // Too heavy for the vacuum even at the centre of mass.
    let m = model(cuboid([0.0; 3], [0.05; 3]), 1.5, Point3::origin());
    let w = m.wrench(&Point3::new(0.0, 0.0, 0.05), &-Vector3::z(), &Point3::origin(), &-Vector3::z()).unwrap();
    assert!(!w.resisted && w.torque.norm() < 1e-12);
}

// ---------------------------------------------------------------- the bending limit

#[test]
fn the_default_bending_limit_is_where_a_rigid_lip_unloads_one_side() {
    let cup = SuctionCup::default();
    let (v, r) = (cup.vacuum_force_n, cup.radius_m);
    let limit = cup.bending_moment_limit_nm();
    assert!((limit - PI * r * cup.bending_kappa_n / 2f64.sqrt()).abs() < 1e-15);
    // kappa = 2.4 N rounds V / (sqrt2 pi) = 2.386 N: the limit is V r / 2 to 1 %.
    assert!((limit / (v * r / 2.0) - 1.0).abs() < 0.01, "{limit} against V r / 2 = {}", v * r / 2.0);
    // Ring statics: a lip line load q(t) = V / (2 pi r) + M cos t / (pi r^2)
    // carries the vacuum's V and the moment M, and first reaches zero at M = V r / 2.
    let load = |m: f64, t: f64| v / (2.0 * PI * r) + m * t.cos() / (PI * r * r);
    let n = 3600;
    let dt = 2.0 * PI / n as f64;
    let m = v * r / 2.0;
    let (force, moment): (f64, f64) = (0..n)
        .map(|i| {
            let t = (i as f64 + 0.5) * dt;
            (load(m, t) * r * dt, load(m, t) * r * t.cos() * r * dt)
        })
        .fold((0.0, 0.0), |(f, mo), (df, dm)| (f + df, mo + dm));
    assert!((force - v).abs() < 1e-9 * v && (moment - m).abs() < 1e-9 * m, "{force} N, {moment} N m");
    assert!(load(m, PI).abs() < 1e-9 * v && load(0.99 * m, PI) > 0.0 && load(1.01 * m, PI) < 0.0);
}

/// A 250 x 40 x 40 mm bar of `mass` with the cup on its top face `d` from
/// the centre of mass, pulled straight off: the wrench check and the robust
/// quality and the seal rate.
fn bar_held_at(cup: SuctionCup, mass: f64, d: f64) -> (bool, f64, f64) {
    let body = RigidBody::new(cuboid([0.0; 3], [0.125, 0.02, 0.02]), mass, Point3::origin()).unwrap();
    let m = SuctionModel::new(body, cup).unwrap();
    let (c, down) = (Point3::new(d, 0.0, 0.02), -Vector3::z());
    let w = m.wrench(&c, &down, &Point3::origin(), &down).unwrap();
    // The whole moment m g d is about one tangent axis of the contact frame.
    let mgd = mass * 9.81 * d;
    let (tx, ty) = (w.torque.x.abs(), w.torque.y.abs());
    assert!((tx.max(ty) - mgd).abs() < 1e-12 && tx.min(ty) < 1e-12 && w.torque.z.abs() < 1e-12, "{w:?}");
    let seal_rate = m.seal_rate(&c, &down, Gravity::AlongApproach, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    (w.resisted, m.quality_seeded(&c, &down, Gravity::AlongApproach, 9).unwrap(), seal_rate)
}

#[test]
fn a_bar_held_off_its_centre_of_mass_fails_where_m_g_d_passes_the_bending_limit() {
    let cup = SuctionCup::default();
    let mass = 0.05;
    // The lever at which m g d reaches the limit: 81.5 mm for 50 g.
    let critical = cup.bending_moment_limit_nm() / (mass * 9.81);
    assert!(critical > 0.07 && critical < 0.1, "{critical}");
    // 15 % either side: a limit 20 % higher or lower would flip one verdict.
    let (inside, q_inside, _) = bar_held_at(cup, mass, 0.85 * critical);
    let (outside, q_outside, sealed_outside) = bar_held_at(cup, mass, 1.15 * critical);
    assert!(inside && q_inside >= 0.9, "0.85 d*: {inside}, q {q_inside}");
    assert!(!outside && q_outside <= 0.1, "1.15 d*: {outside}, q {q_outside}");
    // The far grasp seals; it is the wrench that fails.
    assert!(sealed_outside >= 0.9, "seal rate {sealed_outside}");
    // The verdicts follow the limit: 20 % more kappa holds the far grasp,
    // 20 % less drops the near one.
    let stiffer = SuctionCup { bending_kappa_n: 1.2 * cup.bending_kappa_n, ..cup };
    let softer = SuctionCup { bending_kappa_n: 0.8 * cup.bending_kappa_n, ..cup };
    assert!(bar_held_at(stiffer, mass, 1.15 * critical).0 && !bar_held_at(softer, mass, 0.85 * critical).0);
    // At a fixed lever the mass decides: the critical mass is limit / (g d).
    let d = 0.04;
    let m_star = cup.bending_moment_limit_nm() / (9.81 * d);
    assert!(bar_held_at(cup, 0.8 * m_star, d).0 && !bar_held_at(cup, 1.2 * m_star, d).0);
}

#[cfg(feature = "cli")]
#[test]
fn density_and_mass_options_move_the_grasps_as_the_bending_limit_says() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bar.obj");
    avplug::scene::write_obj(&path, &cuboid([0.0; 3], [0.125, 0.02, 0.02])).unwrap();
    let p = path.to_str().unwrap();
    let mean_q = |extra: &[&str]| -> f64 {
        let mut args = vec!["grasps", p, "--count", "60"];
        args.extend(extra);
        let text = crate::support::ok(&crate::support::avplug(&args));
        let line = text.lines().find(|l| l.starts_with("mean q")).unwrap_or_else(|| panic!("{text}"));
        line.split_whitespace().last().unwrap().parse().unwrap()
    };
    // Hollow (100 kg/m^3): 40 g, held up to about 100 mm from the centre;
    // solid (1000 kg/m^3): 400 g, only within 10 mm of it.
    let hollow = mean_q(&["--density", "hollow"]);
    let solid = mean_q(&["--density", "solid"]);
    assert!(hollow > solid + 0.3, "hollow {hollow}, solid {solid}");
    // The same mass given directly gives the same set.
    assert_eq!(mean_q(&["--mass", "0.04"]), hollow);
    // Heavier than the vacuum force (1.08 kg): nothing holds.
    assert_eq!(mean_q(&["--mass", "1.2"]), 0.0);
}

#[test]
fn quality_is_deterministic_for_a_seed() {
    let m = model(sphere(0.02, 64, 32), 0.05, Point3::origin());
    let (c, a) = (Point3::new(0.0, 0.0, 0.02), -Vector3::z());
    let q1 = m.quality_seeded(&c, &a, Gravity::AlongApproach, 11).unwrap();
    assert_eq!(q1, m.quality_seeded(&c, &a, Gravity::AlongApproach, 11).unwrap());
    assert!((0.0..=1.0).contains(&q1));
}

#[test]
fn quality_is_the_fraction_of_samples_that_seal_and_resist() {
    // The quality loop skips the seal's rays when the wrench already fails;
    // replaying the same random stream sample by sample must agree with it.
    let bar = model(cuboid([0.0; 3], [0.15, 0.02, 0.02]), 0.2, Point3::origin());
    for x in [0.0, 0.02, 0.03, 0.14] {
        let (c, a) = (Point3::new(x, 0.0, 0.02), -Vector3::z());
        let q = bar.quality(&c, &a, Gravity::AlongApproach, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let outcomes: Vec<_> =
            (0..100).map(|_| bar.sample(&c, &a, Gravity::AlongApproach, &mut rng).unwrap()).collect();
        assert_eq!(q, outcomes.iter().filter(|o| o.resisted).count() as f64 / 100.0);
        assert!(outcomes.iter().all(|o| o.sealed || !o.resisted));
        if x == 0.02 {
            // 2 cm off the centre of mass a 200 g bar is sometimes sealed but
            // not held: the full path evaluates the seal on its own.
            assert!(outcomes.iter().any(|o| o.sealed && !o.resisted));
            assert!(outcomes.iter().any(|o| o.resisted));
        }
    }
}

#[test]
fn bad_cups_and_grasps_are_rejected() {
    for bad in [
        SuctionCup { radius_m: 0.0, ..SuctionCup::default() },
        SuctionCup { perimeter_vertices: 2, ..SuctionCup::default() },
        SuctionCup { friction: f64::NAN, ..SuctionCup::default() },
        SuctionCup { max_spring_strain: 1.0, ..SuctionCup::default() },
        SuctionCup { samples: 0, ..SuctionCup::default() },
        SuctionCup { com_sigma_m: -1.0, ..SuctionCup::default() },
    ] {
        assert!(matches!(bad.validate(), Err(Error::InvalidInput { .. })), "{bad:?}");
    }
    let m = cube_model();
    assert!(matches!(m.seal(&Point3::origin(), &Vector3::zeros()), Err(Error::InvalidInput { .. })));
    assert!(matches!(
        m.quality_seeded(&Point3::new(f64::NAN, 0.0, 0.0), &Vector3::z(), Gravity::AlongApproach, 0),
        Err(Error::InvalidInput { .. })
    ));
    let g = Gravity::Direction(Vector3::zeros());
    assert!(m.quality_seeded(&Point3::origin(), &Vector3::z(), g, 0).is_err());
    assert!(RigidBody::new(cuboid([0.0; 3], [1.0; 3]), -1.0, Point3::origin()).is_err());
}

// ---------------------------------------------------------------- grasp sets

fn set_params(count: usize, seed: u64) -> GraspSetParams {
    GraspSetParams { count, seed, ..GraspSetParams::default() }
}

#[test]
fn grasp_sets_on_a_cube_sample_the_faces_and_are_deterministic() {
    let m = cube_model();
    let set = GraspSet::compute(&m, &set_params(300, 5)).unwrap();
    assert_eq!(set.grasps.len(), 300);
    for g in &set.grasps {
        // On the surface, approach = inward face normal (one axis, pointing to the centre).
        assert!((g.contact.coords.amax() - 0.05).abs() < 1e-12);
        assert!((g.approach.norm() - 1.0).abs() < 1e-12 && (g.approach.amax() - 1.0).abs() < 1e-12);
        assert!(g.approach.dot(&g.contact.coords) < 0.0);
        assert!((0.0..=1.0).contains(&g.quality));
        // The two coordinates within the face: near its centre the cup seals
        // and holds; within 2 mm of an edge its ring hangs over.
        let in_face: Vec<f64> = g.contact.coords.iter().filter(|c| c.abs() < 0.05 - 1e-9).map(|c| c.abs()).collect();
        if in_face.len() == 2 && in_face.iter().all(|&c| c < 0.025) {
            assert!(g.quality >= 0.95, "{g:?}");
        }
        if in_face.iter().any(|&c| c > 0.048) {
            assert!(g.quality <= 0.2, "{g:?}");
        }
    }
    assert_eq!(set, GraspSet::compute(&m, &set_params(300, 5)).unwrap());
    let other = GraspSet::compute(&m, &set_params(300, 6)).unwrap();
    assert_ne!(set.key, other.key);
    assert_ne!(set.grasps, other.grasps);
    let hist = set.quality_histogram(10);
    assert_eq!(hist.iter().sum::<usize>(), 300);
    // Most of a 10 cm face lies more than a cup radius from its edges.
    assert!(set.fraction_at_least(0.75) > 0.55 && set.fraction_at_least(0.75) < 0.85, "{hist:?}");
}

#[test]
fn jittered_approaches_tilt_away_from_the_normal() {
    let m = cube_model();
    let p = GraspSetParams { approach_jitter_rad: 0.2, ..set_params(200, 1) };
    let set = GraspSet::compute(&m, &p).unwrap();
    let tilted = set.grasps.iter().filter(|g| (g.approach.amax() - 1.0).abs() > 1e-6).count();
    assert!(tilted > 190);
    assert!(set.grasps.iter().all(|g| (g.approach.norm() - 1.0).abs() < 1e-12));
    assert!(GraspSet::compute(&m, &GraspSetParams { approach_jitter_rad: f64::NAN, ..p }).is_err());
    assert!(GraspSet::compute(&m, &set_params(0, 1)).is_err());
}

#[test]
fn grasp_set_cache_round_trips_and_recomputes_corrupt_files() {
    let dir = tempfile::tempdir().unwrap();
    let m = cube_model();
    let p = set_params(120, 9);
    let (first, how) = GraspSet::load_or_compute(&m, &p, dir.path()).unwrap();
    assert_eq!(how, CacheOutcome::Computed);
    let (again, how) = GraspSet::load_or_compute(&m, &p, dir.path()).unwrap();
    assert_eq!(how, CacheOutcome::Loaded);
    assert_eq!(first, again);
    let path = GraspSet::cache_path(dir.path(), &GraspSet::cache_key(&m, &p).unwrap());
    assert_eq!(std::fs::metadata(&path).unwrap().len(), 52 + 120 * 56 + 32);
    // A flipped bit in a quality: the checksum catches it.
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[52 + 6 * 8] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    let (fixed, how) = GraspSet::load_or_compute(&m, &p, dir.path()).unwrap();
    assert!(matches!(how, CacheOutcome::Recomputed(ref r) if r.contains("checksum")), "{how:?}");
    assert_eq!(fixed, first);
    // Truncated, and garbage: recomputed too; the rewritten file loads.
    std::fs::write(&path, &bytes[..100]).unwrap();
    assert!(matches!(GraspSet::load_or_compute(&m, &p, dir.path()).unwrap().1, CacheOutcome::Recomputed(_)));
    std::fs::write(&path, b"not a grasp file").unwrap();
    assert!(matches!(GraspSet::load_or_compute(&m, &p, dir.path()).unwrap().1, CacheOutcome::Recomputed(_)));
    assert_eq!(GraspSet::load_or_compute(&m, &p, dir.path()).unwrap().1, CacheOutcome::Loaded);
    // Any changed input is another key: cup, mass, mesh, count.
    let k = GraspSet::cache_key(&m, &p).unwrap();
    let heavier = model(cuboid([0.0; 3], [0.05; 3]), 0.3, Point3::origin());
    assert_ne!(k, GraspSet::cache_key(&heavier, &p).unwrap());
    let wider = SuctionModel::new(m.object().clone(), SuctionCup { radius_m: 0.01, ..SuctionCup::default() }).unwrap();
    assert_ne!(k, GraspSet::cache_key(&wider, &p).unwrap());
    assert_ne!(k, GraspSet::cache_key(&m, &set_params(121, 9)).unwrap());
}

// ---------------------------------------------------------------- quality map

fn synthetic_set(grasps: Vec<SuctionGrasp>) -> GraspSet {
    GraspSet { key: String::new(), cup: SuctionCup::default(), params: set_params(grasps.len(), 0), grasps }
}

fn upright() -> Vec<WeightedPose> {
    vec![WeightedPose { probability: 1.0, pose: Isometry3::identity() }]
}

/// `n` grasps of quality 1 with approaches uniform on the sphere (Fibonacci lattice).
fn perfect_grasps_every_way(n: usize) -> Vec<SuctionGrasp> {
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let phi = i as f64 * PI * (3.0 - 5f64.sqrt());
            let s = (1.0 - z * z).sqrt();
            SuctionGrasp {
                contact: Point3::origin(),
                approach: Vector3::new(s * phi.cos(), s * phi.sin(), z),
                quality: 1.0,
            }
        })
        .collect()
}

#[test]
fn a_single_top_down_grasp_fills_the_bottom_polar_ring() {
    let set = synthetic_set(vec![SuctionGrasp { contact: Point3::origin(), approach: -Vector3::z(), quality: 0.8 }]);
    let map = QualityMap::compute(&set, &upright()).unwrap();
    assert_eq!(map.values.len(), POLAR_BINS * AZIMUTH_BINS);
    // 4 pi / Omega(ring) * q with Omega(ring) = 2 pi (1 - cos 5 deg).
    let want = 2.0 * 0.8 / (1.0 - 5f64.to_radians().cos());
    assert!((map.peak_density - want).abs() < 1e-9 * want);
    // Normalised: the ring holds the largest value, 1.
    assert!((map.value(&-Vector3::z()).unwrap() - 1.0).abs() < 1e-12);
    assert!((map.value(&Vector3::new(0.05, 0.0, -1.0)).unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(map.value(&Vector3::z()).unwrap(), 0.0);
    assert_eq!(map.value(&Vector3::x()).unwrap(), 0.0);
    assert_eq!(map.max_value, map.value(&-Vector3::z()).unwrap());
    assert_eq!(map.normalized_value(&-Vector3::z()).unwrap(), 1.0);
    assert!(map.value(&Vector3::zeros()).is_err());
}

#[test]
fn perfect_grasps_facing_every_way_score_one_everywhere() {
    let map = QualityMap::compute(&synthetic_set(perfect_grasps_every_way(200_000)), &upright()).unwrap();
    assert!((map.peak_density - 1.0).abs() < 0.05, "{}", map.peak_density);
    for v in &map.values {
        assert!((v - 1.0).abs() < 0.05 && *v <= 1.0, "{v}");
    }
}

#[test]
fn the_map_is_yaw_invariant_and_weights_poses_by_probability() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let grasps: Vec<SuctionGrasp> = (0..500)
        .map(|_| {
            let a = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            SuctionGrasp { contact: Point3::origin(), approach: a.normalize(), quality: rng.random() }
        })
        .collect();
    let set = synthetic_set(grasps);
    let tilt = UnitQuaternion::from_euler_angles(0.7, -0.2, 0.0);
    let pose = |r: UnitQuaternion<f64>, p| WeightedPose {
        probability: p,
        pose: Isometry3::from_parts(Translation3::new(0.1, 0.0, 0.0), r),
    };
    let base = QualityMap::compute(&set, &[pose(tilt, 1.0)]).unwrap();
    let yawed =
        QualityMap::compute(&set, &[pose(UnitQuaternion::from_euler_angles(0.0, 0.0, 1.1) * tilt, 1.0)]).unwrap();
    for (a, b) in base.values.iter().zip(&yawed.values) {
        assert!((a - b).abs() < 1e-9);
    }
    // Depends on the polar angle only.
    for i in 0..POLAR_BINS {
        let row = &base.values[i * AZIMUTH_BINS..(i + 1) * AZIMUTH_BINS];
        assert!(row.iter().all(|v| *v == row[0]));
    }
    let flat = QualityMap::compute(&set, &[pose(UnitQuaternion::identity(), 1.0)]).unwrap();
    let mixed = QualityMap::compute(&set, &[pose(tilt, 3.0), pose(UnitQuaternion::identity(), 1.0)]).unwrap();
    // Densities mix linearly; the stored values are each map's divided by its peak.
    let density = |m: &QualityMap, k: usize| m.values[k] * m.peak_density;
    for k in 0..mixed.values.len() {
        let want = 0.75 * density(&base, k) + 0.25 * density(&flat, k);
        assert!((density(&mixed, k) - want).abs() < 1e-9 * want.max(1.0));
    }
    assert!(QualityMap::compute(&set, &[]).is_err());
    assert!(QualityMap::compute(&set, &[pose(tilt, -1.0)]).is_err());
    assert!(QualityMap::compute(&set, &[pose(tilt, 0.0)]).is_err());
}

#[test]
fn a_cube_map_peaks_at_its_faces_and_draws_red_to_green() {
    let m = cube_model();
    let set = GraspSet::compute(&m, &set_params(600, 2)).unwrap();
    let map = QualityMap::compute(&set, &upright()).unwrap();
    // Top face: approach straight down (polar 180); sides: the equator ring
    // (bins 85-90 and 90-95 share the side faces' exact 90 deg, which falls in 90-95).
    let top = map.value(&-Vector3::z()).unwrap();
    let side = map.value(&Vector3::new(1.0, 0.0, -1e-9)).unwrap();
    let peak = map.peak_density;
    assert!(top * peak > 50.0 && side * peak > 5.0 && top > side, "top {top}, side {side}, peak {peak}");
    // An expected quality relative to the best direction: in [0, 1], 1 at the peak.
    assert!(map.values.iter().all(|v| (0.0..=1.0).contains(v)));
    assert_eq!(map.values.iter().cloned().fold(0.0, f64::max), 1.0);
    assert_eq!(map.value(&Vector3::new(1.0, 0.0, -1.0)).unwrap(), 0.0);
    let json = serde_json::to_string(&map).unwrap();
    let back: QualityMap = serde_json::from_str(&json).unwrap();
    // serde_json's default float parser may be off by an ulp.
    assert!(back.values.iter().zip(&map.values).all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs()));
    assert_eq!((back.polar_bins, back.azimuth_bins, back.bin_deg), (36, 72, 5.0));
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    map.write_png(&png, 4).unwrap();
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.height(), 36 * 4);
    assert!(img.width() > 72 * 4);
    // Bottom row (polar 175-180, the top face): green (the bottom face's row
    // 0-5 is about as high); a 45 deg row: red.
    assert_eq!(*img.get_pixel(2 * 4 + 1, 35 * 4 + 1), quality_colour(top / map.max_value));
    assert!(top / map.max_value > 0.7);
    assert_eq!(*img.get_pixel(2 * 4 + 1, 27 * 4 + 1), quality_colour(0.0));
    assert!(quality_colour(0.0).0[0] > 200 && quality_colour(1.0).0[1] > 150);
    assert!(map.to_image(0).is_err());
}

#[test]
fn within_psi_a_face_is_worth_every_view_in_its_cone() {
    // All grasps straight down: the cone map credits every bin centre within
    // psi of -z with all the mass, the plain map only the bottom bin.
    let set = synthetic_set(vec![SuctionGrasp { contact: Point3::origin(), approach: -Vector3::z(), quality: 0.8 }]);
    let psi = 15f64;
    let map = QualityMap::compute_within(&set, &upright(), psi).unwrap();
    let want = 4.0 * PI / (2.0 * PI * (1.0 - psi.to_radians().cos())) * 0.8;
    let at = |polar_deg: f64| {
        let t = polar_deg.to_radians();
        map.value(&Vector3::new(t.sin(), 0.0, t.cos())).unwrap()
    };
    // Bin centres 177.5, 172.5 and 167.5 deg lie within 15 deg of -z; 162.5 does not.
    assert!((map.peak_density - want).abs() < 1e-9 * want, "{} vs {want}", map.peak_density);
    for polar in [177.5, 172.5, 167.5] {
        assert!((at(polar) - 1.0).abs() < 1e-9, "{polar}: {}", at(polar));
    }
    assert_eq!(at(162.5), 0.0);
    assert_eq!(at(90.0), 0.0);
    // A tilted face (approach at polar 150): its cone reaches the bins
    // centred within 15 deg, each crediting the part of the grasp's yaw ring
    // inside the cone — none at the far end of the cone, all at its centre.
    let t = 150f64.to_radians();
    let tilted = synthetic_set(vec![SuctionGrasp {
        contact: Point3::origin(),
        approach: Vector3::new(t.sin(), 0.0, t.cos()),
        quality: 1.0,
    }]);
    let m = QualityMap::compute_within(&tilted, &upright(), psi).unwrap();
    let v = |polar_deg: f64| {
        let t = polar_deg.to_radians();
        m.value(&Vector3::new(t.sin(), 0.0, t.cos())).unwrap()
    };
    assert_eq!(v(132.5), 0.0);
    assert_eq!(v(167.5), 0.0);
    assert!(v(152.5) > v(142.5) && v(142.5) > 0.0 && v(162.5) > 0.0, "{} {} {}", v(142.5), v(152.5), v(162.5));
    // psi = 0 is the plain map; psi out of range is refused.
    assert_eq!(
        QualityMap::compute_within(&set, &upright(), 0.0).unwrap(),
        QualityMap::compute(&set, &upright()).unwrap()
    );
    for bad in [-1.0, 91.0, f64::NAN] {
        let e = QualityMap::compute_within(&set, &upright(), bad).unwrap_err().to_string();
        assert!(e.contains("psi"), "{e}");
    }
}

#[test]
fn within_psi_perfect_grasps_facing_every_way_still_score_one() {
    let map = QualityMap::compute_within(&synthetic_set(perfect_grasps_every_way(100_000)), &upright(), 15.0).unwrap();
    for v in &map.values {
        assert!((v - 1.0).abs() < 0.02, "{v}");
    }
}

#[test]
fn within_psi_a_cube_is_graspable_from_views_off_its_face_normals() {
    let set = GraspSet::compute(&cube_model(), &set_params(600, 2)).unwrap();
    let plain = QualityMap::compute(&set, &upright()).unwrap();
    let cone = QualityMap::compute_within(&set, &upright(), 15.0).unwrap();
    // 10 deg off the top face's normal: nothing in the plain map, most of the top face's worth in the cone map.
    let off = Vector3::new(10f64.to_radians().sin(), 0.0, -10f64.to_radians().cos());
    assert_eq!(plain.value(&off).unwrap(), 0.0);
    assert!(cone.value(&off).unwrap() > 0.3 * cone.value(&-Vector3::z()).unwrap());
    // Halfway between the top and the sides (45 deg) is out of every face's cone.
    assert_eq!(cone.value(&Vector3::new(1.0, 0.0, -1.0)).unwrap(), 0.0);
}

// ---------------------------------------------------------------- seal on curved surfaces

#[test]
fn a_ping_pong_ball_gets_good_grasps_for_most_of_its_set() {
    // 40 mm, 2.7 g.
    let ball = model(sphere(0.02, 96, 48), 0.0027, Point3::origin());
    let params = GraspSetParams { count: 60, ..GraspSetParams::default() };
    let set = GraspSet::compute(&ball, &params).unwrap();
    let share = set.fraction_at_least(0.75);
    assert!(share >= 0.75, "share {share}, mean {}", set.mean_quality());
}

#[test]
fn flat_faces_beat_small_curves() {
    let mass = 0.05;
    let q_of = |m: &SuctionModel, c: [f64; 3], a: [f64; 3]| {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let samples = 400;
        let (c, a) = (Point3::from(c), Vector3::from(a));
        (0..samples).filter(|_| m.sample(&c, &a, Gravity::AlongApproach, &mut rng).unwrap().resisted).count() as f64
            / samples as f64
    };
    let slab = model(cuboid([0.0, 0.0, 0.0], [0.05, 0.05, 0.015]), mass, Point3::origin());
    let flat = q_of(&slab, [0.0, 0.0, 0.015], [0.0, 0.0, -1.0]);
    let ball = model(sphere(0.02, 96, 48), mass, Point3::origin());
    let curved = q_of(&ball, [0.0, 0.0, 0.02], [0.0, 0.0, -1.0]);
    let rod = model(cylinder(0.02, 0.12, 96), mass, Point3::origin());
    let side = q_of(&rod, [0.02, 0.0, 0.0], [-1.0, 0.0, 0.0]);
    let marble = model(sphere(0.012, 96, 48), mass, Point3::origin());
    let tight = q_of(&marble, [0.0, 0.0, 0.012], [0.0, 0.0, -1.0]);
    assert!(flat >= 0.98, "flat {flat}");
    assert!(flat > curved && flat > side, "flat {flat}, 20 mm ball {curved}, 20 mm rod {side}");
    assert!(curved >= 0.75 && tight < 0.5, "20 mm ball {curved}, 12 mm ball {tight}");
}

#[test]
fn the_cup_seats_on_its_lip() {
    // On a tilted plane the lip's mean depth is the contact's: the apex is
    // the cone height behind the contact, as in Dex-Net 3.0.
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2);
    let plane =
        cuboid([0.0, 0.0, -0.01], [0.1, 0.1, 0.01]).transformed(&Isometry3::from_parts(Default::default(), tilt));
    let m = model(plane, 0.05, Point3::new(0.0, 0.0, -0.01));
    let seal = m.seal(&Point3::new(0.0, 0.0, 0.001), &-Vector3::z()).unwrap().unwrap();
    let h = SuctionCup::default().cone_height_m;
    assert!((seal.apex - (seal.contact + Vector3::z() * h)).norm() < 1e-9, "{seal:?}");
    // On a ball the lip sits below the pole; the apex follows it.
    let ball = model(sphere(0.02, 192, 96), 0.01, Point3::origin());
    let seal = ball.seal(&Point3::new(0.0, 0.0, 0.02), &-Vector3::z()).unwrap().unwrap();
    let lip = seal.ring.iter().map(|v| v.z).sum::<f64>() / seal.ring.len() as f64;
    let sag = 0.02 - (0.02f64.powi(2) - 0.0075f64.powi(2)).sqrt();
    assert!((seal.contact.z - lip - sag).abs() < 1e-4, "lip at {lip}");
    assert!((seal.apex.z - (lip + h)).abs() < 1e-9);
    assert!(seal.max_strain < 0.01, "{}", seal.max_strain);
}

// ---------------------------------------------------------------- cache integrity

/// What identifies a built-in object's default grasp set (the one every
/// experiment caches): its mean quality, an order-weighted mean quality, the
/// mean contact and approach, and its first grasps.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct GraspSetFingerprint {
    object: String,
    count: usize,
    mean_quality: f64,
    order_weighted_quality: f64,
    mean_contact: [f64; 3],
    mean_approach: [f64; 3],
    /// contact xyz, approach xyz, quality
    first: Vec<[f64; 7]>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct GraspFingerprints {
    model_version: u32,
    sets: Vec<GraspSetFingerprint>,
}

fn fingerprint(object: &str, set: &GraspSet) -> GraspSetFingerprint {
    let n = set.grasps.len() as f64;
    let mean = |f: &dyn Fn(&SuctionGrasp) -> Vector3<f64>| {
        let m = set.grasps.iter().fold(Vector3::zeros(), |a, g| a + f(g)) / n;
        [m.x, m.y, m.z]
    };
    GraspSetFingerprint {
        object: object.into(),
        count: set.grasps.len(),
        mean_quality: set.mean_quality(),
        order_weighted_quality: set.grasps.iter().enumerate().map(|(i, g)| (i + 1) as f64 * g.quality).sum::<f64>()
            / (n * (n + 1.0) / 2.0),
        mean_contact: mean(&|g| g.contact.coords),
        mean_approach: mean(&|g| g.approach),
        first: set
            .grasps
            .iter()
            .take(6)
            .map(|g| {
                let (c, a) = (g.contact, g.approach);
                [c.x, c.y, c.z, a.x, a.y, a.z, g.quality]
            })
            .collect(),
    }
}

/// The default grasp sets of the built-in objects, computed afresh, match
/// the fingerprints stored with the code's `MODEL_VERSION`: a change to
/// sampling or quality that does not bump the version (and so would let
/// caches of the old code be read as the new one's) fails here.
#[test]
fn default_grasp_sets_match_the_stored_fingerprints_of_this_model_version() {
    use avplug::scene::{BuiltinObject, PlaceableObject};
    const TOLERANCE: f64 = 1e-9;
    let path = crate::support::repo("tests/data/grasp_fingerprints.json");
    let computed = GraspFingerprints {
        model_version: avplug::grasp::MODEL_VERSION,
        sets: BuiltinObject::ALL
            .iter()
            .map(|&b| {
                let object = PlaceableObject::builtin(b).unwrap();
                let model = SuctionModel::new(object.model.rigid_body().unwrap(), SuctionCup::default()).unwrap();
                fingerprint(b.name(), &GraspSet::compute(&model, &GraspSetParams::default()).unwrap())
            })
            .collect(),
    };
    let fresh = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("grasp_fingerprints.json");
    std::fs::write(&fresh, serde_json::to_string_pretty(&computed).unwrap() + "\n").unwrap();
    let advice = format!(
        "if sampling or quality changed on purpose, bump avplug::grasp::MODEL_VERSION and copy {} to {}",
        fresh.display(),
        path.display()
    );
    let stored: GraspFingerprints = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(stored.model_version, computed.model_version, "the fingerprints are of another model version: {advice}");
    assert_eq!(stored.sets.len(), computed.sets.len(), "{advice}");
    for (s, c) in stored.sets.iter().zip(&computed.sets) {
        let values = |f: &GraspSetFingerprint| -> Vec<f64> {
            let mut v = vec![f.mean_quality, f.order_weighted_quality];
            v.extend(f.mean_contact.iter().chain(&f.mean_approach));
            v.extend(f.first.iter().flatten());
            v
        };
        let (a, b) = (values(s), values(c));
        let close = a.len() == b.len() && a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= TOLERANCE);
        assert!(
            s.object == c.object && s.count == c.count && close,
            "the {} grasp set no longer matches its fingerprint:\nstored   {s:?}\ncomputed {c:?}\n{advice}",
            c.object
        );
    }
}

//! Known-answer tests of the occupancy maps: each case is written once over
//! [`MapBackend`] and run against the pure-Rust voxel map (`pure`) and, with
//! the `native` feature, OctoMap (`native`); `agreement` compares the two on
//! random and rendered scans.
//!
//! The scene: a sensor at the centre of a 2 cm cell looks along +x at a box
//! whose near face (x = 1.005 m) lies inside the cell layer [1.00, 1.02];
//! every coordinate is kept off cell boundaries so no answer depends on
//! rounding.

use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayBatches, RayOutcome, SensorModel, UnknownPolicy};
use avplug::Error;
use nalgebra::{Point3, Vector3};

use crate::support::invalid_what;

/// What the cases need of a map backend beyond [`OccupancyMap`].
trait MapBackend: OccupancyMap + Sized {
    /// Whether equal sibling cells are merged into one larger leaf (OctoMap
    /// prunes eight equal children into their parent; the voxel map keeps
    /// every known cell as a leaf of its own).
    const PRUNES: bool;

    /// An empty map with the default sensor model.
    fn new(resolution: f64) -> avplug::Result<Self>;

    /// This map with `model` as its sensor model.
    fn with_sensor_model(self, model: SensorModel) -> avplug::Result<Self>;

    /// The current sensor model.
    fn sensor_model(&self) -> SensorModel;

    /// Number of known cells, a pruned leaf counted by the cells it covers.
    fn known_cells(&self) -> usize;
}

// ---------------------------------------------------------------- the box scene

/// Map resolution of the box scene (m).
const RES: f64 = 0.02;
/// x of the box's near face (m).
const FACE_X: f64 = 1.005;

/// The sensor of the box scene, at a cell centre.
fn sensor() -> Point3<f64> {
    Point3::new(0.01, 0.01, 0.01)
}

/// The point at `x` on the sensor's +x axis.
fn on_axis(x: f64) -> Point3<f64> {
    Point3::new(x, sensor().y, sensor().z)
}

/// Points on the faces of the box `[min, max]` that face `origin`, on a grid
/// of `spacing` (edges included).
fn box_faces_seen_from(origin: &Point3<f64>, min: &Point3<f64>, max: &Point3<f64>, spacing: f64) -> Vec<Point3<f64>> {
    let mut points = Vec::new();
    for axis in 0..3 {
        for (plane, outward) in [(min[axis], -1.0), (max[axis], 1.0)] {
            if (origin[axis] - plane) * outward <= 0.0 {
                continue; // back face
            }
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let nu = ((max[u] - min[u]) / spacing).round() as usize;
            let nv = ((max[v] - min[v]) / spacing).round() as usize;
            for i in 0..=nu {
                for j in 0..=nv {
                    let mut p = Point3::origin();
                    p[axis] = plane;
                    p[u] = min[u] + (max[u] - min[u]) * i as f64 / nu as f64;
                    p[v] = min[v] + (max[v] - min[v]) * j as f64 / nv as f64;
                    points.push(p);
                }
            }
        }
    }
    points
}

/// The faces of the box `[FACE_X, 1.205] x [-0.195, 0.215]^2` that the
/// sensor sees (only the near face), on a 5 mm grid.
fn box_cloud() -> Vec<Point3<f64>> {
    let (min, max) = (Point3::new(FACE_X, -0.195, -0.195), Point3::new(1.205, 0.215, 0.215));
    box_faces_seen_from(&sensor(), &min, &max, 0.005)
}

/// A fresh map with the box cloud inserted from the sensor with `options`.
fn box_map<M: MapBackend>(options: &InsertOptions) -> M {
    let mut map = M::new(RES).unwrap();
    map.insert_point_cloud(&box_cloud(), sensor(), options).unwrap();
    map
}

/// A box around everything the box scene knows.
fn everything() -> Aabb {
    Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap()
}

/// Four off-centre points in each cell of the face layer: 21 x 21 cells
/// (x = 1.013, y and z 4 mm either side of the cell centres).
fn face_quads() -> Vec<Point3<f64>> {
    face_cell_centres()
        .iter()
        .flat_map(|c| {
            [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                .map(|(a, b)| c + Vector3::new(0.003, a * 0.004, b * 0.004))
        })
        .collect()
}

/// The centre of each cell of the face layer: 21 x 21 cells.
fn face_cell_centres() -> Vec<Point3<f64>> {
    (0..21)
        .flat_map(|j| (0..21).map(move |k| Point3::new(1.01, -0.19 + RES * j as f64, -0.19 + RES * k as f64)))
        .collect()
}

#[test]
fn only_the_near_face_is_seen() {
    // From the sensor only the -x face is visible: 83 x 83 grid points.
    assert_eq!(box_cloud().len(), 83 * 83);
    assert!(box_cloud().iter().all(|p| p.x == FACE_X));
}

// ---------------------------------------------------------------- the cases

fn ray_into_box_hits_its_face_cell<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        match map.cast_ray(sensor(), Vector3::x(), 3.0, policy).unwrap() {
            RayOutcome::Occupied { point, distance } => {
                // The face cell's centre, 1 m from the sensor (the face itself is 0.995 m away).
                assert!((distance - 1.0).abs() < 1e-6, "{policy:?}: hit at {distance}");
                assert!((point.x - 1.01).abs() < 1e-6, "{policy:?}: hit cell centre {point:?}");
            }
            other => panic!("{policy:?}: expected a hit, got {other:?}"),
        }
    }
    // An oblique ray towards a face corner region hits the face too.
    let target = Point3::new(FACE_X, 0.15, -0.12);
    let dir = target - sensor();
    match map.cast_ray(sensor(), dir, 3.0, UnknownPolicy::Block).unwrap() {
        RayOutcome::Occupied { point, distance } => {
            assert!((distance - dir.norm()).abs() <= RES * 3f64.sqrt(), "hit at {distance}, face at {}", dir.norm());
            assert!((point.x - 1.01).abs() < 1e-6, "{point:?}");
        }
        other => panic!("expected a hit, got {other:?}"),
    }
}

fn free_before_the_box_unknown_behind_it<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    for i in 0..=45 {
        let x = 0.03 + 0.02 * i as f64; // cell centres 0.03 ..= 0.93
        assert_eq!(map.classify(on_axis(x)).unwrap(), Occupancy::Free, "x = {x}");
    }
    // Off-axis, on the ray towards another face point.
    let p = sensor() + (Point3::new(FACE_X, -0.17, 0.2) - sensor()) * 0.6;
    assert_eq!(map.classify(p).unwrap(), Occupancy::Free);
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
    for x in [1.03, 1.1, 1.3, 1.5, 2.0] {
        assert_eq!(map.classify(on_axis(x)).unwrap(), Occupancy::Unknown, "x = {x}");
    }
    // Beside the sensor, where no ray went.
    assert_eq!(map.classify(Point3::new(0.01, 0.3, 0.01)).unwrap(), Occupancy::Unknown);
    // classify_many agrees with classify.
    let probes: Vec<_> = (0..200).map(|i| on_axis(-0.5 + 0.0137 * i as f64)).collect();
    let many = map.classify_many(&probes).unwrap();
    for (p, label) in probes.iter().zip(&many) {
        assert_eq!(map.classify(*p).unwrap(), *label, "{p:?}");
    }
}

fn face_layer_leaves_are_the_seen_cells<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    let slab = Aabb::new(Point3::new(1.0, -0.5, -0.5), Point3::new(1.02, 0.5, 0.5)).unwrap();
    let leaves = map.leaves_in_box(&slab).unwrap();
    // The face spans cells [-0.20, 0.22] in y and z: 21 x 21 occupied cells.
    assert_eq!(leaves.len(), 21 * 21);
    assert!(leaves.iter().all(|l| l.occupancy == Occupancy::Occupied && l.size == RES));
    assert!(leaves.iter().all(|l| (l.center.x - 1.01).abs() < 1e-6));
    // The sensor cell (free) and the 50 cells on to the face layer: each lies
    // in exactly one known leaf (cell centres are half a cell inside or
    // outside any leaf's faces).
    let known = map.leaves_in_box(&everything()).unwrap();
    for k in 0..=50 {
        let c = on_axis(0.01 + RES * k as f64);
        let covering = known.iter().filter(|l| (0..3).all(|i| (c[i] - l.center[i]).abs() < l.size / 2.0)).count();
        assert_eq!(covering, 1, "cell at x = {}", c.x);
    }
    // The leaves whose centres lie on the axis: one per cell, unless free
    // cells were merged into larger leaves centred off the axis.
    let axis = Aabb::new(Point3::new(-0.5, 0.005, 0.005), Point3::new(2.0, 0.015, 0.015)).unwrap();
    let on_the_axis = map.leaves_in_box(&axis).unwrap();
    if M::PRUNES {
        assert!(on_the_axis.len() < 51, "{} leaves: nothing pruned along the axis", on_the_axis.len());
    } else {
        assert_eq!(on_the_axis.len(), 51);
        assert!(on_the_axis.iter().all(|l| l.size == RES));
    }
}

fn unknown_policy_block_stops_at_unknown_pass_through_reaches_the_box<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    // From behind the box, back towards the sensor: the ray starts in unknown space.
    let behind = on_axis(1.5);
    match map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::Block).unwrap() {
        RayOutcome::Unknown { distance, .. } => assert!(distance <= RES, "{distance}"),
        other => panic!("expected unknown, got {other:?}"),
    }
    match map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::PassThrough).unwrap() {
        RayOutcome::Occupied { point, distance } => {
            assert!((distance - (1.5 - 1.01)).abs() < 1e-6, "{distance}");
            assert!((point.x - 1.01).abs() < 1e-6);
        }
        other => panic!("expected a hit, got {other:?}"),
    }
    // Sideways from the sensor: the neighbouring cell was never crossed, so
    // it blocks as unknown one cell away, and passing through unknown space
    // the ray is clear.
    match map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::Block).unwrap() {
        RayOutcome::Unknown { point, distance } => {
            assert!((distance - RES).abs() < 1e-6, "{distance}");
            assert!((point - Point3::new(0.01, 0.03, 0.01)).norm() < 1e-6, "{point:?}");
        }
        other => panic!("expected unknown, got {other:?}"),
    }
    assert_eq!(map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
}

fn clear_when_nothing_is_in_range<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    // Every cell up to 0.5 m along the axis is free: neither policy is blocked.
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        assert_eq!(map.cast_ray(sensor(), Vector3::x() * 7.0, 0.5, policy).unwrap(), RayOutcome::Clear, "{policy:?}");
    }
    // The face is 0.995 m away: a range just short of its cell centre is clear.
    assert!(map.cast_ray(sensor(), Vector3::x(), 0.99, UnknownPolicy::Block).unwrap().is_clear());
    assert!(!map.cast_ray(sensor(), Vector3::x(), 1.01, UnknownPolicy::Block).unwrap().is_clear());
    // An empty map: unknown everywhere, so only PassThrough is clear.
    let empty = M::new(RES).unwrap();
    assert_eq!(empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
    assert!(matches!(
        empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::Block).unwrap(),
        RayOutcome::Unknown { .. }
    ));
}

fn ray_starting_in_an_occupied_cell_hits_at_once<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    let inside_face_cell = on_axis(1.015);
    match map.cast_ray(inside_face_cell, Vector3::x(), 1.0, UnknownPolicy::PassThrough).unwrap() {
        RayOutcome::Occupied { distance, .. } => assert!(distance <= RES, "{distance}"),
        other => panic!("expected an immediate hit, got {other:?}"),
    }
}

fn batched_rays_match_single_casts<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    let rays: Vec<_> = (0..500)
        .map(|i| {
            let a = i as f64 * 0.0123;
            (sensor(), Vector3::new(1.0, 0.3 * a.sin(), 0.3 * (1.7 * a).cos()))
        })
        .collect();
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        let batch = map.cast_rays(&rays, 2.0, policy).unwrap();
        assert_eq!(batch.len(), rays.len());
        let mut hits = 0;
        for ((o, d), got) in rays.iter().zip(&batch) {
            assert_eq!(*got, map.cast_ray(*o, *d, 2.0, policy).unwrap());
            hits += matches!(got, RayOutcome::Occupied { .. }) as usize;
        }
        // Directions with |y|, |z| <= ~0.19 per metre of x meet the face; others do not.
        let expected = rays
            .iter()
            .filter(|(_, d)| {
                let s = (FACE_X - sensor().x) / d.x;
                let (y, z) = (sensor().y + s * d.y, sensor().z + s * d.z);
                (-0.19..=0.21).contains(&y) && (-0.19..=0.21).contains(&z)
            })
            .count();
        assert!(hits >= expected && hits > 50, "{policy:?}: {hits} hits, {expected} certain");
    }
}

fn per_ray_ranges_stop_each_ray_at_its_own_range<M: MapBackend>() {
    let map: M = box_map(&InsertOptions::default());
    // The same ray towards the face, short of it and past it.
    let rays = [(sensor(), Vector3::x(), 0.9), (sensor(), Vector3::x(), 1.2), (sensor(), Vector3::y(), 0.5)];
    let got = map.cast_rays_with_ranges(&rays, UnknownPolicy::PassThrough).unwrap();
    assert_eq!(got[0], RayOutcome::Clear);
    assert!(matches!(got[1], RayOutcome::Occupied { distance, .. } if (distance - 1.0).abs() < 1e-6));
    assert_eq!(got[2], RayOutcome::Clear);
    let bad = [(sensor(), Vector3::x(), 1.0), (sensor(), Vector3::x(), f64::NAN)];
    let what = invalid_what(map.cast_rays_with_ranges(&bad, UnknownPolicy::Block));
    assert_eq!(what, "max range of ray 1");
}

fn bounding_box_limited_insert_leaves_outside_cells_unknown<M: MapBackend>() {
    // The box cloud with a lone point beside the box, and a workspace that
    // excludes that point (in y).
    let workspace = Aabb::new(Point3::new(0.5, -0.3, -0.3), Point3::new(1.3, 0.3, 0.3)).unwrap();
    let lone = Point3::new(FACE_X, 0.605, 0.01);
    let mut cloud = box_cloud();
    cloud.push(lone);
    let mut unbounded = M::new(RES).unwrap();
    unbounded.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    let mut bounded = M::new(RES).unwrap();
    bounded
        .insert_point_cloud(&cloud, sensor(), &InsertOptions { bounds: Some(workspace), ..Default::default() })
        .unwrap();

    assert_eq!(unbounded.classify(on_axis(0.21)).unwrap(), Occupancy::Free);
    assert_eq!(unbounded.classify(lone).unwrap(), Occupancy::Occupied);
    // Cells before the workspace and the lone point stay unknown; those
    // inside are carved and hit as usual.
    assert_eq!(bounded.classify(on_axis(0.21)).unwrap(), Occupancy::Unknown);
    assert_eq!(bounded.classify(lone).unwrap(), Occupancy::Unknown);
    for x in [0.51, 0.71, 0.93] {
        assert_eq!(bounded.classify(on_axis(x)).unwrap(), Occupancy::Free, "x = {x}");
    }
    assert_eq!(bounded.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
    // No known cell lies outside the workspace rounded out to cells; the
    // unbounded insert knows cells outside it.
    let inside = |c: &Point3<f64>| (0..3).all(|i| c[i] >= workspace.min[i] - RES && c[i] <= workspace.max[i] + RES);
    let leaves = bounded.leaves_in_box(&everything()).unwrap();
    assert!(!leaves.is_empty());
    assert!(leaves.iter().all(|l| inside(&l.center)));
    assert!(unbounded.leaves_in_box(&everything()).unwrap().iter().any(|l| !inside(&l.center)));

    // The limit applies to that insert only.
    let mut later = bounded;
    later.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(later.classify(on_axis(0.21)).unwrap(), Occupancy::Free);
}

fn max_range_truncates_rays_to_free_space<M: MapBackend>() {
    let map: M = box_map(&InsertOptions { max_range: Some(0.5), ..Default::default() });
    assert_eq!(map.classify(on_axis(0.31)).unwrap(), Occupancy::Free);
    assert_eq!(map.classify(on_axis(0.71)).unwrap(), Occupancy::Unknown);
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Unknown);
}

fn discretize_keeps_the_occupied_set_of_a_one_point_per_voxel_cloud<M: MapBackend>() {
    let occupied = |cloud: &[Point3<f64>], discretize: bool| {
        let mut map = M::new(RES).unwrap();
        map.insert_point_cloud(cloud, sensor(), &InsertOptions { discretize, ..Default::default() }).unwrap();
        let all = Aabb::new(Point3::new(-1.0, -1.0, -1.0), Point3::new(2.0, 1.0, 1.0)).unwrap();
        let mut cells: Vec<_> = map
            .leaves_in_box(&all)
            .unwrap()
            .into_iter()
            .filter(|l| l.occupancy == Occupancy::Occupied)
            .map(|l| [l.center.x, l.center.y, l.center.z].map(|v| (v / RES).floor() as i64))
            .collect();
        cells.sort();
        cells
    };
    // One point at each cell centre of the face layer.
    let plain = occupied(&face_cell_centres(), false);
    assert_eq!(plain.len(), 21 * 21);
    assert_eq!(occupied(&face_cell_centres(), true), plain);
    // Four points per cell, off-centre, merge to the same cells when discretized.
    assert_eq!(occupied(&face_quads(), true), plain);
}

fn sensor_model_defaults_and_validation<M: MapBackend>() {
    let d = SensorModel::default();
    assert_eq!(
        (d.prob_hit, d.prob_miss, d.occupancy_threshold, d.clamping_min, d.clamping_max),
        (0.7, 0.4, 0.5, 0.1192, 0.971)
    );
    assert_eq!(M::new(RES).unwrap().sensor_model(), d);
    let bad = [
        ("prob_hit", SensorModel { prob_hit: 0.4, ..d }),
        ("prob_hit", SensorModel { prob_hit: 1.0, ..d }),
        ("prob_hit", SensorModel { prob_hit: f64::NAN, ..d }),
        ("prob_miss", SensorModel { prob_miss: 0.6, ..d }),
        ("prob_miss", SensorModel { prob_miss: 0.0, ..d }),
        ("occupancy_threshold", SensorModel { occupancy_threshold: 1.5, ..d }),
        ("clamping_min", SensorModel { clamping_min: 0.6, ..d }),
        ("clamping_max", SensorModel { clamping_max: 0.4, ..d }),
        ("clamping_max", SensorModel { clamping_max: f64::INFINITY, ..d }),
    ];
    for (name, model) in bad {
        match M::new(RES).unwrap().with_sensor_model(model) {
            Err(Error::InvalidInput { what, problem }) => {
                assert_eq!(what, "sensor model");
                assert!(problem.contains(name), "{name}: {problem}");
            }
            Err(other) => panic!("{name}: expected InvalidInput, got {other:?}"),
            Ok(_) => panic!("{name}: expected InvalidInput, got a map"),
        }
    }
}

fn sensor_model_changes_what_one_observation_means<M: MapBackend>() {
    // logit(0.6) = 0.405 < logit(0.65) = 0.619: one hit leaves the face free
    // (known but below threshold), a second makes it occupied.
    let model = SensorModel { prob_hit: 0.6, occupancy_threshold: 0.65, ..SensorModel::default() };
    let mut map = M::new(RES).unwrap().with_sensor_model(model).unwrap();
    assert_eq!(map.sensor_model(), model);
    map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Free);
    map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
}

fn wide_scans_give_the_answers_of_near_ones<M: MapBackend>() {
    // The box face plus one point 6.4 m away: the scan's key box is 400 x 400
    // x 300 cells at 1 cm (too large for the voxel map's dense bitset, so it
    // sorts keys).
    let res = 0.01;
    let mut near = M::new(res).unwrap();
    let mut wide = M::new(res).unwrap();
    let far = Point3::new(4.0, -4.0, -3.0);
    let mut cloud = box_cloud();
    near.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    cloud.push(far);
    wide.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(wide.classify(far).unwrap(), Occupancy::Occupied);
    assert_eq!(wide.classify(Point3::new(2.005, -1.995, -1.495)).unwrap(), Occupancy::Free);
    // Above the sensor cell (the far ray only descends) both maps are the same, cell by cell.
    let probes: Vec<_> = (0..120)
        .flat_map(|i| (0..50).flat_map(move |j| (0..50).map(move |k| (i, j, k))))
        .map(|(i, j, k)| {
            Point3::new(-0.1 + 0.01 * i as f64 + 0.005, 0.005 + 0.01 * j as f64 - 0.2, 0.025 + 0.01 * k as f64)
        })
        .collect();
    assert_eq!(near.classify_many(&probes).unwrap(), wide.classify_many(&probes).unwrap());
    assert!(wide.known_cells() > near.known_cells() + 600);
}

fn bad_inputs_are_errors_naming_the_input<M: MapBackend>() {
    for r in [0.0, -0.1, f64::NAN, f64::INFINITY, 1e-320] {
        assert_eq!(invalid_what(M::new(r).map(|_| ())), "resolution", "resolution {r}");
    }
    let mut map: M = box_map(&InsertOptions::default());
    let nan = Point3::new(f64::NAN, 0.0, 0.0);
    let inf = Point3::new(0.0, f64::INFINITY, 0.0);
    let far = Point3::new(0.0, 0.0, 1e4);
    let opts = InsertOptions::default();

    let what = invalid_what(map.insert_point_cloud(&[sensor(), nan], sensor(), &opts));
    assert!(what.contains("point cloud") && what.contains("point 1"), "{what}");
    let what = invalid_what(map.insert_point_cloud(&[inf], sensor(), &opts));
    assert!(what.contains("point 0"), "{what}");
    let what = invalid_what(map.insert_point_cloud(&[far], sensor(), &opts));
    assert!(what.contains("point 0"), "{what}");
    assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], nan, &opts)), "sensor origin");
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = InsertOptions { max_range: Some(r), ..Default::default() };
        assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], sensor(), &o)), "max range", "max range {r}");
    }
    let inverted = Aabb { min: Point3::new(1.0, 0.0, 0.0), max: Point3::new(0.0, 1.0, 1.0) };
    let o = InsertOptions { bounds: Some(inverted), ..Default::default() };
    assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], sensor(), &o)), "insert bounds");
    let o = InsertOptions { bounds: Some(Aabb { min: nan, max: sensor() }), ..Default::default() };
    assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], sensor(), &o)), "insert bounds");

    let b = UnknownPolicy::Block;
    assert_eq!(invalid_what(map.cast_ray(sensor(), Vector3::zeros(), 1.0, b)), "ray direction");
    assert_eq!(invalid_what(map.cast_ray(sensor(), Vector3::new(f64::NAN, 1.0, 0.0), 1.0, b)), "ray direction");
    assert_eq!(invalid_what(map.cast_ray(nan, Vector3::x(), 1.0, b)), "ray origin");
    assert_eq!(invalid_what(map.cast_ray(far, Vector3::x(), 1.0, b)), "ray origin");
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e4] {
        assert_eq!(invalid_what(map.cast_ray(sensor(), Vector3::x(), r, b)), "max range", "max range {r}");
    }
    // Tiny and huge (finite) directions are fine.
    assert!(map.cast_ray(sensor(), Vector3::new(1e-300, 0.0, 0.0), 3.0, b).is_ok());
    assert!(map.cast_ray(sensor(), Vector3::new(1e300, 1e300, 0.0), 3.0, b).is_ok());

    let rays = [(sensor(), Vector3::x()), (sensor(), Vector3::y()), (sensor(), Vector3::zeros())];
    let what = invalid_what(map.cast_rays(&rays, 1.0, b));
    assert!(what.contains("ray 2"), "{what}");
    assert_eq!(invalid_what(map.cast_rays(&rays[..1], -1.0, b)), "max range");

    assert_eq!(invalid_what(map.classify(nan)), "query point");
    let what = invalid_what(map.classify_many(&[sensor(), sensor(), inf]));
    assert!(what.contains("query point 2"), "{what}");
    assert_eq!(invalid_what(map.leaves_in_box(&inverted)), "query box");
    // The map is untouched by the rejected calls.
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
}

/// One `#[test]` per case above, for the map type `$map`.
macro_rules! known_answer_tests {
    ($map:ty) => {
        crate::support::tests_for_backend!(
            $map: ray_into_box_hits_its_face_cell,
            free_before_the_box_unknown_behind_it,
            face_layer_leaves_are_the_seen_cells,
            unknown_policy_block_stops_at_unknown_pass_through_reaches_the_box,
            clear_when_nothing_is_in_range,
            ray_starting_in_an_occupied_cell_hits_at_once,
            batched_rays_match_single_casts,
            per_ray_ranges_stop_each_ray_at_its_own_range,
            bounding_box_limited_insert_leaves_outside_cells_unknown,
            max_range_truncates_rays_to_free_space,
            discretize_keeps_the_occupied_set_of_a_one_point_per_voxel_cloud,
            sensor_model_defaults_and_validation,
            sensor_model_changes_what_one_observation_means,
            wide_scans_give_the_answers_of_near_ones,
            bad_inputs_are_errors_naming_the_input,
        );
    };
}

// ---------------------------------------------------------------- the backends

/// [`MapBackend`] for a map type whose inherent constructors have the
/// trait's names, with whether it prunes and how it counts its known cells.
macro_rules! map_backend {
    ($map:ident, prunes: $prunes:expr, known_cells: $known:expr) => {
        impl super::MapBackend for $map {
            const PRUNES: bool = $prunes;

            fn new(resolution: f64) -> avplug::Result<Self> {
                $map::new(resolution)
            }

            fn with_sensor_model(self, model: avplug::map::SensorModel) -> avplug::Result<Self> {
                $map::with_sensor_model(self, model)
            }

            fn sensor_model(&self) -> avplug::map::SensorModel {
                $map::sensor_model(self)
            }

            fn known_cells(&self) -> usize {
                let count: fn(&$map) -> usize = $known;
                count(self)
            }
        }
    };
}

mod pure {
    //! The pure-Rust voxel map: the cases, and its log-odds (which OctoMap's
    //! bridge does not expose).
    use avplug::map::{InsertOptions, OccupancyMap, VoxelMap};
    use nalgebra::Point3;

    use super::{box_cloud, face_quads, on_axis, sensor, RES};

    map_backend!(VoxelMap, prunes: false, known_cells: |map: &VoxelMap| map.len());

    known_answer_tests!(VoxelMap);

    #[test]
    fn one_scan_adds_the_log_odds_of_one_hit_or_one_miss() {
        let mut map = VoxelMap::new(RES).unwrap();
        map.insert_point_cloud(&face_quads(), sensor(), &InsertOptions { discretize: true, ..Default::default() })
            .unwrap();
        // After one scan every occupied cell holds exactly logit(0.7) in f32, every free one logit(0.4).
        assert_eq!(map.log_odds(Point3::new(1.01, 0.01, 0.01)).unwrap(), Some((0.7f64 / 0.3).ln() as f32));
        assert_eq!(map.log_odds(on_axis(0.51)).unwrap(), Some((0.4f64 / 0.6).ln() as f32));
    }

    #[test]
    fn many_scans_clamp_the_log_odds() {
        // Many scans clamp at logit(0.971) and logit(0.1192).
        let mut map = VoxelMap::new(RES).unwrap();
        for _ in 0..12 {
            map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
        }
        assert_eq!(map.log_odds(on_axis(1.01)).unwrap(), Some((0.971f64 / 0.029).ln() as f32));
        assert_eq!(map.log_odds(on_axis(0.51)).unwrap(), Some((0.1192f64 / 0.8808).ln() as f32));
    }
}

#[cfg(feature = "native")]
mod native {
    //! OctoMap: the cases, and what only its bridge has (tree statistics,
    //! reading `.bt` files).
    use avplug::backends::native::OcTree;
    use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, UnknownPolicy};
    use avplug::Error;
    use nalgebra::{Point3, Vector3};

    use super::{box_map, sensor, RES};

    // OctoMap prunes: a leaf of edge `size` holds `(size / res)^3` cells.
    map_backend!(OcTree, prunes: true, known_cells: |map: &OcTree| {
        let (res, reach) = (map.resolution(), map.coordinate_limit() - map.resolution());
        let all = Aabb::new(Point3::new(-reach, -reach, -reach), Point3::new(reach, reach, reach)).unwrap();
        let cells: f64 = map.leaves_in_box(&all).unwrap().iter().map(|l| (l.size / res).powi(3)).sum();
        cells.round() as usize
    });

    known_answer_tests!(OcTree);

    #[test]
    fn the_tree_spans_the_known_cells() {
        let map: OcTree = box_map(&InsertOptions::default());
        // The known cells span the sensor cell to the face layer.
        let bounds = map.metric_bounds().unwrap();
        for (got, want) in [(bounds.min, Point3::new(0.0, -0.2, -0.2)), (bounds.max, Point3::new(1.02, 0.22, 0.22))] {
            assert!((got - want).norm() < 1e-5, "{got:?} vs {want:?}");
        }
        assert!(map.memory_usage() > 0);
        assert!(map.num_leaf_nodes() >= 21 * 21);
    }

    /// The box map, written as `name` into a fresh temporary folder.
    fn box_map_written_to(name: &str) -> (OcTree, tempfile::TempDir, std::path::PathBuf) {
        let map: OcTree = box_map(&InsertOptions::default());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        map.write_bt(&path).unwrap();
        (map, dir, path)
    }

    #[test]
    fn bt_round_trip_keeps_labels_and_leaves() {
        let (map, dir, path) = box_map_written_to("box.bt");
        let back = OcTree::read_bt(&path).unwrap();
        assert_eq!(back.resolution(), RES);
        assert_eq!(back.num_leaf_nodes(), map.num_leaf_nodes());
        let mut grid = Vec::new();
        for i in 0..60 {
            for j in 0..25 {
                for k in 0..25 {
                    grid.push(Point3::new(-0.2 + 0.027 * i as f64, -0.3 + 0.025 * j as f64, -0.3 + 0.025 * k as f64));
                }
            }
        }
        let (a, b) = (map.classify_many(&grid).unwrap(), back.classify_many(&grid).unwrap());
        assert_eq!(a, b);
        for label in [Occupancy::Unknown, Occupancy::Free, Occupancy::Occupied] {
            assert!(a.contains(&label), "grid never sees {label:?}");
        }
        assert_eq!(
            back.cast_ray(sensor(), Vector3::x(), 3.0, UnknownPolicy::Block).unwrap(),
            map.cast_ray(sensor(), Vector3::x(), 3.0, UnknownPolicy::Block).unwrap()
        );
        // An empty tree round-trips too.
        let empty_path = dir.path().join("empty.bt");
        OcTree::new(0.05).unwrap().write_bt(&empty_path).unwrap();
        let empty = OcTree::read_bt(&empty_path).unwrap();
        assert_eq!((empty.num_leaf_nodes(), empty.resolution()), (0, 0.05));
        assert!(empty.metric_bounds().is_none());
    }

    #[test]
    fn damaged_bt_files_are_errors_naming_the_path() {
        let (map, dir, good) = box_map_written_to("good.bt");
        let bytes = std::fs::read(&good).unwrap();

        let truncated = dir.path().join("truncated.bt");
        std::fs::write(&truncated, &bytes[..bytes.len() - 100]).unwrap();
        let garbage = dir.path().join("garbage.bt");
        std::fs::write(&garbage, b"# Octomap OcTree binary file\nid OcTree\nsize 99\nres 0.02\ndata\n\xff\xff\xff\xff")
            .unwrap();
        let not_bt = dir.path().join("not.bt");
        std::fs::write(&not_bt, b"ply\nformat ascii 1.0\n").unwrap();
        let bad_res = dir.path().join("res.bt");
        std::fs::write(&bad_res, b"# Octomap OcTree binary file\nid OcTree\nsize 0\nres -1\ndata\n").unwrap();
        for path in [&truncated, &garbage, &not_bt, &bad_res] {
            match OcTree::read_bt(path) {
                Err(e @ Error::BadFile { .. }) => assert!(e.to_string().contains(path.to_str().unwrap()), "{e}"),
                other => panic!("{}: expected BadFile, got {other:?}", path.display()),
            }
        }
        let missing = dir.path().join("missing.bt");
        assert!(matches!(OcTree::read_bt(&missing), Err(Error::Io { .. })));
        let unwritable = dir.path().join("no/such/dir/out.bt");
        match map.write_bt(&unwritable) {
            Err(e @ Error::Io { .. }) => assert!(e.to_string().contains("out.bt"), "{e}"),
            other => panic!("expected Io, got {other:?}"),
        }
    }
}

#[cfg(feature = "native")]
mod agreement {
    //! The voxel map against OctoMap on random, wide and rendered scans, and
    //! on bad input.
    use avplug::backends::native::OcTree;
    use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayBatches, UnknownPolicy, VoxelMap};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::MapBackend;
    use crate::support::{invalid_what, synthetic_frame};

    /// A random cluttered scene seen from a random origin: points on a
    /// table plane and on random boxes, with noise.
    fn random_scan(rng: &mut ChaCha8Rng) -> (Point3<f64>, Vec<Point3<f64>>) {
        let origin = Point3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(0.3..0.7));
        let mut points = Vec::new();
        for _ in 0..4000 {
            points.push(Point3::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
                rng.random_range(-3e-8..3e-8),
            ));
        }
        for _ in 0..4 {
            let c = Point3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), 0.0);
            let h = rng.random_range(0.03..0.2);
            for _ in 0..800 {
                let (u, v) = (rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05));
                points.push(match rng.random_range(0..3) {
                    0 => Point3::new(c.x + u, c.y + v, h),
                    1 => Point3::new(c.x - 0.05, c.y + u, (v + 0.05) / 0.1 * h),
                    _ => Point3::new(c.x + u, c.y - 0.05, (v + 0.05) / 0.1 * h),
                });
            }
        }
        (origin, points)
    }

    /// Every cell centre of the box `[-0.45, 0.45]^2 x [-0.05, 0.75]` at `res`.
    fn cell_centres(res: f64) -> Vec<Point3<f64>> {
        let n = |lo: f64, hi: f64| ((lo / res).floor() as i64, (hi / res).floor() as i64);
        let ((x0, x1), (z0, z1)) = (n(-0.45, 0.45), n(-0.05, 0.75));
        let mut out = Vec::new();
        for i in x0..=x1 {
            for j in x0..=x1 {
                for k in z0..=z1 {
                    out.push(Point3::new((i as f64 + 0.5) * res, (j as f64 + 0.5) * res, (k as f64 + 0.5) * res));
                }
            }
        }
        out
    }

    #[test]
    fn voxel_map_labels_and_rays_equal_octomap_on_random_scans() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let workspace = Aabb::new(Point3::new(-0.25, -0.25, -0.02), Point3::new(0.25, 0.25, 0.3)).unwrap();
        let option_sets = [
            InsertOptions::default(),
            InsertOptions { discretize: true, ..Default::default() },
            InsertOptions { max_range: Some(0.6), ..Default::default() },
            InsertOptions { bounds: Some(workspace), ..Default::default() },
            InsertOptions { bounds: Some(workspace), max_range: Some(0.7), discretize: true },
        ];
        for (case, options) in option_sets.iter().enumerate() {
            let res = [0.01, 0.013, 0.02][case % 3];
            let mut native = OcTree::new(res).unwrap();
            let mut pure = VoxelMap::new(res).unwrap();
            for _ in 0..3 {
                let (origin, points) = random_scan(&mut rng);
                native.insert_point_cloud(&points, origin, options).unwrap();
                pure.insert_point_cloud(&points, origin, options).unwrap();
            }
            let probes = cell_centres(res);
            let (a, b) = (native.classify_many(&probes).unwrap(), pure.classify_many(&probes).unwrap());
            let differing: Vec<_> = probes.iter().zip(a.iter().zip(&b)).filter(|(_, (x, y))| x != y).collect();
            assert!(
                differing.is_empty(),
                "case {case}: {} of {} cells differ, e.g. {:?}",
                differing.len(),
                probes.len(),
                &differing[..differing.len().min(5)]
            );
            for label in [Occupancy::Free, Occupancy::Occupied, Occupancy::Unknown] {
                assert!(a.contains(&label), "case {case}: no {label:?} cell");
            }
            // The same number of known cells, pruned leaves counted by their cells.
            assert_eq!(native.known_cells(), pure.known_cells(), "case {case}: known cell count");
            // Rays: the same three-way answer, point and distance, bit for bit.
            let rays: Vec<_> = (0..3000)
                .map(|_| {
                    let o = Point3::new(
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                        rng.random_range(0.0..0.4),
                    );
                    let d = Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    (o, d, rng.random_range(0.05..0.8))
                })
                .collect();
            for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
                let (x, y) = (
                    native.cast_rays_with_ranges(&rays, policy).unwrap(),
                    pure.cast_rays_with_ranges(&rays, policy).unwrap(),
                );
                let differing = x.iter().zip(&y).filter(|(p, q)| p != q).count();
                assert_eq!(differing, 0, "case {case} {policy:?}: first {:?}", x.iter().zip(&y).find(|(p, q)| p != q));
            }
            // Axis-aligned rays and rays through cell corners, where ties decide.
            let corner_rays: Vec<_> = (0..500)
                .map(|i| {
                    let o = Point3::new((i % 7) as f64 * res, (i % 5) as f64 * res, 0.1 + (i % 3) as f64 * res);
                    let d = [
                        Vector3::x(),
                        Vector3::new(1.0, 1.0, 0.0),
                        Vector3::new(1.0, 1.0, 1.0),
                        -Vector3::z(),
                        Vector3::new(-1.0, 2.0, 0.0),
                    ][i % 5];
                    (o, d, 0.5)
                })
                .collect();
            for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
                assert_eq!(
                    native.cast_rays_with_ranges(&corner_rays, policy).unwrap(),
                    pure.cast_rays_with_ranges(&corner_rays, policy).unwrap(),
                    "case {case} {policy:?} corner rays"
                );
            }
        }
    }

    #[test]
    fn wide_scans_equal_octomap_too() {
        // Points up to 4 m away in every direction: the sorted-keys insert.
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let origin = Point3::new(0.003, -0.002, 0.4);
        let points: Vec<Point3<f64>> = (0..3000)
            .map(|_| {
                let d =
                    Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                origin + d.normalize() * rng.random_range(0.2..4.0)
            })
            .collect();
        let bounds = Aabb::new(Point3::new(-1.0, -1.0, -0.5), Point3::new(1.0, 1.0, 1.0)).unwrap();
        for options in [
            InsertOptions::default(),
            InsertOptions { bounds: Some(bounds), ..Default::default() },
            InsertOptions { max_range: Some(2.5), ..Default::default() },
        ] {
            let (mut native, mut pure) = (OcTree::new(0.01).unwrap(), VoxelMap::new(0.01).unwrap());
            native.insert_point_cloud(&points, origin, &options).unwrap();
            pure.insert_point_cloud(&points, origin, &options).unwrap();
            // Probes on the rays (where the cells are known) and around them.
            let probes: Vec<Point3<f64>> =
                points.iter().flat_map(|p| (0..40).map(move |i| origin + (p - origin) * (i as f64 / 39.0))).collect();
            assert_eq!(native.classify_many(&probes).unwrap(), pure.classify_many(&probes).unwrap(), "{options:?}");
            let rays: Vec<_> = points.iter().take(500).map(|p| (origin, p - origin)).collect();
            for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
                assert_eq!(
                    native.cast_rays(&rays, 4.5, policy).unwrap(),
                    pure.cast_rays(&rays, 4.5, policy).unwrap(),
                    "{options:?} {policy:?}"
                );
            }
        }
    }

    /// A rendered 640x480 frame at 1 cm: table points land within ±3e-8 m
    /// of z = 0, on both sides of a cell boundary, so this is where f32/f64
    /// rounding would show.
    #[test]
    fn voxel_map_equals_octomap_cell_for_cell_on_a_rendered_frame() {
        let (eye, points) = synthetic_frame();
        let workspace = Aabb::new(Point3::new(-0.25, -0.25, -0.02), Point3::new(0.25, 0.25, 0.28)).unwrap();
        let res = 0.01;
        // Every cell centre of [-0.3, 0.3]^2 x [-0.05, 0.45].
        let probes: Vec<Point3<f64>> = (-30..30)
            .flat_map(|i| {
                (-30..30).flat_map(move |j| {
                    (-5..45).map(move |k| {
                        Point3::new((i as f64 + 0.5) * res, (j as f64 + 0.5) * res, (k as f64 + 0.5) * res)
                    })
                })
            })
            .collect();
        for options in [
            InsertOptions { discretize: true, ..Default::default() },
            InsertOptions { bounds: Some(workspace), ..Default::default() },
        ] {
            let mut native = OcTree::new(res).unwrap();
            let mut pure = VoxelMap::new(res).unwrap();
            native.insert_point_cloud(&points, eye, &options).unwrap();
            pure.insert_point_cloud(&points, eye, &options).unwrap();
            let (a, b) = (native.classify_many(&probes).unwrap(), pure.classify_many(&probes).unwrap());
            let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
            assert_eq!(differing, 0, "{options:?}: {differing} of {} cells differ", probes.len());
            // The same known cells everywhere, not only in the probed box.
            assert_eq!(native.known_cells(), pure.known_cells(), "{options:?}");
        }
    }

    #[test]
    fn both_maps_name_the_same_bad_input() {
        let mut octree = OcTree::new(0.02).unwrap();
        let mut voxels = VoxelMap::new(0.02).unwrap();
        let o = Point3::new(0.01, 0.01, 0.01);
        let nan_point = Point3::new(f64::NAN, 0.0, 0.0);
        let inverted = Aabb { min: Point3::new(1.0, 0.0, 0.0), max: Point3::new(0.0, 1.0, 1.0) };
        let maps: [&mut dyn OccupancyMap; 2] = [&mut octree, &mut voxels];
        let answers: Vec<Vec<String>> = maps
            .into_iter()
            .map(|m| {
                vec![
                    invalid_what(m.insert_point_cloud(&[o, nan_point], o, &InsertOptions::default())),
                    invalid_what(m.insert_point_cloud(&[Point3::new(0.0, 0.0, 1e4)], o, &InsertOptions::default())),
                    invalid_what(m.insert_point_cloud(
                        &[o],
                        o,
                        &InsertOptions { max_range: Some(-1.0), ..Default::default() },
                    )),
                    invalid_what(m.insert_point_cloud(
                        &[o],
                        o,
                        &InsertOptions { bounds: Some(inverted), ..Default::default() },
                    )),
                    invalid_what(m.cast_ray(o, Vector3::zeros(), 1.0, UnknownPolicy::Block)),
                    invalid_what(m.cast_ray(o, Vector3::x(), 1e4, UnknownPolicy::Block)),
                    invalid_what(m.cast_rays(
                        &[(o, Vector3::x()), (nan_point, Vector3::x())],
                        1.0,
                        UnknownPolicy::Block,
                    )),
                    invalid_what(m.classify_many(&[o, nan_point])),
                    invalid_what(m.leaves_in_box(&inverted)),
                ]
            })
            .collect();
        assert_eq!(answers[0], answers[1]);
    }
}

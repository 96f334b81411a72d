//! Known-answer tests of the OctoMap backend (`avplug::backends::native::OcTree`).
//!
//! The scene: a sensor at the centre of a 2 cm cell looks along +x at a box
//! whose near face (x = 1.005 m) lies inside the cell layer [1.00, 1.02];
//! every coordinate is kept off cell boundaries so no answer depends on
//! rounding.

use avplug::backends::native::OcTree;
use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayBatches, RayOutcome, SensorModel, UnknownPolicy};
use avplug::Error;
use nalgebra::{Point3, Vector3};

use crate::support::{
    assert_empty_is_unknown, assert_sideways_unknown, box_cloud, invalid_what, on_axis, sensor, with_box_scene, FACE_X,
    RES,
};

fn box_map(options: &InsertOptions) -> OcTree {
    with_box_scene(OcTree::new(RES).unwrap(), options)
}

#[test]
fn only_the_near_face_is_seen() {
    // From the sensor only the -x face is visible: 83 x 83 grid points.
    assert_eq!(box_cloud().len(), 83 * 83);
    assert!(box_cloud().iter().all(|p| p.x == FACE_X));
}

#[test]
fn ray_into_box_hits_its_face_within_one_voxel() {
    let map = box_map(&InsertOptions::default());
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        match map.cast_ray(sensor(), Vector3::x(), 3.0, policy).unwrap() {
            RayOutcome::Occupied { point, distance } => {
                assert!((distance - (FACE_X - sensor().x)).abs() <= RES, "{policy:?}: hit at {distance}");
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

#[test]
fn free_before_the_box_unknown_behind_it() {
    let map = box_map(&InsertOptions::default());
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

#[test]
fn face_layer_leaves_are_the_seen_cells() {
    let map = box_map(&InsertOptions::default());
    let slab = Aabb::new(Point3::new(1.0, -0.5, -0.5), Point3::new(1.02, 0.5, 0.5)).unwrap();
    let leaves = map.leaves_in_box(&slab).unwrap();
    // The face spans cells [-0.20, 0.22] in y and z: 21 x 21 occupied cells.
    assert_eq!(leaves.len(), 21 * 21);
    assert!(leaves.iter().all(|l| l.occupancy == Occupancy::Occupied && (l.size - RES).abs() < 1e-9));
    assert!(leaves.iter().all(|l| (l.center.x - 1.01).abs() < 1e-6));
    // The known cells span the sensor cell to the face layer.
    let bounds = map.metric_bounds().unwrap();
    for (got, want) in [(bounds.min, Point3::new(0.0, -0.2, -0.2)), (bounds.max, Point3::new(1.02, 0.22, 0.22))] {
        assert!((got - want).norm() < 1e-5, "{got:?} vs {want:?}");
    }
    assert!(map.memory_usage() > 0);
    assert!(map.num_leaf_nodes() >= 21 * 21);
}

#[test]
fn unknown_policy_block_stops_at_unknown_pass_through_reaches_the_box() {
    let map = box_map(&InsertOptions::default());
    // From behind the box, back towards the sensor: the ray starts in unknown space.
    let behind = on_axis(1.5);
    match map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::Block).unwrap() {
        RayOutcome::Unknown { distance, .. } => assert!(distance <= RES, "{distance}"),
        other => panic!("expected unknown, got {other:?}"),
    }
    match map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::PassThrough).unwrap() {
        RayOutcome::Occupied { point, distance } => {
            assert!((distance - (1.5 - 1.01)).abs() <= RES, "{distance}");
            assert!((point.x - 1.01).abs() < 1e-6);
        }
        other => panic!("expected a hit, got {other:?}"),
    }
    // Sideways from the sensor: the neighbouring cell was never crossed.
    assert_sideways_unknown(&map);
}

#[test]
fn clear_when_nothing_is_in_range() {
    let map = box_map(&InsertOptions::default());
    // Every cell up to 0.5 m along the axis is free: neither policy is blocked.
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        assert_eq!(map.cast_ray(sensor(), Vector3::x() * 7.0, 0.5, policy).unwrap(), RayOutcome::Clear, "{policy:?}");
    }
    // The face is 0.995 m away: a range just short of its cell centre is clear.
    assert!(map.cast_ray(sensor(), Vector3::x(), 0.99, UnknownPolicy::Block).unwrap().is_clear());
    assert!(!map.cast_ray(sensor(), Vector3::x(), 1.01, UnknownPolicy::Block).unwrap().is_clear());
    // An empty map: unknown everywhere, so only PassThrough is clear.
    assert_empty_is_unknown(&OcTree::new(RES).unwrap());
}

#[test]
fn ray_starting_in_an_occupied_cell_hits_at_once() {
    let map = box_map(&InsertOptions::default());
    let inside_face_cell = on_axis(1.015);
    match map.cast_ray(inside_face_cell, Vector3::x(), 1.0, UnknownPolicy::PassThrough).unwrap() {
        RayOutcome::Occupied { distance, .. } => assert!(distance <= RES, "{distance}"),
        other => panic!("expected an immediate hit, got {other:?}"),
    }
}

#[test]
fn batched_rays_match_single_casts() {
    let map = box_map(&InsertOptions::default());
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

#[test]
fn per_ray_ranges_stop_each_ray_at_its_own_range() {
    let map = box_map(&InsertOptions::default());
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

/// The box map, written as `name` into a fresh temporary folder.
fn box_map_written_to(name: &str) -> (OcTree, tempfile::TempDir, std::path::PathBuf) {
    let map = box_map(&InsertOptions::default());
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

#[test]
fn bounding_box_limited_insert_leaves_outside_cells_unknown() {
    let (workspace, lone, cloud) = crate::support::box_cloud_with_outlier();
    let mut unbounded = OcTree::new(RES).unwrap();
    unbounded.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    let mut bounded = OcTree::new(RES).unwrap();
    bounded
        .insert_point_cloud(&cloud, sensor(), &InsertOptions { bounds: Some(workspace), ..Default::default() })
        .unwrap();

    assert_eq!(unbounded.classify(on_axis(0.21)).unwrap(), Occupancy::Free);
    assert_eq!(unbounded.classify(lone).unwrap(), Occupancy::Occupied);
    crate::support::assert_insert_kept_to(&bounded, &workspace, lone);
    // The unbounded insert knows cells outside the workspace.
    let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
    let inside = |c: &Point3<f64>| (0..3).all(|i| c[i] >= workspace.min[i] - RES && c[i] <= workspace.max[i] + RES);
    assert!(unbounded.leaves_in_box(&everything).unwrap().iter().any(|l| !inside(&l.center)));

    // The limit applies to that insert only.
    let mut later = bounded;
    later.insert_point_cloud(&cloud, sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(later.classify(on_axis(0.21)).unwrap(), Occupancy::Free);
}

#[test]
fn max_range_truncates_rays_to_free_space() {
    let map = box_map(&InsertOptions { max_range: Some(0.5), ..Default::default() });
    assert_eq!(map.classify(on_axis(0.31)).unwrap(), Occupancy::Free);
    assert_eq!(map.classify(on_axis(0.71)).unwrap(), Occupancy::Unknown);
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Unknown);
}

#[test]
fn discretize_keeps_the_occupied_set_of_a_one_point_per_voxel_cloud() {
    // One point at each cell centre of the face layer: 21 x 21 cells.
    let centres: Vec<_> = (0..21)
        .flat_map(|j| (0..21).map(move |k| Point3::new(1.01, -0.19 + RES * j as f64, -0.19 + RES * k as f64)))
        .collect();
    // Four points per cell, off-centre, merge to the same cells when discretized.
    let quads: Vec<_> = centres
        .iter()
        .flat_map(|c| {
            [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                .map(|(a, b)| c + Vector3::new(0.003, a * 0.004, b * 0.004))
        })
        .collect();
    let occupied = |cloud: &[Point3<f64>], discretize: bool| {
        let mut map = OcTree::new(RES).unwrap();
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
    let plain = occupied(&centres, false);
    assert_eq!(plain.len(), 21 * 21);
    assert_eq!(occupied(&centres, true), plain);
    assert_eq!(occupied(&quads, true), plain);
}

#[test]
fn sensor_model_defaults_and_validation() {
    let d = SensorModel::default();
    assert_eq!(
        (d.prob_hit, d.prob_miss, d.occupancy_threshold, d.clamping_min, d.clamping_max),
        (0.7, 0.4, 0.5, 0.1192, 0.971)
    );
    assert_eq!(OcTree::new(RES).unwrap().sensor_model(), d);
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
        match OcTree::new(RES).unwrap().with_sensor_model(model) {
            Err(Error::InvalidInput { what, problem }) => {
                assert_eq!(what, "sensor model");
                assert!(problem.contains(name), "{name}: {problem}");
            }
            other => panic!("{name}: expected InvalidInput, got {other:?}"),
        }
    }
}

#[test]
fn sensor_model_changes_what_one_observation_means() {
    // logit(0.6) = 0.405 < logit(0.65) = 0.619: one hit leaves the face free
    // (known but below threshold), a second makes it occupied.
    let model = SensorModel { prob_hit: 0.6, occupancy_threshold: 0.65, ..SensorModel::default() };
    let mut map = OcTree::new(RES).unwrap().with_sensor_model(model).unwrap();
    assert_eq!(map.sensor_model(), model);
    map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Free);
    map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
    assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
}

#[test]
fn bad_inputs_are_errors_naming_the_input() {
    for r in [0.0, -0.1, f64::NAN, f64::INFINITY, 1e-320] {
        assert_eq!(invalid_what(OcTree::new(r)), "resolution", "resolution {r}");
    }
    let mut map = box_map(&InsertOptions::default());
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

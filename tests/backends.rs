//! The pure-Rust backends: known-answer tests (the cases their native twins
//! are tested with) and, with the `native` feature, agreement with the
//! native libraries on random inputs.

mod map {
    use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayOutcome, SensorModel, UnknownPolicy, VoxelMap};
    use avplug::Error;
    use nalgebra::{Point3, Vector3};

    // The scene of tests/map.rs: a sensor at a 2 cm cell centre looks along
    // +x at a box whose near face (x = 1.005 m) lies inside cell layer [1.00, 1.02].
    pub const RES: f64 = 0.02;
    pub const FACE_X: f64 = 1.005;

    pub fn sensor() -> Point3<f64> {
        Point3::new(0.01, 0.01, 0.01)
    }

    /// The near face of the box [1.005, 1.205] x [-0.195, 0.215]^2 on a 5 mm grid.
    pub fn box_cloud() -> Vec<Point3<f64>> {
        let n = 82;
        let mut points = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                let y = -0.195 + 0.41 * i as f64 / n as f64;
                let z = -0.195 + 0.41 * j as f64 / n as f64;
                points.push(Point3::new(FACE_X, y, z));
            }
        }
        points
    }

    fn box_map(options: &InsertOptions) -> VoxelMap {
        let mut map = VoxelMap::new(RES).unwrap();
        map.insert_point_cloud(&box_cloud(), sensor(), options).unwrap();
        map
    }

    fn on_axis(x: f64) -> Point3<f64> {
        Point3::new(x, sensor().y, sensor().z)
    }

    fn invalid_what(result: Result<impl std::fmt::Debug, Error>) -> String {
        match result {
            Err(Error::InvalidInput { what, .. }) => what,
            other => panic!("expected InvalidInput, got {other:?}"),
        }
    }

    #[test]
    fn voxel_ray_into_box_hits_its_face_and_free_space_is_carved() {
        let map = box_map(&InsertOptions::default());
        for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
            match map.cast_ray(sensor(), Vector3::x(), 3.0, policy).unwrap() {
                RayOutcome::Occupied { point, distance } => {
                    assert!((distance - 1.0).abs() < 1e-6, "{policy:?}: hit at {distance}");
                    assert!((point.x - 1.01).abs() < 1e-6);
                }
                other => panic!("{policy:?}: expected a hit, got {other:?}"),
            }
        }
        for i in 0..=45 {
            let x = 0.03 + 0.02 * i as f64;
            assert_eq!(map.classify(on_axis(x)).unwrap(), Occupancy::Free, "x = {x}");
        }
        assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
        for x in [1.03, 1.1, 1.5, 2.0] {
            assert_eq!(map.classify(on_axis(x)).unwrap(), Occupancy::Unknown, "x = {x}");
        }
        assert_eq!(map.classify(Point3::new(0.01, 0.3, 0.01)).unwrap(), Occupancy::Unknown);
        // One leaf per known cell: the face layer holds 21 x 21 occupied cells.
        let slab = Aabb::new(Point3::new(1.0, -0.5, -0.5), Point3::new(1.02, 0.5, 0.5)).unwrap();
        let leaves = map.leaves_in_box(&slab).unwrap();
        assert_eq!(leaves.len(), 21 * 21);
        assert!(leaves.iter().all(|l| l.occupancy == Occupancy::Occupied && l.size == RES));
        // Sensor cell (free) + 50 cells along the axis: every leaf is one cell.
        let axis = Aabb::new(Point3::new(-0.5, 0.005, 0.005), Point3::new(2.0, 0.015, 0.015)).unwrap();
        assert_eq!(map.leaves_in_box(&axis).unwrap().len(), 51);
    }

    #[test]
    fn voxel_unknown_policy_and_start_cell_rules() {
        let map = box_map(&InsertOptions::default());
        let behind = on_axis(1.5);
        assert!(matches!(
            map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::Block).unwrap(),
            RayOutcome::Unknown { distance, .. } if distance <= RES
        ));
        assert!(matches!(
            map.cast_ray(behind, -Vector3::x(), 2.0, UnknownPolicy::PassThrough).unwrap(),
            RayOutcome::Occupied { distance, .. } if (distance - 0.49).abs() < 1e-6
        ));
        match map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::Block).unwrap() {
            RayOutcome::Unknown { point, distance } => {
                assert!((distance - RES).abs() < 1e-6, "{distance}");
                assert!((point - Point3::new(0.01, 0.03, 0.01)).norm() < 1e-6, "{point:?}");
            }
            other => panic!("expected unknown, got {other:?}"),
        }
        assert_eq!(map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
        assert!(map.cast_ray(sensor(), Vector3::x(), 0.99, UnknownPolicy::Block).unwrap().is_clear());
        assert!(!map.cast_ray(sensor(), Vector3::x(), 1.01, UnknownPolicy::Block).unwrap().is_clear());
        // A ray that starts in an occupied cell hits it at once.
        assert!(matches!(
            map.cast_ray(on_axis(1.015), Vector3::x(), 1.0, UnknownPolicy::PassThrough).unwrap(),
            RayOutcome::Occupied { distance, .. } if distance <= RES
        ));
        let empty = VoxelMap::new(RES).unwrap();
        assert_eq!(empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
        assert!(matches!(empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::Block).unwrap(), RayOutcome::Unknown { .. }));
        // Batched casts are the single casts.
        let rays: Vec<_> =
            (0..300).map(|i| (sensor(), Vector3::new(1.0, 0.3 * (i as f64 * 0.02).sin(), 0.2 * (i as f64 * 0.03).cos()))).collect();
        let batch = map.cast_rays(&rays, 2.0, UnknownPolicy::Block).unwrap();
        for ((o, d), got) in rays.iter().zip(&batch) {
            assert_eq!(*got, map.cast_ray(*o, *d, 2.0, UnknownPolicy::Block).unwrap());
        }
    }

    #[test]
    fn voxel_bounds_max_range_and_discretize() {
        let workspace = Aabb::new(Point3::new(0.5, -0.3, -0.3), Point3::new(1.3, 0.3, 0.3)).unwrap();
        let lone = Point3::new(FACE_X, 0.605, 0.01);
        let mut cloud = box_cloud();
        cloud.push(lone);
        let mut bounded = VoxelMap::new(RES).unwrap();
        bounded.insert_point_cloud(&cloud, sensor(), &InsertOptions { bounds: Some(workspace), ..Default::default() }).unwrap();
        assert_eq!(bounded.classify(on_axis(0.21)).unwrap(), Occupancy::Unknown);
        assert_eq!(bounded.classify(lone).unwrap(), Occupancy::Unknown);
        for x in [0.51, 0.71, 0.93] {
            assert_eq!(bounded.classify(on_axis(x)).unwrap(), Occupancy::Free, "x = {x}");
        }
        assert_eq!(bounded.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
        let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
        let inside = |c: &Point3<f64>| (0..3).all(|i| c[i] >= workspace.min[i] - RES && c[i] <= workspace.max[i] + RES);
        assert!(bounded.leaves_in_box(&everything).unwrap().iter().all(|l| inside(&l.center)));

        let ranged = box_map(&InsertOptions { max_range: Some(0.5), ..Default::default() });
        assert_eq!(ranged.classify(on_axis(0.31)).unwrap(), Occupancy::Free);
        assert_eq!(ranged.classify(on_axis(0.71)).unwrap(), Occupancy::Unknown);
        assert_eq!(ranged.classify(on_axis(1.01)).unwrap(), Occupancy::Unknown);

        // Four off-centre points per face cell merge to one ray per cell.
        let quads: Vec<_> = (0..21)
            .flat_map(|j| (0..21).map(move |k| Point3::new(1.013, -0.19 + RES * j as f64, -0.19 + RES * k as f64)))
            .flat_map(|c| [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)].map(|(a, b)| c + Vector3::new(0.0, a * 0.004, b * 0.004)))
            .collect();
        let mut map = VoxelMap::new(RES).unwrap();
        map.insert_point_cloud(&quads, sensor(), &InsertOptions { discretize: true, ..Default::default() }).unwrap();
        let occupied =
            map.leaves_in_box(&everything).unwrap().iter().filter(|l| l.occupancy == Occupancy::Occupied).count();
        assert_eq!(occupied, 21 * 21);
        // After one scan every occupied cell holds exactly logit(0.7) in f32.
        assert_eq!(map.log_odds(Point3::new(1.01, 0.01, 0.01)).unwrap(), Some((0.7f64 / 0.3).ln() as f32));
        assert_eq!(map.log_odds(on_axis(0.51)).unwrap(), Some((0.4f64 / 0.6).ln() as f32));
    }

    #[test]
    fn voxel_sensor_model_clamps_and_sets_the_threshold() {
        let model = SensorModel { prob_hit: 0.6, occupancy_threshold: 0.65, ..SensorModel::default() };
        let mut map = VoxelMap::new(RES).unwrap().with_sensor_model(model).unwrap();
        map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
        assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Free);
        map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
        assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
        // Many scans clamp at logit(0.971) and logit(0.1192).
        let mut map = VoxelMap::new(RES).unwrap();
        for _ in 0..12 {
            map.insert_point_cloud(&box_cloud(), sensor(), &InsertOptions::default()).unwrap();
        }
        assert_eq!(map.log_odds(on_axis(1.01)).unwrap(), Some((0.971f64 / 0.029).ln() as f32));
        assert_eq!(map.log_odds(on_axis(0.51)).unwrap(), Some((0.1192f64 / 0.8808).ln() as f32));
        assert!(VoxelMap::new(RES).unwrap().with_sensor_model(SensorModel { prob_hit: 0.4, ..model }).is_err());
    }

    #[test]
    fn voxel_bad_inputs_are_errors_naming_the_input() {
        for r in [0.0, -0.1, f64::NAN, f64::INFINITY, 1e-320] {
            assert_eq!(invalid_what(VoxelMap::new(r)), "resolution", "resolution {r}");
        }
        let mut map = box_map(&InsertOptions::default());
        let nan = Point3::new(f64::NAN, 0.0, 0.0);
        let far = Point3::new(0.0, 0.0, 1e4);
        let opts = InsertOptions::default();
        let what = invalid_what(map.insert_point_cloud(&[sensor(), nan], sensor(), &opts));
        assert!(what.contains("point 1"), "{what}");
        assert!(invalid_what(map.insert_point_cloud(&[far], sensor(), &opts)).contains("point 0"));
        assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], nan, &opts)), "sensor origin");
        let o = InsertOptions { max_range: Some(0.0), ..Default::default() };
        assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], sensor(), &o)), "max range");
        let inverted = Aabb { min: Point3::new(1.0, 0.0, 0.0), max: Point3::new(0.0, 1.0, 1.0) };
        let o = InsertOptions { bounds: Some(inverted), ..Default::default() };
        assert_eq!(invalid_what(map.insert_point_cloud(&[sensor()], sensor(), &o)), "insert bounds");
        let b = UnknownPolicy::Block;
        assert_eq!(invalid_what(map.cast_ray(sensor(), Vector3::zeros(), 1.0, b)), "ray direction");
        assert_eq!(invalid_what(map.cast_ray(nan, Vector3::x(), 1.0, b)), "ray origin");
        for r in [0.0, f64::NAN, 1e4] {
            assert_eq!(invalid_what(map.cast_ray(sensor(), Vector3::x(), r, b)), "max range", "max range {r}");
        }
        assert!(invalid_what(map.cast_rays(&[(sensor(), Vector3::x()), (sensor(), Vector3::zeros())], 1.0, b)).contains("ray 1"));
        assert!(invalid_what(map.classify_many(&[sensor(), nan])).contains("query point 1"));
        assert_eq!(invalid_what(map.leaves_in_box(&inverted)), "query box");
        assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
    }
}

#[cfg(feature = "native")]
mod map_agreement {
    use avplug::map::{Aabb, InsertOptions, OcTree, Occupancy, OccupancyMap, UnknownPolicy, VoxelMap};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random cluttered scene seen from a random origin: points on a
    /// table plane and on random boxes, with noise.
    fn random_scan(rng: &mut ChaCha8Rng) -> (Point3<f64>, Vec<Point3<f64>>) {
        let origin = Point3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(0.3..0.7));
        let mut points = Vec::new();
        for _ in 0..4000 {
            points.push(Point3::new(rng.random_range(-0.4..0.4), rng.random_range(-0.4..0.4), rng.random_range(-3e-8..3e-8)));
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
            assert!(differing.is_empty(), "case {case}: {} of {} cells differ, e.g. {:?}", differing.len(), probes.len(), &differing[..differing.len().min(5)]);
            for label in [Occupancy::Free, Occupancy::Occupied, Occupancy::Unknown] {
                assert!(a.contains(&label), "case {case}: no {label:?} cell");
            }
            // Every known cell of the native map is a known cell here.
            let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
            let native_cells: f64 = native.leaves_in_box(&everything).unwrap().iter().map(|l| (l.size / res).powi(3)).sum();
            assert_eq!(native_cells.round() as usize, pure.len(), "case {case}: known cell count");
            // Rays: the same three-way answer, point and distance, bit for bit.
            let rays: Vec<_> = (0..3000)
                .map(|_| {
                    let o = Point3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(0.0..0.4));
                    let d = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                    (o, d, rng.random_range(0.05..0.8))
                })
                .collect();
            for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
                let (x, y) = (native.cast_rays_with_ranges(&rays, policy).unwrap(), pure.cast_rays_with_ranges(&rays, policy).unwrap());
                let differing = x.iter().zip(&y).filter(|(p, q)| p != q).count();
                assert_eq!(differing, 0, "case {case} {policy:?}: first {:?}", x.iter().zip(&y).find(|(p, q)| p != q));
            }
            // Axis-aligned rays and rays through cell corners, where ties decide.
            let corner_rays: Vec<_> = (0..500)
                .map(|i| {
                    let o = Point3::new((i % 7) as f64 * res, (i % 5) as f64 * res, 0.1 + (i % 3) as f64 * res);
                    let d = [Vector3::x(), Vector3::new(1.0, 1.0, 0.0), Vector3::new(1.0, 1.0, 1.0), -Vector3::z(), Vector3::new(-1.0, 2.0, 0.0)][i % 5];
                    (o, d, 0.5)
                })
                .collect();
            for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
                assert_eq!(native.cast_rays_with_ranges(&corner_rays, policy).unwrap(), pure.cast_rays_with_ranges(&corner_rays, policy).unwrap(), "case {case} {policy:?} corner rays");
            }
        }
    }
}

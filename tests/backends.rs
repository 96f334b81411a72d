//! The pure-Rust backends: known-answer tests (the cases their native twins
//! are tested with) and, with the `native` feature, agreement with the
//! native libraries on random inputs.

mod map {
    use avplug::map::{
        Aabb, InsertOptions, Occupancy, OccupancyMap, RayBatches, RayOutcome, SensorModel, UnknownPolicy, VoxelMap,
    };
    use nalgebra::{Point3, Vector3};

    use crate::support::{
        assert_empty_is_unknown, assert_sideways_unknown, box_cloud, invalid_what, on_axis, sensor, with_box_scene, RES,
    };

    // The box scene of tests/map.rs (tests/support.rs).
    fn box_map(options: &InsertOptions) -> VoxelMap {
        with_box_scene(VoxelMap::new(RES).unwrap(), options)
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
        assert_sideways_unknown(&map);
        assert!(map.cast_ray(sensor(), Vector3::x(), 0.99, UnknownPolicy::Block).unwrap().is_clear());
        assert!(!map.cast_ray(sensor(), Vector3::x(), 1.01, UnknownPolicy::Block).unwrap().is_clear());
        // A ray that starts in an occupied cell hits it at once.
        assert!(matches!(
            map.cast_ray(on_axis(1.015), Vector3::x(), 1.0, UnknownPolicy::PassThrough).unwrap(),
            RayOutcome::Occupied { distance, .. } if distance <= RES
        ));
        assert_empty_is_unknown(&VoxelMap::new(RES).unwrap());
        // Batched casts are the single casts.
        let rays: Vec<_> = (0..300)
            .map(|i| (sensor(), Vector3::new(1.0, 0.3 * (i as f64 * 0.02).sin(), 0.2 * (i as f64 * 0.03).cos())))
            .collect();
        let batch = map.cast_rays(&rays, 2.0, UnknownPolicy::Block).unwrap();
        for ((o, d), got) in rays.iter().zip(&batch) {
            assert_eq!(*got, map.cast_ray(*o, *d, 2.0, UnknownPolicy::Block).unwrap());
        }
    }

    #[test]
    fn voxel_bounds_max_range_and_discretize() {
        let (workspace, lone, cloud) = crate::support::box_cloud_with_outlier();
        let mut bounded = VoxelMap::new(RES).unwrap();
        bounded
            .insert_point_cloud(&cloud, sensor(), &InsertOptions { bounds: Some(workspace), ..Default::default() })
            .unwrap();
        crate::support::assert_insert_kept_to(&bounded, &workspace, lone);

        let ranged = box_map(&InsertOptions { max_range: Some(0.5), ..Default::default() });
        assert_eq!(ranged.classify(on_axis(0.31)).unwrap(), Occupancy::Free);
        assert_eq!(ranged.classify(on_axis(0.71)).unwrap(), Occupancy::Unknown);
        assert_eq!(ranged.classify(on_axis(1.01)).unwrap(), Occupancy::Unknown);

        // Four off-centre points per face cell merge to one ray per cell.
        let quads: Vec<_> = (0..21)
            .flat_map(|j| (0..21).map(move |k| Point3::new(1.013, -0.19 + RES * j as f64, -0.19 + RES * k as f64)))
            .flat_map(|c| {
                [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                    .map(|(a, b)| c + Vector3::new(0.0, a * 0.004, b * 0.004))
            })
            .collect();
        let mut map = VoxelMap::new(RES).unwrap();
        map.insert_point_cloud(&quads, sensor(), &InsertOptions { discretize: true, ..Default::default() }).unwrap();
        let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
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
    fn voxel_wide_scans_sort_keys_with_the_same_answers() {
        // The box face plus one point 6.4 m away: the scan's key box (400 x 400 x 300
        // cells at 1 cm) is too large for the dense bitset, so keys are sorted.
        let res = 0.01;
        let mut near = VoxelMap::new(res).unwrap();
        let mut wide = VoxelMap::new(res).unwrap();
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
        assert!(wide.len() > near.len() + 600);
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
        assert!(invalid_what(map.cast_rays(&[(sensor(), Vector3::x()), (sensor(), Vector3::zeros())], 1.0, b))
            .contains("ray 1"));
        assert!(invalid_what(map.classify_many(&[sensor(), nan])).contains("query point 1"));
        assert_eq!(invalid_what(map.leaves_in_box(&inverted)), "query box");
        assert_eq!(map.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
    }
}

#[cfg(feature = "native")]
mod map_agreement {
    use avplug::backends::native::OcTree;
    use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayBatches, UnknownPolicy, VoxelMap};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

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
            // Every known cell of the native map is a known cell here.
            let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
            let native_cells: f64 =
                native.leaves_in_box(&everything).unwrap().iter().map(|l| (l.size / res).powi(3)).sum();
            assert_eq!(native_cells.round() as usize, pure.len(), "case {case}: known cell count");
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
}

mod contour {
    use avplug::geometry::{
        regions_from_contours, simple_regions, BinaryGrid, ChainApproximation, ContourTracer, Kernel, Polygon,
        PureContours, Smoothing,
    };
    use avplug::Error;
    use nalgebra::Point2;

    use crate::support::{grid_with, island_in_a_hole, pixel_polygon, ring, set_cells};

    #[test]
    fn pure_ring_gives_an_outer_and_a_hole_in_opencv_orientation() {
        let contours = PureContours::new().contours(&ring()).unwrap();
        assert_eq!(contours.len(), 2, "{contours:?}");
        assert_eq!((contours[0].is_hole, contours[0].parent), (false, None));
        assert_eq!((contours[1].is_hole, contours[1].parent), (true, Some(0)));
        assert_eq!(contours[0].doubled_signed_area(), -2 * 36);
        assert!(contours[1].doubled_signed_area() > 0);
        // Suzuki-Abe starts at the first cell in raster order and turns
        // counter-clockwise on screen: down the left side first.
        assert_eq!(&contours[0].points[..3], &[(2, 2), (2, 3), (2, 4)]);
        assert_eq!(contours[0].points.len(), 24);
        assert!(contours[1].points.iter().all(|&(x, y)| (3..=7).contains(&x) && (3..=7).contains(&y)));
    }

    #[test]
    fn pure_blobs_islands_diagonals_and_borders() {
        let t = PureContours::new();
        let two = t.contours(&grid_with(20, 10, &[(1, 1, 5, 5), (10, 3, 18, 9)])).unwrap();
        // The later (lower) start comes first, as OpenCV orders them.
        assert_eq!(two.iter().map(|c| -c.doubled_signed_area()).collect::<Vec<_>>(), vec![2 * 35, 2 * 9]);
        assert_eq!(t.contours(&grid_with(8, 8, &[(1, 1, 3, 3), (3, 3, 5, 5)])).unwrap().len(), 1);
        let g = island_in_a_hole();
        let c = t.contours(&g).unwrap();
        assert_eq!(c.len(), 3);
        assert_eq!(c.iter().filter(|c| c.is_hole).count(), 1);
        let regions = regions_from_contours(&c, 1.0, Point2::origin()).unwrap();
        assert_eq!(regions.iter().map(|r| r.holes.len()).sum::<usize>(), 1);
        let square = t.contours(&grid_with(20, 20, &[(3, 3, 13, 13)])).unwrap();
        assert_eq!(square[0].points.len(), 36);
        let simple = PureContours::with_approximation(ChainApproximation::Simple)
            .contours(&grid_with(20, 20, &[(3, 3, 13, 13)]))
            .unwrap();
        assert_eq!(simple[0].points, vec![(3, 3), (3, 12), (12, 12), (12, 3)]);
        let full = t.contours(&grid_with(6, 4, &[(0, 0, 6, 4)])).unwrap();
        assert_eq!(full[0].doubled_signed_area(), -2 * 15);
        assert_eq!(t.contours(&grid_with(5, 5, &[(2, 2, 3, 3)])).unwrap()[0].points, vec![(2, 2)]);
        assert!(t.contours(&BinaryGrid::new(5, 5)).unwrap().is_empty());
    }

    #[test]
    fn pure_morphology_matches_the_kernels() {
        let t = PureContours::new();
        let five = grid_with(15, 15, &[(5, 5, 10, 10)]);
        assert_eq!(t.erode(&five, Kernel::Square(3), 1).unwrap(), grid_with(15, 15, &[(6, 6, 9, 9)]));
        assert_eq!(t.dilate(&five, Kernel::Square(3), 2).unwrap(), grid_with(15, 15, &[(3, 3, 12, 12)]));
        assert_eq!(t.erode(&five, Kernel::Square(3), 3).unwrap().count(), 0);
        assert_eq!(t.erode(&five, Kernel::Square(3), 0).unwrap(), five);
        assert_eq!(t.dilate(&five, Kernel::Cross(3), 1).unwrap().count(), 49 - 4);
        let plus = grid_with(9, 9, &[(4, 3, 5, 6), (3, 4, 6, 5)]);
        assert_eq!(set_cells(&t.erode(&plus, Kernel::Cross(3), 1).unwrap()), vec![(4, 4)]);
        let dot = grid_with(9, 9, &[(4, 4, 5, 5)]);
        assert_eq!(t.dilate(&dot, Kernel::Cross(5), 1).unwrap().count(), 9);
        // OpenCV's 5x5 ellipse: rows of 1, 5, 5, 5, 1 cells.
        assert_eq!(t.dilate(&dot, Kernel::Ellipse(5), 1).unwrap().count(), 17);
        // An even kernel is anchored at size / 2: a 2x2 square grows down and right.
        assert_eq!(set_cells(&t.dilate(&dot, Kernel::Square(2), 1).unwrap()), vec![(4, 4), (5, 4), (4, 5), (5, 5)]);
        // The border counts as set for erosion: a region on the border keeps that side.
        let edge = grid_with(6, 6, &[(0, 0, 3, 6)]);
        assert_eq!(t.erode(&edge, Kernel::Square(3), 1).unwrap(), grid_with(6, 6, &[(0, 0, 2, 6)]));
        for (r, what) in
            [(t.erode(&five, Kernel::Square(0), 1), "kernel"), (t.dilate(&five, Kernel::Square(32), 1), "kernel")]
        {
            assert!(matches!(r, Err(Error::InvalidInput { what: w, .. }) if w == what));
        }
        assert!(t.erode(&BinaryGrid { width: 3, height: 3, cells: vec![0; 8] }, Kernel::Square(3), 1).is_err());
    }

    #[test]
    fn pure_fill_is_even_odd_with_centres_on_edges_set() {
        let t = PureContours::new();
        let tri = Polygon::from_xy(&[(0.0, 0.0), (40.0, 0.0), (0.0, 40.0)]);
        let g = t.fill_polygons(50, 50, &[tri]).unwrap();
        assert_eq!(g.count(), 861);
        assert!(g.get(0, 40) && g.get(20, 20) && !g.get(21, 20));
        let outer = Polygon::from_xy(&[(0.0, 0.0), (9.0, 0.0), (9.0, 9.0), (0.0, 9.0)]);
        let inner = Polygon::from_xy(&[(3.0, 3.0), (6.0, 3.0), (6.0, 6.0), (3.0, 6.0)]);
        let g = t.fill_polygons(12, 12, &[outer, inner]).unwrap();
        assert_eq!(g.count(), 100 - 4);
        // Edges snap to the nearest cell centre.
        let square = |a: f64, b: f64| Polygon::from_xy(&[(a, 0.0), (b, 0.0), (b, 3.0), (a, 3.0)]);
        let cols = |g: &BinaryGrid| (0..g.width).filter(|&x| g.get(x, 1)).collect::<Vec<_>>();
        assert_eq!(cols(&t.fill_polygons(12, 4, &[square(0.4, 8.4)]).unwrap()), (0..=8).collect::<Vec<_>>());
        assert_eq!(cols(&t.fill_polygons(12, 4, &[square(0.6, 8.6)]).unwrap()), (1..=9).collect::<Vec<_>>());
        let r = ring();
        let polygons: Vec<Polygon> = t.contours(&r).unwrap().iter().map(pixel_polygon).collect();
        assert_eq!(t.fill_polygons(r.width, r.height, &polygons).unwrap(), r);
        assert_eq!(t.fill_polygons(4, 3, &[]).unwrap(), BinaryGrid::new(4, 3));
        let bad = Polygon::from_xy(&[(0.0, 0.0), (f64::NAN, 1.0), (1.0, 1.0)]);
        assert!(
            matches!(t.fill_polygons(4, 4, &[bad]), Err(Error::InvalidInput { what, .. }) if what == "polygon vertex 1")
        );
        assert!(
            matches!(t.fill_polygons(4, 4, &[Polygon::from_xy(&[(0.0, 0.0), (1.0, 1.0)])]), Err(Error::InvalidInput { what, .. }) if what == "polygon 0")
        );
    }

    #[test]
    fn pure_hull_and_smoothing() {
        let t = PureContours::new();
        let mut pts =
            vec![Point2::new(2.0, -1.0), Point2::new(-1.0, -1.0), Point2::new(-1.0, 3.0), Point2::new(2.0, 3.0)];
        pts.extend([Point2::new(0.5, 1.0), Point2::new(2.0, 1.0), Point2::new(0.5, -1.0)]);
        let hull = t.convex_hull(&pts).unwrap();
        assert_eq!(hull.vertices.len(), 4);
        assert!(hull.signed_area() == 12.0);
        assert!(t.convex_hull(&[Point2::new(0.0, 0.0), Point2::new(1.0, 1.0), Point2::new(2.0, 2.0)]).is_err());
        assert!(t.convex_hull(&[]).is_err());
        // A 1-cell spur: not simple until one opening removes it.
        let mut g = grid_with(20, 20, &[(3, 3, 10, 10)]);
        for x in 10..14 {
            g.set(x, 6, true);
        }
        let traced = simple_regions(&t, &g, 0.01, Point2::origin(), Smoothing::Opening, Kernel::Square(3), 3).unwrap();
        assert_eq!((traced.rounds, traced.regions.len()), (1, 1));
    }
}

#[cfg(feature = "native")]
mod wide_scan_agreement {
    use avplug::backends::native::OcTree;
    use avplug::map::{Aabb, InsertOptions, OccupancyMap, RayBatches, UnknownPolicy, VoxelMap};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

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
}

#[cfg(feature = "native")]
mod frame_agreement {
    //! A rendered 640x480 frame at 1 cm: table points land within ±3e-8 m of
    //! z = 0, on both sides of a cell boundary, so this is where f32/f64
    //! rounding would show.
    use avplug::backends::native::OcTree;
    use avplug::map::{Aabb, InsertOptions, OccupancyMap, VoxelMap};
    use nalgebra::Point3;

    use crate::support::synthetic_frame;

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
            let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
            let cells: f64 = native.leaves_in_box(&everything).unwrap().iter().map(|l| (l.size / res).powi(3)).sum();
            assert_eq!(cells.round() as usize, pure.len(), "{options:?}");
        }
    }
}

#[cfg(feature = "native")]
mod contour_agreement {
    use avplug::backends::conformance::contours::random_grid;
    use avplug::backends::native::OpenCvContours;
    use avplug::geometry::{ChainApproximation, ContourTracer, Kernel, Polygon, PureContours};
    use nalgebra::Point2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn pure_contours_equal_opencv_point_for_point() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for case in 0..330 {
            // Mostly small grids, every tenth one large.
            let big = case % 10 == 0;
            let (w, h) = if big {
                (rng.random_range(100..250), rng.random_range(100..250))
            } else {
                (rng.random_range(1..60), rng.random_range(1..60))
            };
            let g = random_grid(&mut rng, w, h);
            for approx in [ChainApproximation::AllPoints, ChainApproximation::Simple] {
                let native = OpenCvContours::with_approximation(approx).contours(&g).unwrap();
                let pure = PureContours::with_approximation(approx).contours(&g).unwrap();
                assert_eq!(native, pure, "case {case} ({w} x {h}, {approx:?})");
            }
        }
    }

    #[test]
    fn pure_morphology_equals_opencv() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for case in 0..200 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            let g = random_grid(&mut rng, w, h);
            let size = rng.random_range(1..=(2 * w.max(h) + 1).min(9));
            let kernel = [Kernel::Square(size), Kernel::Cross(size), Kernel::Ellipse(size)][case % 3];
            let iterations = rng.random_range(0..4);
            let (n, p) = (OpenCvContours::new(), PureContours::new());
            assert_eq!(
                n.erode(&g, kernel, iterations).unwrap(),
                p.erode(&g, kernel, iterations).unwrap(),
                "case {case} erode {kernel:?} x{iterations}"
            );
            assert_eq!(
                n.dilate(&g, kernel, iterations).unwrap(),
                p.dilate(&g, kernel, iterations).unwrap(),
                "case {case} dilate {kernel:?} x{iterations}"
            );
        }
    }

    #[test]
    fn pure_morphology_equals_opencv_with_kernels_beyond_one_mask() {
        // imageproc's masks reach 255 cells from their centre; larger kernels
        // are chained or split by rows (see contour_rs).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for (w, h) in [(300, 9), (7, 300), (260, 12)] {
            let sparse = random_grid(&mut rng, w, h);
            let dense = avplug::geometry::BinaryGrid {
                width: w,
                height: h,
                cells: sparse.cells.iter().map(|&c| u8::from(c == 0)).collect(),
            };
            for size in [257, 512, 2 * w.max(h) + 1] {
                for kernel in [Kernel::Square(size), Kernel::Cross(size), Kernel::Ellipse(size)] {
                    for g in [&sparse, &dense] {
                        for iterations in 1..=(1 + usize::from(size == 512)) {
                            assert_eq!(
                                n.erode(g, kernel, iterations).unwrap(),
                                p.erode(g, kernel, iterations).unwrap(),
                                "{w} x {h} erode {kernel:?} x{iterations}"
                            );
                            assert_eq!(
                                n.dilate(g, kernel, iterations).unwrap(),
                                p.dilate(g, kernel, iterations).unwrap(),
                                "{w} x {h} dilate {kernel:?} x{iterations}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn pure_fill_equals_opencv() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for case in 0..300 {
            let (w, h) = (rng.random_range(1..50), rng.random_range(1..50));
            // Random polygons (often self-intersecting), partly outside the grid.
            let polygons: Vec<Polygon> = (0..rng.random_range(1..4))
                .map(|_| {
                    let k = rng.random_range(3..9);
                    Polygon {
                        vertices: (0..k)
                            .map(|_| {
                                Point2::new(
                                    rng.random_range(-10.0..w as f64 + 10.0),
                                    rng.random_range(-10.0..h as f64 + 10.0),
                                )
                            })
                            .collect(),
                    }
                })
                .collect();
            assert_eq!(
                n.fill_polygons(w, h, &polygons).unwrap(),
                p.fill_polygons(w, h, &polygons).unwrap(),
                "case {case}: {polygons:?}"
            );
        }
        // Traced contours of random grids fill back identically.
        for case in 0..100 {
            let g = random_grid(&mut rng, 40, 30);
            let polygons: Vec<Polygon> = n
                .contours(&g)
                .unwrap()
                .iter()
                .filter(|c| c.points.len() >= 3)
                .map(crate::support::pixel_polygon)
                .collect();
            assert_eq!(
                n.fill_polygons(40, 30, &polygons).unwrap(),
                p.fill_polygons(40, 30, &polygons).unwrap(),
                "traced case {case}"
            );
        }
    }

    #[test]
    fn pure_hull_equals_opencv_on_points_in_general_position() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        for case in 0..200 {
            let pts: Vec<Point2<f64>> = (0..rng.random_range(3..200))
                .map(|_| Point2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)))
                .collect();
            let (a, b) = (n.convex_hull(&pts), p.convex_hull(&pts));
            let (a, b) = (a.unwrap(), b.unwrap());
            // Same ring, possibly from another start vertex.
            let k = b.vertices.len();
            assert_eq!(a.vertices.len(), k, "case {case}");
            let shift = b.vertices.iter().position(|v| *v == a.vertices[0]).expect("same vertices");
            assert!((0..k).all(|i| a.vertices[i] == b.vertices[(i + shift) % k]), "case {case}");
        }
    }
}

mod minkowski {
    use avplug::geometry::{MinkowskiSum, Polygon, PolygonWithHoles, PureMinkowski};

    use crate::support::{
        assert_same_ring_within, centred_square, expect_invalid, region, single_sum, slot_plate, square,
    };

    fn sum(region: &PolygonWithHoles, convex: &Polygon) -> PolygonWithHoles {
        single_sum(&PureMinkowski, region, convex)
    }

    /// `ring` has exactly the vertices `expected` in the same cyclic order (to 1e-12).
    fn assert_same_ring(ring: &Polygon, expected: &[(f64, f64)]) {
        assert_same_ring_within(ring, expected, 1e-12);
    }

    #[test]
    fn pure_square_l_shape_and_triangle_sums_are_exact() {
        let out = sum(&PolygonWithHoles::without_holes(square(1.0, 1.0, 2.0)), &centred_square(0.5));
        assert_same_ring(&out.outer, &[(0.75, 0.75), (3.25, 0.75), (3.25, 3.25), (0.75, 3.25)]);
        assert_eq!(out.outer.area(), 2.5 * 2.5);
        let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        let out = sum(&PolygonWithHoles::without_holes(l_shape), &centred_square(1.0));
        assert_same_ring(&out.outer, &[(-0.5, -0.5), (2.5, -0.5), (2.5, 1.5), (1.5, 1.5), (1.5, 2.5), (-0.5, 2.5)]);
        assert!(out.outer.is_counter_clockwise() && out.holes.is_empty());
        let triangle = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        let out = sum(&PolygonWithHoles::without_holes(triangle.clone()), &triangle.reflected());
        assert_same_ring(&out.outer, &[(1.0, 0.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, -1.0)]);
    }

    #[test]
    fn pure_holes_shrink_close_and_appear() {
        let plate = region(square(0.0, 0.0, 10.0), vec![square(4.0, 4.0, 2.0)]);
        let out = sum(&plate, &centred_square(1.0));
        assert_eq!(out.holes.len(), 1);
        assert!(!out.holes[0].is_counter_clockwise());
        assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(4.5, 4.5), (5.5, 4.5), (5.5, 5.5), (4.5, 5.5)]);
        assert_eq!(out.area(), 121.0 - 1.0);
        assert!(sum(&plate, &centred_square(2.5)).holes.is_empty());
        let mut holes = Vec::new();
        for x in [2.0, 8.0, 14.0] {
            holes.push(square(x, 2.0, 3.0));
            holes.push(square(x, 10.0, 0.5));
        }
        let out = sum(&region(square(0.0, 0.0, 20.0), holes), &centred_square(1.0));
        assert_eq!(out.holes.len(), 3);
        assert_eq!(out.area(), 21.0 * 21.0 - 3.0 * 4.0);
        // A slot that closes makes a new hole.
        let c_shape = slot_plate();
        let out = sum(&PolygonWithHoles::without_holes(c_shape), &centred_square(2.0));
        assert_same_ring(&out.outer, &[(-1.0, -1.0), (11.0, -1.0), (11.0, 11.0), (-1.0, 11.0)]);
        assert_eq!(out.holes.len(), 1);
        assert_same_ring(&out.holes[0].to_counter_clockwise(), &[(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]);
        // Clockwise input is reoriented.
        let cw = |p: Polygon| Polygon { vertices: p.vertices.into_iter().rev().collect() };
        let out = sum(&region(cw(square(0.0, 0.0, 4.0)), vec![square(1.0, 1.0, 2.0)]), &cw(centred_square(0.5)));
        assert!(out.outer.is_counter_clockwise());
        assert_eq!(out.area(), 4.5 * 4.5 - 1.5 * 1.5);
    }

    #[test]
    fn pure_rotated_sums_restore_crossing_vertices() {
        // A diamond notch: the swept pieces cross at points that are no
        // vertex sum; they must still come out at the f64 intersection.
        let notch = Polygon::from_xy(&[(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (2.0, 1.0), (0.0, 3.0)]);
        let diamond = Polygon::from_xy(&[(0.3, 0.0), (0.0, 0.3), (-0.3, 0.0), (0.0, -0.3)]);
        let out = sum(&PolygonWithHoles::without_holes(notch), &diamond);
        // The notch's bottom vertex (2, 1) moves up to (2, 1.3); the two
        // slanted walls are offset along their normals by 0.3 (the diamond's
        // support along (±1, 1)/√2 is 0.3/√2 · √2).
        let x = out.outer.vertices.iter().find(|v| (v.x - 2.0).abs() < 1e-9).expect("notch vertex");
        assert!((x.y - 1.3).abs() < 1e-12, "{x:?}");
    }

    #[test]
    fn pure_invalid_operands_are_errors_naming_the_ring() {
        let unit = centred_square(1.0);
        let m = PureMinkowski;
        let plain = |p: Polygon| PolygonWithHoles::without_holes(p);
        let bowtie = Polygon::from_xy(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 1.0)]);
        assert!(expect_invalid(m.minkowski_sum(&plain(bowtie), &unit), "region outer boundary").contains("not simple"));
        let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        assert!(expect_invalid(m.minkowski_sum(&plain(square(0.0, 0.0, 1.0)), &l_shape), "footprint")
            .contains("not convex"));
        let flat = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        expect_invalid(m.minkowski_sum(&plain(flat), &unit), "region outer boundary");
        let outer = square(0.0, 0.0, 10.0);
        let inside = square(1.0, 1.0, 2.0);
        let outside = region(outer.clone(), vec![inside.clone(), square(20.0, 20.0, 1.0)]);
        assert!(expect_invalid(m.minkowski_sum(&outside, &unit), "region hole 1").contains("outside"));
        expect_invalid(m.minkowski_sum(&region(outer.clone(), vec![square(8.0, 8.0, 4.0)]), &unit), "region hole 0");
        expect_invalid(m.minkowski_sum(&region(outer.clone(), vec![square(0.0, 4.0, 2.0)]), &unit), "region hole 0");
        expect_invalid(
            m.minkowski_sum(&region(outer.clone(), vec![inside.clone(), square(2.0, 2.0, 2.0)]), &unit),
            "region hole 1",
        );
        let nested = region(outer, vec![square(1.0, 1.0, 6.0), square(2.0, 2.0, 1.0)]);
        assert!(expect_invalid(m.minkowski_sum(&nested, &unit), "region hole 1").contains("inside region hole 0"));
    }
}

#[cfg(feature = "native")]
mod minkowski_agreement {
    use avplug::backends::conformance::minkowski::{random_convex, random_region, raster_iou};
    use avplug::backends::native::CgalMinkowski;
    use avplug::geometry::{MinkowskiSum, Polygon, PolygonWithHoles, PureMinkowski};
    use nalgebra::Point2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn pure_sums_match_cgal_in_area_and_iou() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut worst_area, mut worst_vertex) = (0.0f64, 0.0f64);
        for case in 0..40 {
            // Up to three small holes near the centre, apart from each other.
            let region = random_region(&mut rng, case % 4);
            let size = rng.random_range(0.05..0.8);
            let footprint = random_convex(&mut rng, size).unwrap();
            let native = CgalMinkowski.minkowski_sum(&region, &footprint).unwrap();
            let pure = PureMinkowski.minkowski_sum(&region, &footprint).unwrap();
            let (a, b): (f64, f64) = (native.iter().map(|p| p.area()).sum(), pure.iter().map(|p| p.area()).sum());
            let relative = (a - b).abs() / a;
            worst_area = worst_area.max(relative);
            assert!(relative < 1e-9, "case {case}: area {a} vs {b} ({relative:e})");
            assert_eq!(native.len(), pure.len(), "case {case}");
            assert_eq!(
                native.iter().map(|p| p.holes.len()).sum::<usize>(),
                pure.iter().map(|p| p.holes.len()).sum::<usize>(),
                "case {case}: holes"
            );
            let overlap = raster_iou(&native, &pure, 250);
            assert!(overlap > 0.9999, "case {case}: IoU {overlap}");
            // The same vertices: exact vertex sums and f64-rounded crossings.
            let rings = |s: &[PolygonWithHoles]| -> Vec<Polygon> {
                s.iter().flat_map(|p| std::iter::once(p.outer.clone()).chain(p.holes.iter().cloned())).collect()
            };
            let (rn, rp) = (rings(&native), rings(&pure));
            let vn: Vec<Point2<f64>> = rn.iter().flat_map(|r| r.vertices.clone()).collect();
            let vp: Vec<Point2<f64>> = rp.iter().flat_map(|r| r.vertices.clone()).collect();
            assert_eq!(vn.len(), vp.len(), "case {case}: vertex count");
            for v in &vp {
                let nearest = vn.iter().map(|w| (w - v).norm()).fold(f64::INFINITY, f64::min);
                worst_vertex = worst_vertex.max(nearest);
                assert!(nearest < 1e-9, "case {case}: vertex {v:?} is {nearest:e} from CGAL's");
            }
        }
        eprintln!("worst relative area difference {worst_area:e}, worst vertex distance {worst_vertex:e}");
    }
}

#[cfg(feature = "native")]
mod error_agreement {
    //! Bad input gets the same typed error, naming the same input, from both backends.
    use avplug::backends::native::OcTree;
    use avplug::backends::native::{CgalMinkowski, OpenCvContours};
    use avplug::geometry::{
        BinaryGrid, ContourTracer, Kernel, MinkowskiSum, Polygon, PolygonWithHoles, PureContours, PureMinkowski,
    };
    use avplug::map::{Aabb, InsertOptions, OccupancyMap, RayBatches, UnknownPolicy, VoxelMap};
    use avplug::Error;
    use nalgebra::{Point2, Point3, Vector3};

    fn what<T: std::fmt::Debug>(r: avplug::Result<T>) -> String {
        match r {
            Err(Error::InvalidInput { what, .. }) => what,
            other => panic!("expected InvalidInput, got {other:?}"),
        }
    }

    #[test]
    fn both_backends_name_the_same_bad_input() {
        let (n, p) = (OpenCvContours::new(), PureContours::new());
        let bad_grid = BinaryGrid { width: 3, height: 3, cells: vec![0; 8] };
        let empty = BinaryGrid { width: 0, height: 3, cells: vec![] };
        let g = BinaryGrid::new(4, 4);
        let tri = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        let nan = Polygon::from_xy(&[(0.0, 0.0), (f64::NAN, 0.0), (0.0, 1.0)]);
        let two = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0)]);
        let far = Polygon::from_xy(&[(0.0, 0.0), (1e9, 0.0), (0.0, 1.0)]);
        let tracers: [&dyn ContourTracer; 2] = [&n, &p];
        let mut answers: Vec<Vec<String>> = tracers
            .iter()
            .map(|t| {
                vec![
                    what(t.contours(&bad_grid)),
                    what(t.contours(&empty)),
                    what(t.erode(&g, Kernel::Square(0), 1)),
                    what(t.dilate(&g, Kernel::Ellipse(10), 1)),
                    what(t.erode(&bad_grid, Kernel::Cross(3), 1)),
                ]
            })
            .collect();
        type Fill<'a> = &'a dyn Fn(usize, usize, &[Polygon]) -> avplug::Result<BinaryGrid>;
        type Hull<'a> = &'a dyn Fn(&[Point2<f64>]) -> avplug::Result<Polygon>;
        let fills: [Fill; 2] = [&|w, h, ps| n.fill_polygons(w, h, ps), &|w, h, ps| p.fill_polygons(w, h, ps)];
        let hulls: [Hull; 2] = [&|ps| n.convex_hull(ps), &|ps| p.convex_hull(ps)];
        for (k, (fill, hull)) in fills.iter().zip(hulls).enumerate() {
            answers[k].extend([
                what(fill(0, 4, &[tri.clone()])),
                what(fill(4, 4, &[tri.clone(), two.clone()])),
                what(fill(4, 4, &[tri.clone(), nan.clone()])),
                what(fill(4, 4, &[nan.clone(), two.clone()])),
                what(fill(4, 4, &[far.clone()])),
                what(hull(&[])),
                what(hull(&[Point2::new(0.0, 0.0), Point2::new(f64::INFINITY, 1.0)])),
                what(hull(&[Point2::new(0.0, 0.0), Point2::new(1.0, 1.0), Point2::new(2.0, 2.0)])),
            ]);
        }
        assert_eq!(answers[0], answers[1]);

        let square = |x: f64, s: f64| Polygon::from_xy(&[(x, x), (x + s, x), (x + s, x + s), (x, x + s)]);
        let bowtie = Polygon::from_xy(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 1.0)]);
        let l_shape = Polygon::from_xy(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        let region = |outer: Polygon, holes: Vec<Polygon>| PolygonWithHoles { outer, holes };
        let cases = [
            (region(bowtie, vec![]), square(0.0, 1.0)),
            (region(square(0.0, 1.0), vec![]), l_shape),
            (region(square(0.0, 10.0), vec![square(1.0, 2.0), square(20.0, 1.0)]), square(0.0, 1.0)),
            (region(square(0.0, 10.0), vec![square(8.0, 4.0)]), square(0.0, 1.0)),
            (region(square(0.0, 10.0), vec![square(1.0, 6.0), square(2.0, 1.0)]), square(0.0, 1.0)),
            (region(square(0.0, 10.0), vec![]), two),
        ];
        for (r, f) in &cases {
            assert_eq!(what(CgalMinkowski.minkowski_sum(r, f)), what(PureMinkowski.minkowski_sum(r, f)));
        }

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
                    what(m.insert_point_cloud(&[o, nan_point], o, &InsertOptions::default())),
                    what(m.insert_point_cloud(&[Point3::new(0.0, 0.0, 1e4)], o, &InsertOptions::default())),
                    what(m.insert_point_cloud(&[o], o, &InsertOptions { max_range: Some(-1.0), ..Default::default() })),
                    what(m.insert_point_cloud(
                        &[o],
                        o,
                        &InsertOptions { bounds: Some(inverted), ..Default::default() },
                    )),
                    what(m.cast_ray(o, Vector3::zeros(), 1.0, UnknownPolicy::Block)),
                    what(m.cast_ray(o, Vector3::x(), 1e4, UnknownPolicy::Block)),
                    what(m.cast_rays(&[(o, Vector3::x()), (nan_point, Vector3::x())], 1.0, UnknownPolicy::Block)),
                    what(m.classify_many(&[o, nan_point])),
                    what(m.leaves_in_box(&inverted)),
                ]
            })
            .collect();
        assert_eq!(answers[0], answers[1]);
    }
}

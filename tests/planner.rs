use std::collections::HashSet;

use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use avplug::map::Occupancy;
use avplug::planner::slice::combine;
use avplug::planner::{GridSweep, PlannerConfig, SliceGrid};
use nalgebra::{Point2, Point3, Vector3};

fn key(a: &SphericalAngles) -> (i64, i64) {
    ((a.polar_deg * 10.0).round() as i64, (a.azimuth_deg * 10.0).round() as i64)
}

#[test]
fn counter_grid_has_seven_rows_of_37_views() {
    let rows = ViewBounds::COUNTER.grid(5.0).unwrap();
    assert_eq!(rows.len(), 7);
    assert!(rows.iter().all(|r| r.len() == 37));
    // The tabletop's pole row collapses to one view.
    let rows = ViewBounds::TABLETOP.grid(5.0).unwrap();
    assert_eq!(rows.len(), 18);
    assert_eq!(rows[0].len(), 1);
    assert_eq!(rows.iter().map(Vec::len).sum::<usize>(), 1 + 17 * 37);
}

#[test]
fn grid_sweep_is_a_serpentine_visiting_every_view_once() {
    let bounds = ViewBounds::COUNTER;
    let sweep = GridSweep::new(&bounds, 5.0, 2, 30).unwrap();
    assert_eq!(sweep.len(), 7 * 37);
    let unique: HashSet<_> = sweep.angles().iter().map(key).collect();
    assert_eq!(unique.len(), sweep.len());
    let a = sweep.angles();
    // Starts at row 2 from the bottom (polar 75), column 30 (azimuth 60), sweeps right.
    assert_eq!(key(&a[0]), (750, 600));
    assert_eq!(key(&a[6]), (750, 900));
    // Then up one row (polar 70), sweeping left from the right end.
    assert_eq!(key(&a[7]), (700, 900));
    assert_eq!(key(&a[7 + 36]), (700, -900));
    // After the top row (polar 55) it continues at the bottom row (polar 85).
    let top_row_end = 7 + 37 * 4; // rows 70, 65, 60, 55
    assert_eq!(a[top_row_end - 1].polar_deg.round() as i64, 55);
    assert_eq!(a[top_row_end].polar_deg.round() as i64, 85);
    // The start row's left part comes last.
    assert_eq!(a.last().unwrap().polar_deg.round() as i64, 75);
}

#[test]
fn grid_sweep_rejects_a_start_outside_the_grid() {
    assert!(GridSweep::new(&ViewBounds::COUNTER, 5.0, 7, 0).is_err());
    assert!(GridSweep::new(&ViewBounds::COUNTER, 5.0, 0, 37).is_err());
    assert!(GridSweep::new(&ViewBounds::COUNTER, 0.0, 0, 0).is_err());
}

#[test]
fn nearest_grid_view_finds_the_start() {
    let a = SphericalAngles { polar_deg: 71.0, azimuth_deg: -44.0 };
    let (r, c) = GridSweep::nearest_grid_view(&ViewBounds::COUNTER, 5.0, a).unwrap();
    let sweep = GridSweep::new(&ViewBounds::COUNTER, 5.0, r, c).unwrap();
    assert_eq!(key(&sweep.angles()[0]), (700, -450));
}

#[test]
fn views_point_their_optical_axis_at_the_focal_point() {
    let sphere = ViewSphere::new(0.6).unwrap();
    let v =
        View::on_sphere(&sphere, SphericalAngles { polar_deg: 60.0, azimuth_deg: 30.0 }, Point3::new(0.05, -0.02, 0.3));
    assert_eq!(v.focal_point.z, 0.0);
    assert!((v.position.coords.norm() - 0.6).abs() < 1e-12);
    let pose = v.pose().unwrap();
    let axis = pose.rotation * Vector3::z();
    assert!((axis - v.approach().normalize()).norm() < 1e-12);
    // Top-down views are well defined too.
    let top = View::on_sphere(&sphere, SphericalAngles { polar_deg: 0.0, azimuth_deg: 0.0 }, Point3::origin());
    assert!(top.pose().is_ok());
    let along = View::looking_along(Point3::new(0.0, 0.0, 0.5), Vector3::new(0.1, 0.0, -1.0)).unwrap();
    assert!((along.focal_point - Point3::new(0.05, 0.0, 0.0)).norm() < 1e-12);
    assert!(View::looking_along(Point3::new(0.0, 0.0, 0.5), Vector3::new(1.0, 0.0, 0.0)).is_err());
}

#[test]
fn slice_grid_cells_are_voxel_columns() {
    let g = SliceGrid::covering([0.2, 0.2], 0.05, 0.01).unwrap();
    assert_eq!((g.width, g.height), (50, 50));
    let c = g.center(0, 0);
    assert!((c.x - -0.245).abs() < 1e-12 && (c.y - -0.245).abs() < 1e-12);
    assert_eq!(g.cell_of(Point2::new(0.0049, -0.0001)), Some((25, 24)));
    assert_eq!(g.cell_of(Point2::new(1.0, 0.0)), None);
    assert!(SliceGrid::covering([0.2, 0.2], 0.0, 0.0).is_err());
}

#[test]
fn slice_labels_do_not_depend_on_which_side_of_z0_a_table_point_fell() {
    use Occupancy::*;
    assert_eq!(combine(Occupied, Unknown), Occupied);
    assert_eq!(combine(Unknown, Occupied), Occupied);
    assert_eq!(combine(Occupied, Free), Occupied);
    assert_eq!(combine(Free, Occupied), Occupied);
    assert_eq!(combine(Free, Unknown), Free);
    assert_eq!(combine(Unknown, Unknown), Unknown);
}

#[test]
fn planner_config_defaults_are_the_papers_and_bad_values_are_named() {
    let c = PlannerConfig::default();
    assert_eq!((c.resolution, c.yaw_bins, c.max_steps, c.quality_threshold), (0.01, 8, 259, 0.75));
    c.validate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("planner.toml");
    std::fs::write(&path, "resolution = 0.02\ndirections = { kind = \"random\", count = 50 }\n").unwrap();
    let c = PlannerConfig::from_file(&path).unwrap();
    assert_eq!(c.resolution, 0.02);
    std::fs::write(&path, "resolutoin = 0.02\n").unwrap();
    let e = PlannerConfig::from_file(&path).unwrap_err().to_string();
    assert!(e.contains("resolutoin"), "{e}");
    std::fs::write(&path, "psi_deg = 120.0\n").unwrap();
    let e = PlannerConfig::from_file(&path).unwrap_err().to_string();
    assert!(e.contains("psi_deg"), "{e}");
    assert_eq!(
        (PlannerConfig::default().grasp_check, PlannerConfig::default().gridsearch_map),
        (avplug::planner::GraspCheck::Octree, avplug::planner::GridSearchMap::View)
    );
    std::fs::write(&path, "grasp_check = \"points\"\ngridsearch_map = \"accumulated\"\n").unwrap();
    let c = PlannerConfig::from_file(&path).unwrap();
    assert_eq!(c.grasp_check, avplug::planner::GraspCheck::Points);
    assert_eq!(c.gridsearch_map, avplug::planner::GridSearchMap::Accumulated);
    std::fs::write(&path, "grasp_check = \"voxels\"\n").unwrap();
    let e = PlannerConfig::from_file(&path).unwrap_err().to_string();
    assert!(e.contains("voxels"), "{e}");
    std::fs::write(&path, "point_check_clearance = -0.001\n").unwrap();
    let e = PlannerConfig::from_file(&path).unwrap_err().to_string();
    assert!(e.contains("point_check_clearance"), "{e}");
    std::fs::write(&path, "point_check_tool = { cup_radius_m = 0.0, cup_length_m = 0.02, shaft_radius_m = 0.015, shaft_length_m = 0.23 }\n").unwrap();
    let e = PlannerConfig::from_file(&path).unwrap_err().to_string();
    assert!(e.contains("cup radius"), "{e}");
}

/// The grasp check uses what its mode names, and says what is missing.
#[test]
fn the_grasp_check_needs_the_map_or_the_points_its_mode_names() {
    use avplug::grasp::SuctionGrasp;
    use avplug::map::VoxelMap;
    use avplug::planner::grasps::{ClearanceCheck, GraspBook};
    use avplug::planner::{GraspCheck, ObservedPoints, Workspace};
    let workspace = Workspace::of_environment(
        &avplug::scene::Environment::new(avplug::scene::EnvironmentKind::Tabletop),
        None,
        None,
        None,
    )
    .unwrap();
    let map = VoxelMap::new(0.01).unwrap();
    let mut config = PlannerConfig { grasp_check: GraspCheck::Points, ..PlannerConfig::default() };
    let e = ClearanceCheck::for_config(Some(&map), None, &workspace, &config).err().unwrap().to_string();
    assert!(e.contains("observed points"), "{e}");
    config.grasp_check = GraspCheck::Octree;
    let e = ClearanceCheck::for_config(None, None, &workspace, &config).err().unwrap().to_string();
    assert!(e.contains("map"), "{e}");
    // An empty map and no points: a grasp straight down is clear either way.
    let points = ObservedPoints::new(&config, &workspace).unwrap();
    let grasp = SuctionGrasp {
        contact: nalgebra::Point3::new(0.0, 0.0, 0.05),
        approach: -nalgebra::Vector3::z(),
        quality: 0.9,
    };
    let mut book = GraspBook::default();
    book.add(&[grasp], 0.5);
    for mode in [GraspCheck::Octree, GraspCheck::Points, GraspCheck::Both] {
        config.grasp_check = mode;
        let check = ClearanceCheck::for_config(Some(&map), Some(points.checker()), &workspace, &config).unwrap();
        assert!(book.first_clear(&check).unwrap().chosen.is_some(), "{mode:?}");
    }
    // A camera 0.3 m above the worksurface looking down sees a board 0.1 m
    // under it, over the grasp: the points refuse the grasp, the empty map does not.
    let intrinsics = avplug::sensor::Intrinsics { width: 40, height: 30, fx: 30.0, fy: 30.0, cx: 19.5, cy: 14.5 };
    let pose = avplug::geometry::look_at(
        &nalgebra::Point3::new(0.0, 0.0, 0.3),
        &nalgebra::Point3::origin(),
        &nalgebra::Vector3::x(),
    )
    .unwrap();
    let frame = avplug::sensor::Frame {
        intrinsics,
        world_from_camera: pose,
        depth: avplug::sensor::DepthImage { width: 40, height: 30, depth: vec![0.1; 1200] },
        target_mask: vec![false; 1200],
    };
    let mut seen = ObservedPoints::new(&config, &workspace).unwrap();
    seen.add(&frame, &config, &workspace, 0.0).unwrap();
    assert_eq!(seen.checker().len(), 20 * 15, "every second pixel in both directions");
    let verdict = |mode| {
        let config = PlannerConfig { grasp_check: mode, ..config.clone() };
        let check = ClearanceCheck::for_config(Some(&map), Some(seen.checker()), &workspace, &config).unwrap();
        book.first_clear(&check).unwrap().chosen.is_some()
    };
    assert!(verdict(GraspCheck::Octree));
    assert!(!verdict(GraspCheck::Points));
    assert!(!verdict(GraspCheck::Both));
}

//! The environments: the tabletop, the counter with its cabinet and back wall,
//! and the shelf bay with its boards.

use std::path::Path;

use avplug::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use avplug::grasp::gripper::{Extraction, ExtractionKind, GroundTruthChecker, GroundTruthParams, ToolModel};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::Ray;
use avplug::scene::environment::{box_mesh, SHELF_BOARD_CLEARANCE, SHELF_BOARD_THICKNESS, SHELF_CAMERA_CLEARANCE};
use avplug::scene::{Environment, EnvironmentKind};
use nalgebra::{Point3, Vector3};

fn env_caster(kind: EnvironmentKind) -> MeshRayCaster {
    MeshRayCaster::new(&[Environment::new(kind).mesh().unwrap()]).unwrap()
}

fn sphere_point(polar: f64, azimuth: f64) -> Point3<f64> {
    ViewSphere::new(0.6).unwrap().point(SphericalAngles { polar_deg: polar, azimuth_deg: azimuth })
}

#[test]
fn tabletop_top_is_z0_and_larger_than_the_worksurface() {
    let caster = env_caster(EnvironmentKind::Tabletop);
    for (x, y) in [(0.0, 0.0), (0.2, 0.2), (-0.3, 0.25), (0.5, -0.5)] {
        let hit = caster.intersect_one(&Ray::new(Point3::new(x, y, 1.0), -Vector3::z())).expect("table below");
        assert!((hit.distance - 1.0).abs() < 1e-9, "top at z = {}", 1.0 - hit.distance);
        assert!((hit.normal - Vector3::z()).norm() < 1e-9);
    }
    // Nothing above the table: every tabletop view sees the origin.
    for polar in [0.0, 30.0, 60.0, 85.0] {
        for az in [-90.0, 0.0, 90.0] {
            let seg = Ray::segment(sphere_point(polar, az), Point3::new(0.0, 0.0, 1e-4));
            assert!(!caster.occluded_one(&seg), "view ({polar}, {az}) blocked on the tabletop");
        }
    }
}

#[test]
fn counter_cabinet_blocks_exactly_the_views_above_its_bounds() {
    let caster = env_caster(EnvironmentKind::Counter);
    let env = Environment::new(EnvironmentKind::Counter);
    assert_eq!(env.view_bounds, ViewBounds::COUNTER);
    let under = env.cabinet_underside();
    assert!((under - (0.6 * 55f64.to_radians().cos() + 0.005)).abs() < 1e-12);
    let focal_points = [Point3::new(0.0, 0.0, 1e-4), Point3::new(0.15, 0.15, 1e-4), Point3::new(-0.15, -0.15, 1e-4)];
    for az in [-90.0, -45.0, 0.0, 30.0, 90.0] {
        // Allowed views (polar 55..85) see the worksurface under the cabinet.
        for polar in [55.0, 60.0, 70.0, 85.0] {
            for c in &focal_points {
                assert!(
                    !caster.occluded_one(&Ray::segment(sphere_point(polar, az), *c)),
                    "({polar}, {az}) to {c:?} blocked"
                );
            }
        }
        // Higher views put the camera inside the cabinet: blocked.
        for polar in [0.0, 20.0, 40.0, 50.0, 54.0] {
            let p = sphere_point(polar, az);
            assert!(p.z > under, "polar {polar}: camera at z = {} is under the cabinet", p.z);
            let seg = Ray::segment(p, focal_points[0]);
            assert!(caster.occluded_one(&seg), "({polar}, {az}) not blocked");
        }
    }
    // The back wall stands behind the worksurface (the -x side).
    let hit = caster.intersect_one(&Ray::new(Point3::new(0.0, 0.0, 0.1), -Vector3::x())).unwrap();
    assert!((hit.distance - 0.25).abs() < 1e-9, "wall at x = {}", -hit.distance);
}

/// Every camera position of the shelf's bounds: the 5 deg grid and a finer
/// 1 deg one that reaches the bounds' edges and corners.
fn shelf_camera_positions(env: &Environment) -> Vec<(SphericalAngles, Point3<f64>)> {
    let sphere = ViewSphere::new(env.sphere_radius).unwrap();
    let mut angles: Vec<SphericalAngles> = env.view_bounds.grid(5.0).unwrap().into_iter().flatten().collect();
    angles.extend(env.view_bounds.grid(1.0).unwrap().into_iter().flatten());
    angles.into_iter().map(|a| (a, sphere.point(a))).collect()
}

#[test]
fn shelf_views_are_outside_its_boards_and_the_tool_reaches_into_the_bay() {
    let env = Environment::new(EnvironmentKind::Shelf);
    assert_eq!(env.view_bounds, ViewBounds::SHELF);
    let bay = env.shelf_bay();
    let caster = env_caster(EnvironmentKind::Shelf);
    // The grid GridSearch sweeps: 7 polar rows of 17 azimuths.
    let grid = env.view_bounds.grid(5.0).unwrap();
    assert_eq!((grid.len(), grid[0].len()), (7, 17));
    // A tiny stand-in target; the check below is of the environment alone.
    let target = box_mesh([-0.3, -0.3, 0.6], [-0.29, -0.29, 0.61]);
    let params =
        GroundTruthParams { extraction: Extraction::lift(0.0), shaft_clears_target: false, ..Default::default() };
    let checker = GroundTruthChecker::new(&caster, &target, ToolModel::default(), params).unwrap();
    let contacts = [Point3::new(0.0, 0.0, 0.03), Point3::new(0.0, 0.0, 0.11), Point3::new(0.0, 0.0, 0.2)];
    for (a, p) in shelf_camera_positions(&env) {
        // In front of the opening, between the floor and the board above.
        assert!(p.x >= bay.front_x + SHELF_CAMERA_CLEARANCE - 1e-9, "{a:?}: camera at x = {} m", p.x);
        assert!(
            p.z >= -1e-9 && p.z <= bay.underside_z - SHELF_BOARD_CLEARANCE + 1e-9,
            "{a:?}: camera at z = {} m",
            p.z
        );
        // Rays from the camera in every direction do not start inside a
        // board: a point inside a closed box sees its inside faces.
        for d in [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()] {
            if let Some(hit) = caster.intersect_one(&Ray::new(p, d)) {
                assert!(hit.normal.dot(&d) < 0.0, "{a:?}: camera inside a board (hit along {d:?})");
            }
        }
        // The tool (cup and shaft, 15 mm radius) along the approach from the
        // camera to the bay's middle clears every board.
        for c in &contacts {
            let verdict = checker.check(c, &(c - p)).unwrap();
            assert_eq!(verdict.approach_blocked, 0, "{a:?}: the tool toward {c:?} meets a board");
        }
    }
}

#[test]
fn a_ray_through_a_shelf_board_is_blocked() {
    let env = Environment::new(EnvironmentKind::Shelf);
    let bay = env.shelf_bay();
    let caster = env_caster(EnvironmentKind::Shelf);
    let b = SHELF_BOARD_THICKNESS;
    let first_hit = |from: Point3<f64>, dir: Vector3<f64>| caster.intersect_one(&Ray::new(from, dir)).unwrap().distance;
    // From above, the board's top; from inside the bay, each wall's inner face.
    assert!((first_hit(Point3::new(0.0, 0.0, 1.0), -Vector3::z()) - (1.0 - bay.underside_z - b)).abs() < 1e-9);
    let inside = Point3::new(0.0, 0.0, 0.1);
    assert!((first_hit(inside, Vector3::z()) - (bay.underside_z - 0.1)).abs() < 1e-9);
    assert!((first_hit(inside, Vector3::y()) - bay.side_y).abs() < 1e-9);
    assert!((first_hit(inside, -Vector3::y()) - bay.side_y).abs() < 1e-9);
    assert!((first_hit(inside, -Vector3::x()) + bay.back_x).abs() < 1e-9);
    // Out through the opening nothing is in the way.
    assert!(caster.intersect_one(&Ray::new(inside, Vector3::x())).is_none());
    // A view from above the bounds looks at the bay's back through the board above.
    let back = Point3::new(-0.15, 0.0, 0.1);
    assert!(caster.occluded_one(&Ray::segment(sphere_point(30.0, 0.0), back)));
    assert!(!caster.occluded_one(&Ray::segment(sphere_point(60.0, 0.0), back)));
    // From the widest allowed azimuth the near side wall hides the near back
    // corner; the far back corner is seen through the opening.
    let camera = sphere_point(75.0, 40.0);
    assert!(caster.occluded_one(&Ray::segment(camera, Point3::new(-0.18, 0.18, 0.05))));
    assert!(!caster.occluded_one(&Ray::segment(camera, Point3::new(-0.18, -0.18, 0.05))));
    // Beyond the bounds the line of sight to the centre runs into a side wall.
    let wide = sphere_point(75.0, 60.0);
    let to_centre = (Point3::new(0.0, 0.0, 0.05) - wide).normalize();
    let hit = caster.intersect_one(&Ray::new(wide, to_centre)).unwrap();
    let at = wide + to_centre * hit.distance;
    assert!((at.y - (bay.side_y + b)).abs() < 1e-9, "hit at {at:?}, not on the +y wall's outer face");
}

#[test]
fn shelf_bounds_that_put_the_camera_at_a_board_are_refused() {
    let with = |polar: [f64; 2], azimuth: [f64; 2]| Environment {
        view_bounds: ViewBounds { polar_deg: polar, azimuth_deg: azimuth },
        ..Environment::new(EnvironmentKind::Shelf)
    };
    assert!(with([60.0, 90.0], [-40.0, 40.0]).validate().is_ok());
    let refused = |env: Environment, needle: &str| {
        let e = env.validate().unwrap_err().to_string();
        assert!(e.contains(needle), "no {needle:?} in {e}");
    };
    refused(with([60.0, 90.0], [-60.0, 60.0]), "side wall");
    refused(with([60.0, 100.0], [-40.0, 40.0]), "(0, 90]");
    refused(with([0.0, 90.0], [-40.0, 40.0]), "(0, 90]");
    refused(with([60.0, 90.0], [-90.0, 0.0]), "(-90, 90)");
    let small = Environment { sphere_radius: 0.35, ..Environment::new(EnvironmentKind::Shelf) };
    refused(small, "front face");
    // The same rules hold for the scene sampler and the render.
    assert!(with([60.0, 90.0], [-60.0, 60.0]).pieces().is_err());
}

#[test]
fn each_environment_has_its_extraction_and_a_scene_file_can_override_it() {
    use avplug::scene::SceneFile;
    let of = |kind| Environment::new(kind).extraction();
    // The paper's straight lift where nothing hangs above the worksurface
    // (and on the counter, whose Table I cells are the paper's) ...
    for kind in [EnvironmentKind::Tabletop, EnvironmentKind::Counter] {
        assert_eq!(of(kind), Extraction::lift(0.15), "{kind}");
    }
    // ... and either way out under the robot's cabinet and the shelf's board.
    for kind in [EnvironmentKind::Robot, EnvironmentKind::Shelf] {
        let e = of(kind);
        assert_eq!(e.kind, ExtractionKind::Either, "{kind}");
        assert_eq!(e.ways_out(), vec![Extraction::lift(0.15), Extraction::retreat(0.15, 0.0)], "{kind}");
    }
    // A scene file's extraction overrides the kind's and survives a round trip.
    let text = format!(
        "environment = \"robot\"\nextraction = {{ kind = \"lift\", lift_m = 0.05 }}\n{}",
        crate::scene_files::GOOD_OBJECT
    );
    let file = SceneFile::parse(&text, Path::new("override.toml")).unwrap();
    assert_eq!(file.environment().extraction(), Extraction::lift(0.05));
    let again = SceneFile::parse(&file.to_toml().unwrap(), Path::new("again.toml")).unwrap();
    assert_eq!(again.environment().extraction(), Extraction::lift(0.05));
    let env =
        Environment { extraction: Some(Extraction::retreat(0.1, 0.02)), ..Environment::new(EnvironmentKind::Tabletop) };
    let written = SceneFile::new(&env, file.objects.clone()).to_toml().unwrap();
    assert!(written.contains("retreat"), "{written}");
    let read = SceneFile::parse(&written, Path::new("written.toml")).unwrap();
    assert_eq!(read.environment(), env);
    // Without one, a file names none and takes the kind's.
    let plain = SceneFile::new(&Environment::new(EnvironmentKind::Shelf), file.objects.clone());
    assert!(!plain.to_toml().unwrap().contains("extraction"));
    assert_eq!(plain.environment().extraction(), of(EnvironmentKind::Shelf));
    // A bad extraction is the file's error, not the check's.
    for bad in [
        "extraction = { kind = \"lift\", lift_m = -0.1 }",
        "extraction = { kind = \"retreat\", retreat_m = nan, lift_m = 0.0 }",
        "extraction = { kind = \"lift\", retreat_m = 0.1, lift_m = 0.1 }",
        "extraction = { kind = \"sideways\", lift_m = 0.1 }",
        "extraction = { kind = \"lift\", lift_m = 0.1, speed = 1.0 }",
    ] {
        let text = format!("environment = \"tabletop\"\n{bad}\n{}", crate::scene_files::GOOD_OBJECT);
        let err = SceneFile::parse(&text, Path::new("bad.toml")).expect_err(bad).to_string();
        assert!(err.contains("bad.toml"), "{bad}: {err}");
    }
    assert!(Environment { extraction: Some(Extraction::lift(f64::NAN)), ..Environment::new(EnvironmentKind::Robot) }
        .validate()
        .is_err());
}

#[test]
fn under_the_robots_cabinet_a_grasp_the_lift_fails_goes_through_with_the_retreat() {
    let env = Environment::new(EnvironmentKind::Robot);
    let caster = env_caster(EnvironmentKind::Robot);
    // A 40 mm box on the counter, grasped on top from polar 50 deg toward
    // +x. The cabinet's underside is at 0.359 m; the shaft's upper edge
    // leaves the 0.5 m sphere at 0.356 m, so the approach clears it, and
    // the tool's upper end, at 0.212 m over the contact, lifted 0.15 m
    // meets it. Retreating 0.15 m along the approach raises that end by
    // only 0.15 cos 50 deg = 96 mm.
    let target = box_mesh([-0.012, -0.012, 0.0], [0.012, 0.012, 0.04]);
    let contact = Point3::new(0.0, 0.0, 0.04);
    let p = 50f64.to_radians();
    let approach = -Vector3::new(p.sin(), 0.0, p.cos());
    let check = |extraction: Extraction| {
        let params = GroundTruthParams { view_sphere_radius_m: env.sphere_radius, extraction, ..Default::default() };
        GroundTruthChecker::new(&caster, &target, ToolModel::default(), params)
            .unwrap()
            .check(&contact, &approach)
            .unwrap()
    };
    let lift = check(Extraction::lift(0.15));
    assert_eq!((lift.approach_blocked, lift.target_blocked), (0, 0), "{lift:?}");
    assert!(lift.extraction_blocked > 0, "{lift:?}");
    let retreat = check(env.extraction());
    assert!(retreat.is_clear(), "{retreat:?}");
}

//! The environments: the tabletop and the counter with its cabinet and back wall.

use avplug::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::Ray;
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

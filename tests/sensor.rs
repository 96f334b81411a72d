use avplug::sensor::{look_at, DepthImage, Intrinsics};
use nalgebra::{Point3, Vector3};

#[test]
fn look_at_has_no_roll_and_points_at_target() {
    let eye = Point3::new(0.6, 0.0, 0.3);
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let z = pose.rotation * Vector3::z();
    assert!((z - (Point3::origin() - eye).normalize()).norm() < 1e-12);
    // Image x (right) stays horizontal: no roll.
    assert!((pose.rotation * Vector3::x()).z.abs() < 1e-12);
    // Image up (-y) has a positive world z component.
    assert!((pose.rotation * -Vector3::y()).z > 0.0);
}

#[test]
fn deprojecting_a_flat_depth_image_gives_the_plane() {
    let k = Intrinsics::default();
    let eye = Point3::new(0.0, 0.0, 0.5);
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let depth = DepthImage { width: k.width, height: k.height, depth: vec![0.5; k.width * k.height] };
    let pts = depth.deproject(&k, &pose, None).unwrap();
    assert_eq!(pts.len(), k.width * k.height);
    assert!(pts.iter().all(|p| p.z.abs() < 1e-6));
}

#[test]
fn nan_depth_is_an_error_naming_the_pixel() {
    let k = Intrinsics { width: 4, height: 2, ..Intrinsics::default() };
    let mut depth = DepthImage { width: 4, height: 2, depth: vec![1.0; 8] };
    depth.depth[5] = f32::NAN;
    let pose = nalgebra::Isometry3::identity();
    let err = depth.deproject(&k, &pose, None).unwrap_err().to_string();
    assert!(err.contains("pixel (1, 1)"), "{err}");
}

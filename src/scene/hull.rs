//! Convex hulls: 3-D (parry's quickhull, behind a panic guard) and 2-D
//! (Andrew's monotone chain), and object footprints on the worksurface.

use nalgebra::{Isometry3, Point2, Point3, UnitQuaternion, Vector3};

use crate::geometry::Polygon;
use crate::{Error, Result};

/// A 3-D convex hull: its vertices and outward (counter-clockwise) triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull3 {
    /// Hull vertices (a subset of the input points).
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// The convex hull of `points`; `name` names the point set in errors. Errors
/// on non-finite points and on point sets that span no volume.
pub fn convex_hull_3d(name: &str, points: &[Point3<f64>]) -> Result<ConvexHull3> {
    let err = |problem: String| Err(Error::Mesh { name: name.into(), problem });
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return err(format!("point {i} is not finite"));
    }
    if points.len() < 4 {
        return err(format!("{} points span no volume (a hull needs 4 or more)", points.len()));
    }
    // parry's hull can panic on degenerate input instead of returning its
    // error; the guard turns that into our error (nothing is shared with it).
    let outcome = std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(points));
    let (vertices, mut triangles) = match outcome {
        Ok(Ok(hull)) => hull,
        Ok(Err(e)) => return err(format!("convex hull failed: {e}")),
        Err(_) => return err("convex hull failed: the points are (nearly) coplanar or degenerate".into()),
    };
    if triangles.len() < 4 {
        return err("the points are coplanar: their convex hull has no volume".into());
    }
    let inside = Point3::from(vertices.iter().fold(Vector3::zeros(), |acc, v| acc + v.coords) / vertices.len() as f64);
    for t in &mut triangles {
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        if (b - a).cross(&(c - a)).dot(&(a - inside)) < 0.0 {
            t.swap(1, 2);
        }
    }
    Ok(ConvexHull3 { vertices, triangles })
}

/// The footprint of an object on the worksurface: the convex hull of
/// `points` (its mesh or hull vertices, object frame) after `pose` (a
/// resting transform) and then a rotation by `yaw` radians about the world
/// z axis, projected to z = 0. Counter-clockwise.
pub fn footprint(points: &[Point3<f64>], pose: &Isometry3<f64>, yaw: f64) -> Result<Polygon> {
    if !yaw.is_finite() {
        return Err(Error::invalid("yaw", format!("{yaw} (must be finite)")));
    }
    let turn = Isometry3::from_parts(Default::default(), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw));
    let placed = turn * pose;
    let projected: Vec<Point2<f64>> = points
        .iter()
        .map(|p| {
            let q = placed * p;
            Point2::new(q.x, q.y)
        })
        .collect();
    crate::geometry::convex_hull(&projected)
}

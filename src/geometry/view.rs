//! Camera states on the view sphere: the paper's `(p, c)` (§III-A).

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::{SphericalAngles, ViewSphere};
use crate::{Error, Result};

/// A camera state: position `p` on the view sphere and focal point `c` on the
/// worksurface (z = 0) where the optical axis meets it. No roll.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Camera position `p`.
    pub position: Point3<f64>,
    /// Focal point `c` (z = 0).
    pub focal_point: Point3<f64>,
}

impl View {
    /// The view at `angles` on `sphere`, looking at `focal_point` (its z is set to 0).
    pub fn on_sphere(sphere: &ViewSphere, angles: SphericalAngles, focal_point: Point3<f64>) -> Self {
        View { position: sphere.point(angles), focal_point: Point3::new(focal_point.x, focal_point.y, 0.0) }
    }

    /// The view at `position` whose optical axis runs along `direction`: the
    /// focal point is where that axis meets z = 0. Errors if the axis does not
    /// descend toward the worksurface.
    pub fn looking_along(position: Point3<f64>, direction: Vector3<f64>) -> Result<Self> {
        crate::error::ensure_finite("view position", position.coords.as_slice())?;
        if direction.z.is_nan() || direction.z >= -1e-9 {
            return Err(Error::invalid(
                "view direction",
                format!("{direction:?} does not point down to the worksurface"),
            ));
        }
        let s = -position.z / direction.z;
        Ok(View { position, focal_point: position + direction * s })
    }

    /// The approach vector `v = c - p` (not normalised).
    pub fn approach(&self) -> Vector3<f64> {
        self.focal_point - self.position
    }

    /// Angles of the camera position on the sphere.
    pub fn angles(&self) -> Result<SphericalAngles> {
        SphericalAngles::of(&self.position.coords)
    }

    /// `T_world_camera` (OpenCV axes), image up toward world +z; at the pole
    /// the outward horizontal direction of the azimuth stands in for +z.
    pub fn pose(&self) -> Result<Isometry3<f64>> {
        let az = self.position.y.atan2(self.position.x);
        let hint = Vector3::new(az.cos(), az.sin(), 0.0);
        crate::geometry::look_at(&self.position, &self.focal_point, &hint)
    }

    /// Straight-line camera displacement to `other`, metres.
    pub fn distance_to(&self, other: &View) -> f64 {
        (self.position - other.position).norm()
    }
}

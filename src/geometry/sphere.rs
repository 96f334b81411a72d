//! The view sphere V (paper §III-A, Fig. 2).
//!
//! Polar angle `t` is measured from +z (t = 0 looks straight down), azimuth `f`
//! from +x toward +y: `p = r (sin t cos f, sin t sin f, cos t)`.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A direction on the sphere in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SphericalAngles {
    /// Polar angle from +z, degrees in [0, 180].
    pub polar_deg: f64,
    /// Azimuth from +x toward +y, degrees in (-180, 180].
    pub azimuth_deg: f64,
}

impl SphericalAngles {
    /// Unit vector for these angles.
    pub fn unit_vector(&self) -> Vector3<f64> {
        let (t, f) = (self.polar_deg.to_radians(), self.azimuth_deg.to_radians());
        Vector3::new(t.sin() * f.cos(), t.sin() * f.sin(), t.cos())
    }

    /// Angles of a non-zero vector.
    pub fn of(v: &Vector3<f64>) -> Result<Self> {
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::invalid("direction", format!("{v:?} has no direction")));
        }
        let polar = (v.z / n).clamp(-1.0, 1.0).acos().to_degrees();
        let azimuth = v.y.atan2(v.x).to_degrees();
        Ok(SphericalAngles { polar_deg: polar, azimuth_deg: azimuth })
    }
}

/// The sphere of camera positions, centred on the worksurface origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewSphere {
    /// Radius in metres.
    pub radius: f64,
}

impl ViewSphere {
    /// A sphere of positive finite radius.
    pub fn new(radius: f64) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::invalid("view sphere radius", format!("{radius} must be positive and finite")));
        }
        Ok(ViewSphere { radius })
    }

    /// The point of the sphere at `angles`.
    pub fn point(&self, angles: SphericalAngles) -> Point3<f64> {
        Point3::from(angles.unit_vector() * self.radius)
    }

    /// Where the ray `origin + s * dir` (s > 0) leaves the sphere, for an
    /// origin inside it. `None` when the origin is outside or `dir` is zero.
    pub fn exit_point(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<(Point3<f64>, f64)> {
        let n = dir.norm();
        if !(n > 0.0) {
            return None;
        }
        let d = dir / n;
        let o = origin.coords;
        let b = o.dot(&d);
        let c = o.norm_squared() - self.radius * self.radius;
        if c > 0.0 {
            return None;
        }
        let s = -b + (b * b - c).sqrt();
        Some((origin + d * s, s))
    }
}

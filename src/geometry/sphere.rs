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
        if n.is_nan() || n <= 0.0 {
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

/// The allowed slice of the view sphere (paper §V-B): a closed range of polar
/// angles and of azimuths, in degrees. Scene files carry these as data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewBounds {
    /// `[min, max]` polar angle from +z, degrees, within [0, 180].
    pub polar_deg: [f64; 2],
    /// `[min, max]` azimuth, degrees, within [-180, 180].
    pub azimuth_deg: [f64; 2],
}

impl ViewBounds {
    /// The paper's tabletop: polar [0, 85], azimuth [-90, 90].
    pub const TABLETOP: ViewBounds = ViewBounds { polar_deg: [0.0, 85.0], azimuth_deg: [-90.0, 90.0] };
    /// The paper's counter under a cabinet: polar [55, 85], azimuth [-90, 90].
    pub const COUNTER: ViewBounds = ViewBounds { polar_deg: [55.0, 85.0], azimuth_deg: [-90.0, 90.0] };
    /// A shelf bay open toward +x (avplug's, the paper has no shelf): polar
    /// [60, 90], azimuth [-40, 40]. Camera heights stay between the bay's
    /// floor and its board above (0.33 m at the 0.6 m sphere); beyond 45 deg
    /// of azimuth the line of sight to the bay's centre runs into a side
    /// wall, and 40 deg leaves 28 mm to the wall's front edge
    /// (`scene::environment`, docs/conventions.md §1).
    pub const SHELF: ViewBounds = ViewBounds { polar_deg: [60.0, 90.0], azimuth_deg: [-40.0, 40.0] };
    /// The paper's physical robot: polar [45, 75], azimuth [-45, 45].
    pub const ROBOT: ViewBounds = ViewBounds { polar_deg: [45.0, 75.0], azimuth_deg: [-45.0, 45.0] };

    /// Checks ordering and ranges.
    pub fn validate(&self) -> Result<()> {
        crate::error::ensure_finite(
            "view bounds",
            &[self.polar_deg[0], self.polar_deg[1], self.azimuth_deg[0], self.azimuth_deg[1]],
        )?;
        let [t0, t1] = self.polar_deg;
        let [f0, f1] = self.azimuth_deg;
        if !(0.0..=180.0).contains(&t0) || !(0.0..=180.0).contains(&t1) || t0 > t1 {
            return Err(Error::invalid(
                "view bounds",
                format!("polar range [{t0}, {t1}] must be ordered within [0, 180]"),
            ));
        }
        if !(-180.0..=180.0).contains(&f0) || !(-180.0..=180.0).contains(&f1) || f0 > f1 {
            return Err(Error::invalid(
                "view bounds",
                format!("azimuth range [{f0}, {f1}] must be ordered within [-180, 180]"),
            ));
        }
        Ok(())
    }

    /// True when the direction from the origin toward `angles` is allowed
    /// (with a small tolerance for rounding). A polar angle of 0 is allowed
    /// whatever the azimuth: all azimuths meet at the pole.
    pub fn contains(&self, angles: SphericalAngles) -> bool {
        const EPS: f64 = 1e-9;
        let polar_ok = angles.polar_deg >= self.polar_deg[0] - EPS && angles.polar_deg <= self.polar_deg[1] + EPS;
        let pole = angles.polar_deg.abs() < EPS;
        let az_ok = angles.azimuth_deg >= self.azimuth_deg[0] - EPS && angles.azimuth_deg <= self.azimuth_deg[1] + EPS;
        polar_ok && (az_ok || pole)
    }

    /// The regular grid of views with spacing `step_deg` in both angles,
    /// as rows of increasing polar angle, each row of increasing azimuth. The
    /// pole (polar 0), where azimuths coincide, is a single view.
    pub fn grid(&self, step_deg: f64) -> Result<Vec<Vec<SphericalAngles>>> {
        self.validate()?;
        if !(step_deg.is_finite() && step_deg > 0.0) {
            return Err(Error::invalid("grid step", format!("{step_deg} deg must be positive")));
        }
        let steps = |lo: f64, hi: f64| ((hi - lo) / step_deg + 1e-9).floor() as usize + 1;
        let mut rows = Vec::new();
        for i in 0..steps(self.polar_deg[0], self.polar_deg[1]) {
            let polar = self.polar_deg[0] + i as f64 * step_deg;
            let row: Vec<SphericalAngles> = if polar.abs() < 1e-9 {
                vec![SphericalAngles { polar_deg: 0.0, azimuth_deg: 0.0 }]
            } else {
                (0..steps(self.azimuth_deg[0], self.azimuth_deg[1]))
                    .map(|j| SphericalAngles {
                        polar_deg: polar,
                        azimuth_deg: self.azimuth_deg[0] + j as f64 * step_deg,
                    })
                    .collect()
            };
            rows.push(row);
        }
        Ok(rows)
    }
}

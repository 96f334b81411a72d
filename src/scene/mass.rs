//! Mass, centre of mass and inertia of closed meshes of uniform density.
//!
//! Each triangle and a reference point span a tetrahedron whose signed volume,
//! first and second moments add up to those of the enclosed solid (the
//! divergence theorem), so the result is exact for the polyhedron.

use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::TriangleMesh;
use crate::scene::mesh_io::check_closed;
use crate::{Error, Result};

/// Mass properties of a solid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Enclosed volume, m^3.
    pub volume: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, in the mesh frame, m.
    pub center_of_mass: Point3<f64>,
    /// Inertia tensor about the centre of mass, axes of the mesh frame, kg m^2.
    pub inertia: Matrix3<f64>,
}

impl MassProperties {
    /// Mass properties of the closed mesh `mesh` (checked with
    /// [`check_closed`]; `name` names it in errors) with uniform `density` in
    /// kg/m^3.
    pub fn of_mesh(name: &str, mesh: &TriangleMesh, density: f64) -> Result<Self> {
        if !(density.is_finite() && density > 0.0) {
            return Err(Error::invalid("density", format!("{density} kg/m^3 (must be finite and positive)")));
        }
        check_closed(name, mesh)?;
        Ok(Self::of_closed_mesh(mesh, density))
    }

    /// As [`MassProperties::of_mesh`] for a mesh already known to be closed.
    pub(crate) fn of_closed_mesh(mesh: &TriangleMesh, density: f64) -> Self {
        // Moments about a point near the mesh keep the sums well conditioned.
        let (lo, hi) = mesh.bounds();
        let reference = nalgebra::center(&lo, &hi);
        let mut six_volume = 0.0;
        let mut first = Vector3::zeros(); // 24 * integral of x dV
        let mut second = Matrix3::zeros(); // 120 * integral of x x^T dV
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|k| mesh.vertices[k as usize] - reference);
            let det = a.dot(&b.cross(&c));
            let sum = a + b + c;
            six_volume += det;
            first += det * sum;
            second += det * (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose());
        }
        let volume = six_volume / 6.0;
        let centroid = first / (4.0 * six_volume);
        let mass = density * volume;
        // Second moment about the reference, then shifted to the centroid.
        let covariance = density * second / 120.0 - mass * centroid * centroid.transpose();
        let inertia = Matrix3::identity() * covariance.trace() - covariance;
        MassProperties { volume, mass, center_of_mass: reference + centroid, inertia }
    }

    /// The combined properties of several solids that touch but do not overlap.
    pub fn combine(parts: &[MassProperties]) -> Result<Self> {
        let mass: f64 = parts.iter().map(|p| p.mass).sum();
        if !(mass > 0.0) {
            return Err(Error::invalid("mass properties", "nothing to combine (zero total mass)"));
        }
        let volume = parts.iter().map(|p| p.volume).sum();
        let com = parts.iter().fold(Vector3::zeros(), |acc, p| acc + p.mass * p.center_of_mass.coords) / mass;
        // Parallel-axis theorem for each part's offset from the common centre.
        let inertia = parts.iter().fold(Matrix3::zeros(), |acc, p| {
            let d = p.center_of_mass.coords - com;
            acc + p.inertia + p.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
        });
        Ok(MassProperties { volume, mass, center_of_mass: Point3::from(com), inertia })
    }
}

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

/// Which solid an object's mass properties come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassSolid {
    /// The mesh is closed (one or more disjoint shells, cavities allowed):
    /// the enclosed volume, exact for the polyhedron.
    #[default]
    ClosedMesh,
    /// Several closed bodies that overlap (convex decompositions, models
    /// assembled from parts): their union, integrated over a grid of
    /// vertical columns ([`UNION_COLUMNS`] per side).
    UnionOfBodies,
    /// An open or non-manifold surface: the convex hull of its vertices,
    /// filled (an open cup counts as full).
    ConvexHull,
}

impl MassSolid {
    /// How the solid is described in tables and logs.
    pub fn describe(self) -> &'static str {
        match self {
            MassSolid::ClosedMesh => "closed mesh",
            MassSolid::UnionOfBodies => "union of closed bodies",
            MassSolid::ConvexHull => "convex hull",
        }
    }
}

/// Columns per side of the grid [`MassProperties::of_union`] integrates on.
pub const UNION_COLUMNS: usize = 128;

impl MassProperties {
    /// Mass properties of the union of closed, outward-facing `bodies` (they
    /// may overlap) with uniform `density`: each of `columns` x `columns`
    /// vertical lines over their bounding box is cut by every body into
    /// inside intervals, the intervals are united, and volume and moments
    /// are integrated along them exactly in z and by the midpoint rule in x
    /// and y (error falls with the square of the column spacing).
    pub fn of_union(name: &str, bodies: &[TriangleMesh], density: f64, columns: usize) -> Result<Self> {
        use crate::render::bvh::MeshRayCaster;
        use crate::render::Ray;
        if !(density.is_finite() && density > 0.0) {
            return Err(Error::invalid("density", format!("{density} kg/m^3 (must be finite and positive)")));
        }
        let columns = columns.max(2);
        let mut all = TriangleMesh::default();
        for b in bodies {
            all.append(b);
        }
        all.validate(name)?;
        let (lo, hi) = all.bounds();
        let casters = bodies.iter().map(|b| MeshRayCaster::new(std::slice::from_ref(b))).collect::<Result<Vec<_>>>()?;
        let (dx, dy) = ((hi.x - lo.x) / columns as f64, (hi.y - lo.y) / columns as f64);
        let height = hi.z - lo.z;
        let start = lo.z - 0.01 * height - 1e-6;
        let reach = 1.02 * height + 2e-6;
        let epsilon = 1e-9 * (hi - lo).norm();
        let cell = dx * dy;
        let (mut volume, mut first, mut second) = (0.0, Vector3::zeros(), Matrix3::zeros());
        let mut intervals: Vec<(f64, f64)> = Vec::new();
        for i in 0..columns {
            for j in 0..columns {
                // Off-centre by an irrational fraction: columns avoid the edges
                // and vertices of axis-aligned meshes.
                let x = lo.x + (i as f64 + 0.5 + 0.013_71) * dx;
                let y = lo.y + (j as f64 + 0.5 - 0.011_29) * dy;
                intervals.clear();
                for caster in &casters {
                    let mut t = 0.0;
                    let mut depth = 0i32;
                    let mut entered = 0.0;
                    while let Some(hit) = caster.intersect_one(&Ray {
                        origin: Point3::new(x, y, start),
                        direction: Vector3::z(),
                        t_near: t,
                        t_far: reach,
                    }) {
                        t = hit.distance + epsilon;
                        if hit.normal.z < 0.0 {
                            if depth == 0 {
                                entered = hit.distance;
                            }
                            depth += 1;
                        } else if depth > 0 {
                            depth -= 1;
                            if depth == 0 {
                                intervals.push((start + entered, start + hit.distance));
                            }
                        }
                    }
                }
                intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut merged: Option<(f64, f64)> = None;
                let mut add = |(z0, z1): (f64, f64)| {
                    let length = z1 - z0;
                    volume += cell * length;
                    let zm = 0.5 * (z0 + z1) * length; // integral of z dz
                    let zz = (z1.powi(3) - z0.powi(3)) / 3.0; // integral of z^2 dz
                    first += cell * Vector3::new(x * length, y * length, zm);
                    second += cell
                        * Matrix3::new(
                            (x * x + dx * dx / 12.0) * length,
                            x * y * length,
                            x * zm,
                            x * y * length,
                            (y * y + dy * dy / 12.0) * length,
                            y * zm,
                            x * zm,
                            y * zm,
                            zz,
                        );
                };
                for &(z0, z1) in &intervals {
                    merged = match merged {
                        Some((a, b)) if z0 <= b => Some((a, b.max(z1))),
                        Some(done) => {
                            add(done);
                            Some((z0, z1))
                        }
                        None => Some((z0, z1)),
                    };
                }
                if let Some(done) = merged {
                    add(done);
                }
            }
        }
        if volume.is_nan() || volume <= 0.0 {
            return Err(Error::Mesh { name: name.into(), problem: "its closed bodies enclose no volume".into() });
        }
        let centroid = first / volume;
        let mass = density * volume;
        let covariance = density * second - mass * centroid * centroid.transpose();
        let inertia = Matrix3::identity() * covariance.trace() - covariance;
        Ok(MassProperties { volume, mass, center_of_mass: Point3::from(centroid), inertia })
    }
}

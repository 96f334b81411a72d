//! Indexed triangle meshes, shared by the renderer, the scene and the grasp model.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// An indexed triangle mesh in metres.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<Point3<f64>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// A mesh from parts, checking that it is non-empty, finite and that every
    /// index is in range. `name` names the mesh in errors.
    pub fn new(name: &str, vertices: Vec<Point3<f64>>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        let mesh = TriangleMesh { vertices, triangles };
        mesh.validate(name)?;
        Ok(mesh)
    }

    /// Checks non-emptiness, finite vertices and index range.
    pub fn validate(&self, name: &str) -> Result<()> {
        let err = |problem: String| Err(Error::Mesh { name: name.to_string(), problem });
        if self.vertices.is_empty() || self.triangles.is_empty() {
            return err("mesh is empty".into());
        }
        if let Some(i) = self.vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return err(format!("vertex {i} is not finite: {:?}", self.vertices[i]));
        }
        let n = self.vertices.len() as u32;
        if let Some(i) = self.triangles.iter().position(|t| t.iter().any(|&k| k >= n)) {
            return err(format!("triangle {i} indexes past the {n} vertices: {:?}", self.triangles[i]));
        }
        Ok(())
    }

    /// This mesh with every vertex moved by `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> TriangleMesh {
        TriangleMesh { vertices: self.vertices.iter().map(|v| pose * v).collect(), triangles: self.triangles.clone() }
    }

    /// Lower and upper corners of the axis-aligned bounding box.
    pub fn bounds(&self) -> (Point3<f64>, Point3<f64>) {
        let mut lo = Point3::from([f64::INFINITY; 3]);
        let mut hi = Point3::from([f64::NEG_INFINITY; 3]);
        for v in &self.vertices {
            for i in 0..3 {
                lo[i] = lo[i].min(v[i]);
                hi[i] = hi[i].max(v[i]);
            }
        }
        (lo, hi)
    }
    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.triangles.iter().map(|t| self.triangle_area(t)).sum()
    }

    /// Area of one triangle of this mesh.
    pub fn triangle_area(&self, t: &[u32; 3]) -> f64 {
        let [a, b, c] = t.map(|k| self.vertices[k as usize]);
        (b - a).cross(&(c - a)).norm() / 2.0
    }

    /// Signed enclosed volume (divergence theorem): positive for a closed mesh
    /// whose triangles are counter-clockwise seen from outside.
    pub fn signed_volume(&self) -> f64 {
        let origin = self.vertices.first().map_or(Point3::origin(), |v| *v);
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.vertices[k as usize] - origin);
                a.dot(&b.cross(&c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// True when every edge is shared by exactly two triangles that use it in
    /// opposite directions (closed, consistently oriented surface).
    pub fn is_watertight(&self) -> bool {
        let mut directed = std::collections::HashMap::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            for i in 0..3 {
                *directed.entry((t[i], t[(i + 1) % 3])).or_insert(0u32) += 1;
            }
        }
        directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
    }

    /// Appends `other`'s vertices and triangles (a separate shell of this mesh).
    pub fn append(&mut self, other: &TriangleMesh) {
        let offset = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|k| k + offset)));
    }
}

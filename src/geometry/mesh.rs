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
}

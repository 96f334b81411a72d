//! Rigid transforms as row-major 4x4 rows, the form scene files and
//! `camera.json` store them in.

use crate::{Error, Result};

/// Checks that a row-major 4x4 is a finite rigid transform.
pub fn check_rigid(m: &[[f64; 4]; 4]) -> Result<()> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    crate::error::ensure_finite("transform", &flat)?;
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(Error::invalid("transform", format!("last row {:?} must be [0, 0, 0, 1]", m[3])));
    }
    let r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let err = (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max();
    if err > 1e-6 || r.determinant() < 0.0 {
        return Err(Error::invalid(
            "transform",
            format!("rotation part is not a rotation (|R^T R - I| = {err:.2e}, det = {:.3})", r.determinant()),
        ));
    }
    Ok(())
}

/// The rigid transform of a checked row-major 4x4.
pub fn isometry_of_rows(m: &[[f64; 4]; 4]) -> nalgebra::Isometry3<f64> {
    let r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let rotation = nalgebra::UnitQuaternion::from_matrix(&r);
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(m[0][3], m[1][3], m[2][3]), rotation)
}

/// Row-major 4x4 of an isometry.
pub fn rows_of_isometry(pose: &nalgebra::Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

//! Rigid transforms: camera poses looking at a point, and row-major 4x4
//! rows, the form scene files and `camera.json` store them in.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::{Error, Result};

/// The camera pose looking from `eye` at `target` with no roll: image "up"
/// (-y) is world +z projected into the image. When the view is vertical,
/// `up_hint` (a horizontal direction) stands in for +z.
pub fn look_at(eye: &Point3<f64>, target: &Point3<f64>, up_hint: &Vector3<f64>) -> Result<Isometry3<f64>> {
    crate::error::ensure_finite("camera eye", eye.coords.as_slice())?;
    crate::error::ensure_finite("camera target", target.coords.as_slice())?;
    let forward = target - eye;
    let len = forward.norm();
    if len < 1e-9 {
        return Err(Error::invalid("camera pose", "eye and target coincide"));
    }
    let z = forward / len;
    let mut x = z.cross(&Vector3::z());
    if x.norm() < 1e-9 {
        x = z.cross(up_hint);
        if x.norm() < 1e-9 {
            return Err(Error::invalid("camera pose", "view is vertical and the up hint is parallel to it"));
        }
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&rot)))
}

/// How far a rotation block may be from orthonormal (`max |R^T R - I|`)
/// and still be taken as a rotation, re-orthonormalised to the nearest one.
/// Poses printed to six digits or accumulated by a tracker are off by
/// 1e-6 to 1e-4; beyond 1 % (tf2 refuses quaternions whose squared norm is
/// that far from 1) the matrix holds a scale or shear, or rows in the
/// wrong order, and is refused.
pub const ROTATION_TOLERANCE: f64 = 1e-2;

/// Deviation below which a rotation is taken as orthonormal as written (a
/// matrix printed to six digits is off by up to a few 1e-6).
pub const ORTHONORMAL_AS_WRITTEN: f64 = 1e-5;

/// Checks that a row-major 4x4 is a finite rigid transform within
/// [`ROTATION_TOLERANCE`]; returns its rotation block's deviation from
/// orthonormal, `max |R^T R - I|` ([`isometry_of_rows`] takes the nearest
/// rotation).
pub fn check_rigid(m: &[[f64; 4]; 4]) -> Result<f64> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    crate::error::ensure_finite("transform", &flat)?;
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(Error::invalid("transform", format!("last row {:?} must be [0, 0, 0, 1]", m[3])));
    }
    let r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let err = (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max();
    if err > ROTATION_TOLERANCE || r.determinant() <= 0.0 {
        return Err(Error::invalid(
            "transform",
            format!(
                "rotation part is not a rotation (|R^T R - I| = {err:.2e}, det = {:.3}; rotations up to {ROTATION_TOLERANCE:.0e} off are re-orthonormalised)",
                r.determinant()
            ),
        ));
    }
    Ok(err)
}

/// The sentence that reports a re-orthonormalised rotation of `what`, when
/// its deviation `err` was more than rounding.
pub fn reorthonormalised(what: &str, err: f64) -> Option<String> {
    (err > ORTHONORMAL_AS_WRITTEN).then(|| {
        format!("{what}'s rotation re-orthonormalised (|R^T R - I| = {err:.2e}, within {ROTATION_TOLERANCE:.0e})")
    })
}

/// The rigid transform of a checked row-major 4x4 ([`check_rigid`]): its
/// rotation block's nearest rotation.
pub fn isometry_of_rows(m: &[[f64; 4]; 4]) -> nalgebra::Isometry3<f64> {
    let mut r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    if (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max() > ORTHONORMAL_AS_WRITTEN {
        // The nearest rotation (polar decomposition): U V^T of the SVD.
        let svd = r.svd(true, true);
        if let (Some(u), Some(v_t)) = (svd.u, svd.v_t) {
            r = u * v_t;
        }
    }
    // Shepperd's closed form, exact for any angle; the iterative
    // `from_matrix` starts from the identity and stalls near half turns
    // (an upside-down object came back tilted by a milliradian). The guess
    // is then polished against rounding in the written matrix.
    let guess = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
    let polished = nalgebra::Rotation3::from_matrix_eps(&r, 1e-15, 100, guess.to_rotation_matrix());
    let rotation = nalgebra::UnitQuaternion::from_rotation_matrix(&polished);
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(m[0][3], m[1][3], m[2][3]), rotation)
}

/// Row-major 4x4 of an isometry.
pub fn rows_of_isometry(pose: &nalgebra::Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

//! scratch
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
/// g
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuctionGrasp {
    /// c
    pub contact: Point3<f64>,
    /// a
    pub approach: Vector3<f64>,
    /// q
    pub quality: f64,
}

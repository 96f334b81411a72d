//! Placing the worksurface in a recording. The planner's world has its
//! origin at the worksurface's centre with z up (docs/conventions.md); a
//! real recording's world is wherever its calibration put it (a robot's
//! base, a motion-capture origin, a tracker's first camera). With
//! [`WorksurfacePlacement::Fit`] the worksurface is found in the first
//! frame instead: the dominant plane facing the camera, below the target
//! when the target is visible (RANSAC on the frame's points, refined by a
//! least-squares fit of its inliers), centred on the target when it is
//! visible and where the optical axis meets the plane when it is not, its x
//! axis towards the camera (so the first view lies at azimuth 0).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::pose::rows_of_isometry;
use crate::sensor::Frame;
use crate::{Error, Result};

crate::named::named_enum! {
    "worksurface placement";
    /// Where the planner's worksurface lies in a recording.
    #[derive(Default)]
    pub enum WorksurfacePlacement {
        /// At the recording's world origin, z up (its poses are in the
        /// planner's world already).
        #[default]
        Given = "given",
        /// Fitted to the first frame's support plane ([`fit_worksurface`]).
        Fit = "fit",
    }
}

/// How the support plane is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneFitParams {
    /// Points closer to a plane than this are its inliers, metres.
    pub inlier_m: f64,
    /// RANSAC hypotheses.
    pub iterations: usize,
    /// Points the fit samples at most (the depth image is strided to them).
    pub max_points: usize,
}

impl Default for PlaneFitParams {
    /// 1 cm inliers (a structured-light or stereo sensor's noise at a metre
    /// or two is a few millimetres), 300 hypotheses (for a plane holding a
    /// fifth of the points, the chance that none of them draws three of its
    /// inliers is below 1e-3), 20,000 points.
    fn default() -> Self {
        PlaneFitParams { inlier_m: 0.01, iterations: 300, max_points: 20_000 }
    }
}

/// Where the fitted worksurface's centre was put.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitCentre {
    /// Below the visible target's centroid.
    Target,
    /// Where the camera's optical axis meets the plane (no target visible).
    OpticalAxis,
    /// At the inliers' centroid (the axis does not meet the plane ahead).
    Inliers,
}

/// A fitted worksurface, reported in plans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorksurfaceFit {
    /// The planner's world (worksurface centre, z up) in the recording's
    /// world frame, 4x4 row-major: a point `p_world` of the plan is
    /// `T_recording_world * p_world` in the recording's frame.
    #[serde(rename = "T_recording_world")]
    pub t_recording_world: [[f64; 4]; 4],
    /// The plane's upward normal in the recording's frame.
    pub normal: [f64; 3],
    /// Where the centre was put.
    pub centred_on: FitCentre,
    /// Points the fit sampled.
    pub points: usize,
    /// Of them, within the inlier distance of the plane.
    pub inliers: usize,
    /// RMS distance of the inliers from the plane, metres.
    pub rms_m: f64,
    /// The first camera's distance from the centre, metres.
    pub camera_distance_m: f64,
}

impl WorksurfaceFit {
    /// `T_recording_world`.
    pub fn recording_from_world(&self) -> Isometry3<f64> {
        crate::geometry::pose::isometry_of_rows(&self.t_recording_world)
    }
}

/// The plane `n . p = d` (unit `n`).
#[derive(Debug, Clone, Copy)]
struct Plane {
    normal: Vector3<f64>,
    offset: f64,
}

impl Plane {
    fn height(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    fn through(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, camera: &Point3<f64>) -> Option<Plane> {
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        if len.is_nan() || len <= 1e-12 {
            return None;
        }
        let mut normal = n / len;
        if normal.dot(&(camera - a)) < 0.0 {
            normal = -normal;
        }
        Some(Plane { normal, offset: normal.dot(&a.coords) })
    }

    /// The least-squares plane of `points`, its normal on `camera`'s side.
    fn fitted(points: &[Point3<f64>], camera: &Point3<f64>) -> Option<Plane> {
        if points.len() < 3 {
            return None;
        }
        let n = points.len() as f64;
        let centroid = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
        let covariance = points.iter().fold(Matrix3::zeros(), |a, p| {
            let d = p.coords - centroid;
            a + d * d.transpose()
        }) / n;
        let eigen = SymmetricEigen::new(covariance);
        let k = eigen.eigenvalues.imin();
        let mut normal: Vector3<f64> = eigen.eigenvectors.column(k).into_owned();
        if normal.dot(&(camera.coords - centroid)) < 0.0 {
            normal = -normal;
        }
        Some(Plane { normal, offset: normal.dot(&centroid) })
    }
}

/// Fits the worksurface to `frame` (in the recording's world frame) as the
/// module describes; `seed` seeds the RANSAC draws. Errors when the frame
/// has too few returns or no plane faces the camera.
pub fn fit_worksurface(frame: &Frame, params: &PlaneFitParams, seed: u64) -> Result<WorksurfaceFit> {
    let fail = |problem: String| {
        Error::invalid(
            "worksurface fit",
            format!("{problem}; place the worksurface yourself (--worksurface given, with poses whose origin is the worksurface centre, z up)"),
        )
    };
    let pixels = frame.depth.width * frame.depth.height;
    let stride = ((pixels as f64 / params.max_points.max(1) as f64).sqrt().ceil() as usize).max(1);
    let points = frame.depth.deproject_strided(&frame.intrinsics, &frame.world_from_camera, None, stride)?;
    let mut target = frame.target_points()?;
    if target.len() > params.max_points {
        let step = target.len().div_ceil(params.max_points);
        target = target.into_iter().step_by(step).collect();
    }
    if points.len() < 50 {
        return Err(fail(format!("the first frame has {} returns to fit a plane to", points.len())));
    }
    let camera = Point3::from(frame.world_from_camera.translation.vector);
    let below_target = |plane: &Plane| {
        if target.is_empty() {
            return true;
        }
        let above = target.iter().filter(|p| plane.height(p) > -params.inlier_m).count();
        5 * above >= 4 * target.len()
    };
    let faces_camera = |plane: &Plane| plane.height(&camera) > 5.0 * params.inlier_m;
    let inliers_of = |plane: &Plane| points.iter().filter(|p| plane.height(p).abs() <= params.inlier_m).count();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..params.iterations {
        let [a, b, c] = [0; 3].map(|_| points[rng.random_range(0..points.len())]);
        let Some(plane) = Plane::through(&a, &b, &c, &camera) else { continue };
        if !faces_camera(&plane) || !below_target(&plane) {
            continue;
        }
        let count = inliers_of(&plane);
        if best.is_none_or(|(n, _)| count > n) {
            best = Some((count, plane));
        }
    }
    let Some((_, rough)) = best else {
        return Err(fail(format!(
            "no plane of the first frame's {} sampled points faces the camera{}",
            points.len(),
            if target.is_empty() { "" } else { " below the target" }
        )));
    };
    let inlier_points: Vec<Point3<f64>> =
        points.iter().copied().filter(|p| rough.height(p).abs() <= params.inlier_m).collect();
    let plane = Plane::fitted(&inlier_points, &camera).filter(|p| faces_camera(p)).unwrap_or(rough);
    let inliers: Vec<f64> = points.iter().map(|p| plane.height(p)).filter(|h| h.abs() <= params.inlier_m).collect();
    let rms_m = (inliers.iter().map(|h| h * h).sum::<f64>() / inliers.len().max(1) as f64).sqrt();
    let project = |p: Point3<f64>| p - plane.normal * plane.height(&p);
    let (centre, centred_on) = if !target.is_empty() {
        let c = target.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / target.len() as f64;
        (project(Point3::from(c)), FitCentre::Target)
    } else {
        let axis = frame.world_from_camera.rotation * Vector3::z();
        let along = -plane.height(&camera) / plane.normal.dot(&axis);
        if along.is_finite() && along > 0.0 {
            (camera + axis * along, FitCentre::OpticalAxis)
        } else {
            let c = inlier_points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / inlier_points.len() as f64;
            (project(Point3::from(c)), FitCentre::Inliers)
        }
    };
    let z = plane.normal;
    let towards_camera = camera - centre;
    let mut x = towards_camera - z * towards_camera.dot(&z);
    if x.norm() < 1e-6 {
        // A camera straight above: the image's up direction stands in.
        let up = frame.world_from_camera.rotation * -Vector3::y();
        x = up - z * up.dot(&z);
    }
    if x.norm() < 1e-9 {
        return Err(fail("the camera's axes are degenerate against the plane".into()));
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let rotation =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])));
    let recording_from_world = Isometry3::from_parts(Translation3::from(centre.coords), rotation);
    Ok(WorksurfaceFit {
        t_recording_world: rows_of_isometry(&recording_from_world),
        normal: [z.x, z.y, z.z],
        centred_on,
        points: points.len(),
        inliers: inliers.len(),
        rms_m,
        camera_distance_m: towards_camera.norm(),
    })
}

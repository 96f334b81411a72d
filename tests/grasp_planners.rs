//! Known-answer tests of the oracle and depth-image grasp planners, the tool
//! model and its ground-truth and predicted collision checks, and the
//! `grasps` / `quality-map` commands.

use avplug::geometry::look_at;
use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::{
    oracle_grasps, plan_depth_grasps, CheckTally, DepthPlannerParams, Extraction, ExtractionKind, GroundTruthChecker,
    GroundTruthParams, OracleParams, PointCloudCheckParams, PointCloudChecker, SuctionCup, SuctionGrasp, ToolModel,
};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::{RayCaster, RenderedFrame};
use avplug::sensor::{DepthImage, Intrinsics};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::support::block;
#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok};

// ---------------------------------------------------------------- shapes

/// The worksurface: a 1 m slab whose top is z = 0.
fn table() -> TriangleMesh {
    block([-0.5, -0.5, -0.02], [0.5, 0.5, 0.0])
}

fn top_down_camera(x: f64, y: f64, height: f64) -> Isometry3<f64> {
    look_at(&Point3::new(x, y, height), &Point3::new(x, y, 0.0), &Vector3::x()).unwrap()
}

fn grasp(c: [f64; 3], a: [f64; 3], q: f64) -> SuctionGrasp {
    SuctionGrasp { contact: Point3::from(c), approach: Vector3::from(a).normalize(), quality: q }
}

// ---------------------------------------------------------------- oracle

/// A 40 mm cube (object frame centred at its middle) on the table, half of
/// its top hidden under a plate, seen from 0.6 m straight above.
fn oracle_scene() -> (Isometry3<f64>, RenderedFrame, Intrinsics, Isometry3<f64>) {
    let pose = Isometry3::translation(0.0, 0.0, 0.02);
    let target = block([-0.02; 3], [0.02; 3]).transformed(&pose);
    // The plate at z = 0.1 covers x > 5 mm there: from z = 0.6 it hides the
    // top face (z = 0.04) beyond x = 5 * 0.56 / 0.5 = 5.6 mm.
    let plate = block([0.005, -0.1, 0.1], [0.2, 0.1, 0.105]);
    let caster = MeshRayCaster::new(&[target, table(), plate]).unwrap();
    let intrinsics = Intrinsics::default();
    let camera = top_down_camera(0.0, 0.0, 0.6);
    let frame = caster.render(&intrinsics, &camera).unwrap();
    (pose, frame, intrinsics, camera)
}

#[test]
fn oracle_returns_the_visible_grasps_aligned_with_the_optical_axis_best_first() {
    let (pose, frame, intrinsics, camera) = oracle_scene();
    let tilt = |deg: f64| [deg.to_radians().sin(), 0.0, -deg.to_radians().cos()];
    let grasps = vec![
        grasp([-0.015, 0.0, 0.02], [0.0, 0.0, -1.0], 0.5),  // 0 visible
        grasp([-0.005, 0.01, 0.02], [0.0, 0.0, -1.0], 0.9), // 1 visible
        grasp([0.010, 0.0, 0.02], [0.0, 0.0, -1.0], 0.95),  // 2 under the plate
        grasp([0.015, -0.01, 0.02], [0.0, 0.0, -1.0], 0.8), // 3 under the plate
        grasp([0.02, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.0),     // 4 side face: 90 deg off axis
        grasp([0.0, 0.0, -0.02], [0.0, 0.0, 1.0], 1.0),     // 5 bottom: hidden and reversed
        grasp([-0.01, -0.01, 0.02], tilt(10.0), 0.7),       // 6 visible, 10 deg: inside a 15 deg cone
        grasp([-0.01, 0.01, 0.02], tilt(20.0), 0.99),       // 7 visible, 20 deg: outside a 15 deg cone
        grasp([-0.01, 0.0, 0.03], [0.0, 0.0, -1.0], 0.6),   // 8 floats 10 mm above its pixel
    ];
    let narrow = OracleParams { cone_deg: 15.0, ..OracleParams::default() };
    let out = oracle_grasps(&grasps, &pose, &frame, 0, &intrinsics, &camera, &narrow).unwrap();
    let ids: Vec<usize> = out.iter().map(|g| g.index).collect();
    assert_eq!(ids, vec![1, 6, 0]);
    let g = &out[0];
    assert!((g.grasp.contact - Point3::new(-0.005, 0.01, 0.04)).norm() < 1e-12);
    assert!((g.grasp.approach - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    assert_eq!(g.grasp.quality, 0.9);
    assert!(g.axis_angle_deg < 1e-6 && (out[1].axis_angle_deg - 10.0).abs() < 1e-9);
    // The contact at (-5 mm, 10 mm) lies 11.2 mm off the axis, 0.56 m away:
    // 525 * 0.0112 / 0.56 px from the principal point.
    let (u, v) = (g.pixel[0] as f64, g.pixel[1] as f64);
    let r = ((u - 319.5).powi(2) + (v - 239.5).powi(2)).sqrt();
    assert!((r - 525.0 * (0.005f64.powi(2) + 0.01f64.powi(2)).sqrt() / 0.56).abs() < 1.0, "pixel {u} {v}");
    // A wider cone (the default 60 deg) admits the 20 deg grasp, never the
    // 90 deg side face; a looser depth tolerance the floating one.
    let wide = OracleParams::default();
    let ids: Vec<usize> = oracle_grasps(&grasps, &pose, &frame, 0, &intrinsics, &camera, &wide)
        .unwrap()
        .iter()
        .map(|g| g.index)
        .collect();
    assert_eq!(ids, vec![7, 1, 6, 0]);
    let loose = OracleParams { depth_tolerance_m: 0.02, ..narrow };
    let out = oracle_grasps(&grasps, &pose, &frame, 0, &intrinsics, &camera, &loose).unwrap();
    assert!(out.iter().any(|g| g.index == 8));
    // The wrong id sees nothing.
    assert!(oracle_grasps(&grasps, &pose, &frame, 1, &intrinsics, &camera, &OracleParams::default())
        .unwrap()
        .is_empty());
}

#[test]
fn oracle_rejects_mismatched_frames_and_bad_parameters() {
    let (pose, frame, intrinsics, camera) = oracle_scene();
    let grasps = vec![grasp([0.0, 0.0, 0.02], [0.0, 0.0, -1.0], 1.0)];
    let small = Intrinsics { width: 320, ..intrinsics };
    assert!(oracle_grasps(&grasps, &pose, &frame, 0, &small, &camera, &OracleParams::default()).is_err());
    let mut short = frame.clone();
    short.ids.pop();
    assert!(oracle_grasps(&grasps, &pose, &short, 0, &intrinsics, &camera, &OracleParams::default()).is_err());
    for bad in [
        OracleParams { cone_deg: f64::NAN, ..OracleParams::default() },
        OracleParams { cone_deg: -1.0, ..OracleParams::default() },
        OracleParams { cone_deg: 91.0, ..OracleParams::default() },
        OracleParams { depth_tolerance_m: -0.1, ..OracleParams::default() },
    ] {
        assert!(oracle_grasps(&grasps, &pose, &frame, 0, &intrinsics, &camera, &bad).is_err());
    }
    let nan_pose = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(oracle_grasps(&grasps, &nan_pose, &frame, 0, &intrinsics, &camera, &OracleParams::default()).is_err());
    // Degenerate grasps are skipped, not fatal.
    let odd = vec![grasp([0.0, 0.0, 0.02], [0.0, 0.0, 0.0], 1.0), grasp([f64::NAN, 0.0, 0.0], [0.0, 0.0, -1.0], 1.0)];
    let odd: Vec<SuctionGrasp> = odd
        .into_iter()
        .map(|mut g| {
            if g.approach.iter().any(|v| v.is_nan()) {
                g.approach = Vector3::zeros();
            }
            g
        })
        .collect();
    assert!(oracle_grasps(&odd, &pose, &frame, 0, &intrinsics, &camera, &OracleParams::default()).unwrap().is_empty());
}

#[test]
fn oracle_on_the_light_bulb_returns_high_quality_grasps_from_above_and_the_side() {
    use avplug::grasp::{GraspSet, GraspSetParams, SuctionModel};
    use avplug::scene::BuiltinObject;
    let bulb = BuiltinObject::Lightbulb.prepared().unwrap();
    let model = SuctionModel::new(bulb.model.rigid_body().unwrap(), SuctionCup::default()).unwrap();
    let set = GraspSet::compute(&model, &GraspSetParams { count: 600, ..GraspSetParams::default() }).unwrap();
    // Upright on the table (object frame: lowest point at z = 0).
    let pose = Isometry3::identity();
    let caster = MeshRayCaster::new(&[bulb.model.mesh.clone(), table()]).unwrap();
    let intrinsics = Intrinsics::default();
    let focus = Point3::new(0.0, 0.0, 0.07);
    for polar in [0.0f64, 45.0, 85.0] {
        let t = polar.to_radians();
        let eye = focus + Vector3::new(t.sin(), 0.0, t.cos()) * 0.6;
        let camera = look_at(&eye, &focus, &Vector3::x()).unwrap();
        let frame = caster.render(&intrinsics, &camera).unwrap();
        let out = oracle_grasps(&set.grasps, &pose, &frame, 0, &intrinsics, &camera, &OracleParams::default()).unwrap();
        let qs: Vec<f64> = out.iter().map(|g| g.grasp.quality).collect();
        let mean = qs.iter().sum::<f64>() / qs.len().max(1) as f64;
        eprintln!(
            "bulb from polar {polar:>2} deg: {} of {} grasps visible within the cone, best q {:.2}, mean q {:.2}, q >= 0.75: {}",
            out.len(),
            set.grasps.len(),
            qs.first().copied().unwrap_or(0.0),
            mean,
            qs.iter().filter(|&&q| q >= 0.75).count()
        );
        assert!(!out.is_empty(), "nothing visible from polar {polar}");
        assert!(qs[0] >= 0.75, "best q {} from polar {polar}", qs[0]);
        assert!(out.iter().all(|g| g.axis_angle_deg <= OracleParams::default().cone_deg + 1e-9));
        assert!(qs.windows(2).all(|w| w[0] >= w[1]));
    }
}

// ---------------------------------------------------------------- depth planner

/// A depth image of a plane through `(0, 0, depth)` with unit normal `n`
/// (camera frame), masked where `mask(u, v)`.
fn plane_image(
    intrinsics: &Intrinsics, depth: f64, n: Vector3<f64>, mask: impl Fn(usize, usize) -> bool,
) -> (DepthImage, Vec<bool>) {
    let (w, h) = (intrinsics.width, intrinsics.height);
    let mut d = vec![0.0f32; w * h];
    let mut m = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let r = intrinsics.pixel_ray(u as f64, v as f64);
            // n . (s r - p0) = 0  =>  s = n . p0 / n . r
            let s = n.dot(&Vector3::new(0.0, 0.0, depth)) / n.dot(&r);
            d[v * w + u] = s as f32;
            m[v * w + u] = mask(u, v);
        }
    }
    (DepthImage { width: w, height: h, depth: d }, m)
}

#[test]
fn depth_planner_finds_flat_centres_and_no_ring_that_leaves_the_mask() {
    // The rendered 40 mm cube from above: its top is 0.56 m away and 37.5 px wide.
    let (_, frame, intrinsics, camera) = oracle_scene();
    let mask: Vec<bool> = frame.ids.iter().map(|&id| id == 0).collect();
    let cup = SuctionCup::default();
    let out =
        plan_depth_grasps(&frame.depth, &mask, &intrinsics, &camera, &cup, &DepthPlannerParams::default()).unwrap();
    assert!(!out.is_empty());
    for g in &out {
        assert!(g.grasp.quality > 0.99, "q {} at {:?}", g.grasp.quality, g.pixel);
        assert!((g.grasp.contact.z - 0.04).abs() < 1e-4);
        assert!((g.grasp.approach - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-3);
        // The ring (7.5 mm) stays on the visible part of the top face
        // (x <= 5.6 mm, |y| <= 20 mm, x >= -20 mm).
        let c = g.grasp.contact;
        assert!(c.x <= 0.0056 - 0.0075 + 0.0015 && c.x >= -0.02 + 0.0075 - 0.0015, "{c:?}");
        assert!(c.y.abs() <= 0.02 - 0.0075 + 0.0015, "{c:?}");
    }
    // Sorted, and at most max_grasps.
    assert!(out.windows(2).all(|w| w[0].grasp.quality >= w[1].grasp.quality));
    let few = DepthPlannerParams { max_grasps: 3, ..DepthPlannerParams::default() };
    assert_eq!(plan_depth_grasps(&frame.depth, &mask, &intrinsics, &camera, &cup, &few).unwrap().len(), 3);
}

#[test]
fn depth_planner_keeps_normals_within_ten_degrees_of_the_axis() {
    let intrinsics = Intrinsics::default();
    let camera = Isometry3::identity();
    let cup = SuctionCup::default();
    let params = DepthPlannerParams { max_grasps: 100_000, ..DepthPlannerParams::default() };
    let centre = |u: usize, v: usize| (u as f64 - 319.5).abs() < 60.0 && (v as f64 - 239.5).abs() < 60.0;
    for (deg, expect) in [(5.0f64, true), (8.0, true), (12.0, false), (30.0, false)] {
        let n = Vector3::new(deg.to_radians().sin(), 0.0, -deg.to_radians().cos());
        let (depth, mask) = plane_image(&intrinsics, 0.5, n, centre);
        let out = plan_depth_grasps(&depth, &mask, &intrinsics, &camera, &cup, &params).unwrap();
        // The local angle to the optical axis varies by the pixel's own ray
        // angle (up to 6.5 deg here): test only the centre pixel's verdict.
        let at_centre = out.iter().find(|g| g.pixel == [318, 240] || g.pixel == [321, 240] || g.pixel == [318, 237]);
        assert_eq!(at_centre.is_some(), expect, "plane tilted {deg} deg");
        assert!(out.iter().all(|g| g.axis_angle_deg <= 10.0 + 1e-9));
        if let Some(g) = at_centre {
            assert!(g.grasp.quality > 0.99);
            assert!((g.axis_angle_deg - deg).abs() < 1.0, "{} vs {deg}", g.axis_angle_deg);
        }
    }
}

#[test]
fn depth_planner_scores_a_step_under_the_ring_low_and_survives_real_sensor_defects() {
    let intrinsics = Intrinsics::default();
    let camera = Isometry3::identity();
    let cup = SuctionCup::default();
    let params = DepthPlannerParams { max_grasps: 100_000, ..DepthPlannerParams::default() };
    // A 6 mm step at u = 320 across a masked square, 0.5 m away.
    let (mut depth, mask) = plane_image(&intrinsics, 0.5, Vector3::new(0.0, 0.0, -1.0), |u, v| {
        u.abs_diff(320) < 80 && v.abs_diff(240) < 80
    });
    for v in 0..480 {
        for u in 320..640 {
            depth.depth[v * 640 + u] -= 0.006;
        }
    }
    let out = plan_depth_grasps(&depth, &mask, &intrinsics, &camera, &cup, &params).unwrap();
    // Candidates at u = 312..316 fit their normal left of the step, while
    // their ring (7.9 px) reaches across it.
    let near_step: Vec<f64> = out
        .iter()
        .filter(|g| (312..=316).contains(&g.pixel[0]) && g.pixel[1].abs_diff(240) < 40)
        .map(|g| g.grasp.quality)
        .collect();
    let flat: Vec<f64> = out
        .iter()
        .filter(|g| g.pixel[0].abs_diff(280) <= 3 && g.pixel[1].abs_diff(240) < 40)
        .map(|g| g.grasp.quality)
        .collect();
    assert!(!near_step.is_empty() && !flat.is_empty());
    // Rim straddling the step: whole sectors a step off their plane.
    eprintln!(
        "q with a 6 mm step under the ring: {:.2} to {:.2}",
        near_step.iter().cloned().fold(1.0, f64::min),
        near_step.iter().cloned().fold(0.0, f64::max)
    );
    // Below the paper's 0.75 and the robot's 0.8.
    assert!(near_step.iter().all(|&q| q < 0.75), "{near_step:?}");
    assert!(flat.iter().all(|&q| q > 0.99), "{flat:?}");

    // Noise, holes, NaN, infinities, negative values: still an answer, no panic.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noise = rand_distr::Normal::new(0.0, 0.0005).unwrap();
    let (mut noisy, mask) = plane_image(&intrinsics, 0.5, Vector3::new(0.0, 0.0, -1.0), |u, v| {
        u.abs_diff(320) < 100 && v.abs_diff(240) < 100
    });
    for d in noisy.depth.iter_mut() {
        *d += rng.sample::<f64, _>(noise) as f32;
        let r: f64 = rng.random();
        if r < 0.05 {
            *d = 0.0;
        } else if r < 0.06 {
            *d = f32::NAN;
        } else if r < 0.065 {
            *d = f32::INFINITY;
        } else if r < 0.07 {
            *d = -1.0;
        }
    }
    let out = plan_depth_grasps(&noisy, &mask, &intrinsics, &camera, &cup, &params).unwrap();
    assert!(out.len() > 100, "{} grasps", out.len());
    let best = out[0].grasp.quality;
    assert!(best > 0.6 && best < 1.0, "best q {best}");
    // All dropped: nothing, without error.
    let empty = DepthImage { width: 640, height: 480, depth: vec![0.0; 640 * 480] };
    assert!(plan_depth_grasps(&empty, &mask, &intrinsics, &camera, &cup, &params).unwrap().is_empty());
    // Wrong sizes and parameters are errors.
    assert!(plan_depth_grasps(&noisy, &mask[1..], &intrinsics, &camera, &cup, &params).is_err());
    let small = Intrinsics { width: 10, height: 10, ..intrinsics };
    assert!(plan_depth_grasps(&noisy, &mask, &small, &camera, &cup, &params).is_err());
    let bad = DepthPlannerParams { error_scale_m: 0.0, ..params };
    assert!(plan_depth_grasps(&noisy, &mask, &intrinsics, &camera, &cup, &bad).is_err());
}

// ---------------------------------------------------------------- gripper

/// A 24 mm x 24 mm x 50 mm target box standing at the origin and a tall
/// neighbour whose face toward it lies `gap` from the target's axis (x).
fn graze_scene(gap: f64) -> (TriangleMesh, MeshRayCaster) {
    let target = block([-0.012, -0.012, 0.0], [0.012, 0.012, 0.05]);
    let neighbour = block([gap, -0.05, 0.0], [gap + 0.05, 0.05, 0.2]);
    (target, MeshRayCaster::new(&[neighbour, table()]).unwrap())
}

/// A 0.2 m disc of a sphere of `radius_m` (or a plane when infinite) facing
/// the camera at 0.5 m, masked.
fn sphere_cap_image(intrinsics: &Intrinsics, radius_m: f64) -> (DepthImage, Vec<bool>) {
    let (w, h) = (intrinsics.width, intrinsics.height);
    let (mut d, mut m) = (vec![0.0f32; w * h], vec![false; w * h]);
    let centre = Vector3::new(0.0, 0.0, 0.5 + radius_m);
    for v in 0..h {
        for u in 0..w {
            let r = intrinsics.pixel_ray(u as f64, v as f64);
            let z = if radius_m.is_infinite() {
                0.5
            } else {
                // Nearest intersection of the ray s r (|r| not 1) with the sphere.
                let (a, b, c) = (r.norm_squared(), -2.0 * r.dot(&centre), centre.norm_squared() - radius_m * radius_m);
                let disc = b * b - 4.0 * a * c;
                if disc < 0.0 {
                    continue;
                }
                (-b - disc.sqrt()) / (2.0 * a)
            };
            d[v * w + u] = z as f32;
            m[v * w + u] = u.abs_diff(320) < 90 && v.abs_diff(240) < 90;
        }
    }
    (DepthImage { width: w, height: h, depth: d }, m)
}

#[test]
fn depth_planner_scores_geometry_not_the_noise_draw_or_the_millimetre_step() {
    use avplug::grasp::depth_planner::detect_depth_quantum;
    use avplug::sensor::DepthNoise;
    let intrinsics = Intrinsics::default();
    let camera = Isometry3::identity();
    let cup = SuctionCup::default();
    let params = DepthPlannerParams { max_grasps: 100_000, ..DepthPlannerParams::default() };
    let plan = |depth: &DepthImage, mask: &[bool]| {
        plan_depth_grasps(depth, mask, &intrinsics, &camera, &cup, &params).unwrap()
    };
    let share_good =
        |g: &[avplug::grasp::DepthGrasp]| g.iter().filter(|g| g.grasp.quality >= 0.8).count() as f64 / g.len() as f64;
    // A flat patch under Kinect-class noise (about 1.2 mm at 0.5 m): the
    // plain residual of ~100 rim points sits near q = exp(-0.45 / 2) = 0.8,
    // a coin toss at the robot's threshold; with the noise taken off nearly
    // every candidate passes, on every draw.
    let (flat, mask) = sphere_cap_image(&intrinsics, f64::INFINITY);
    let noise = DepthNoise::default();
    for seed in 0..3 {
        let noisy = noise.apply(&flat, seed).unwrap();
        let found = plan(&noisy, &mask);
        assert!(found.len() > 500, "{} candidates", found.len());
        assert!(share_good(&found) > 0.95, "draw {seed}: {:.3} of candidates at q >= 0.8", share_good(&found));
        let raw = plan_depth_grasps(
            &noisy,
            &mask,
            &intrinsics,
            &camera,
            &cup,
            &DepthPlannerParams { subtract_noise: false, ..params },
        )
        .unwrap();
        assert!(share_good(&raw) < share_good(&found), "{} vs {}", share_good(&raw), share_good(&found));
    }
    // A 30 mm sphere (the light bulb's glass) quantised to millimetres, as a
    // 16-bit PNG holds it: the quantum is found, and the answer moves little.
    let (bulb, mask) = sphere_cap_image(&intrinsics, 0.03);
    let png = avplug::sim::depth_survey::quantised(&bulb, 0.001);
    assert_eq!(detect_depth_quantum(&png, &mask), 0.001);
    assert_eq!(detect_depth_quantum(&bulb, &mask), 0.0);
    let (exact, mm) = (plan(&bulb, &mask), plan(&png, &mask));
    assert!(!exact.is_empty() && !mm.is_empty());
    let (qe, qm) = (exact[0].grasp.quality, mm[0].grasp.quality);
    assert!((qe - qm).abs() <= 0.02, "best q {qe:.3} exact, {qm:.3} in millimetres");
    let count = |g: &[avplug::grasp::DepthGrasp]| g.iter().filter(|g| g.grasp.quality >= 0.8).count() as f64;
    let (ce, cm) = (count(&exact), count(&mm));
    assert!((ce - cm).abs() <= 0.25 * ce.max(cm), "{ce} grasps exact, {cm} in millimetres");
    // The contact lies on the surface and the approach along its normal.
    // The candidate nearest the apex sits up to 2 px (2 mm) off it: the
    // sphere's normal there is asin(2 / 30) = 3.8 deg off the axis.
    let top = exact.iter().min_by(|a, b| a.axis_angle_deg.total_cmp(&b.axis_angle_deg)).unwrap();
    assert!(top.axis_angle_deg < 4.0, "{}", top.axis_angle_deg);
    let centre = Point3::new(0.0, 0.0, 0.53);
    assert!(((top.grasp.contact - centre).norm() - 0.03).abs() < 2e-4);
}

#[test]
fn ground_truth_catches_a_tool_that_grazes_a_neighbour_and_passes_one_with_clearance() {
    let tool = ToolModel::default();
    let contact = Point3::new(0.0, 0.0, 0.05);
    let down = Vector3::new(0.0, 0.0, -1.0);
    // Shaft passes at radius - 1 mm: the neighbour cuts 1 mm into it.
    let (target, obstacles) = graze_scene(tool.shaft_radius_m - 0.001);
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    let v = check.check(&contact, &down).unwrap();
    assert!(!v.is_clear());
    assert!(v.approach_blocked > 0, "{v:?}");
    // ... and so does a 0.1 mm graze (the side lines resolve 0.005 mm).
    let (target, obstacles) = graze_scene(tool.shaft_radius_m - 0.0001);
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    assert!(check.check(&contact, &down).unwrap().approach_blocked > 0);
    // Radius + 2 mm: clear on the way in and out.
    let (target, obstacles) = graze_scene(tool.shaft_radius_m + 0.002);
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    let v = check.check(&contact, &down).unwrap();
    assert!(v.is_clear(), "{v:?}");
    // Tilted 10 deg toward the neighbour, the shaft's far end swings into it.
    let toward = Vector3::new(-(10f64.to_radians().sin()), 0.0, -(10f64.to_radians().cos()));
    assert!(check.check(&contact, &toward).unwrap().approach_blocked > 0);
    // Tilted away, it clears the neighbour, and 10 deg from vertical stays far above the table.
    let away = Vector3::new(10f64.to_radians().sin(), 0.0, -(10f64.to_radians().cos()));
    assert!(check.check(&contact, &away).unwrap().is_clear());
    // From the side at table height the cup meets the table.
    let low = Point3::new(-0.012, 0.0, 0.004);
    assert!(check.check(&low, &Vector3::new(1.0, 0.0, 0.0)).unwrap().approach_blocked > 0);
    // Bad input is an error, not a panic.
    assert!(check.check(&contact, &Vector3::zeros()).is_err());
    assert!(check.check(&Point3::new(f64::NAN, 0.0, 0.0), &down).is_err());
    assert!(ToolModel { shaft_radius_m: -1.0, ..tool }.validate().is_err());
    assert!(GroundTruthChecker::new(
        &obstacles,
        &target,
        tool,
        GroundTruthParams { side_lines: 2, ..Default::default() }
    )
    .is_err());
}

#[test]
fn ground_truth_checks_the_extraction_of_tool_and_target() {
    let tool = ToolModel::default();
    let contact = Point3::new(0.0, 0.0, 0.05);
    let down = Vector3::new(0.0, 0.0, -1.0);
    let target = block([-0.012, -0.012, 0.0], [0.012, 0.012, 0.05]);
    // A shelf 70 mm above the table over x in [-60, -20] mm: beside the
    // vertical approach (shaft radius 15 mm), and the target (|x| <= 12 mm)
    // and the tool lift straight past it.
    let shelf = block([-0.06, -0.05, 0.07], [-0.02, 0.05, 0.08]);
    let obstacles = MeshRayCaster::new(&[shelf, table()]).unwrap();
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    assert!(check.check(&contact, &down).unwrap().is_clear());
    // A tilted approach from that side: the tool itself would run into the shelf.
    let tilted = Vector3::new(30f64.to_radians().sin(), 0.0, -(30f64.to_radians().cos()));
    assert!(!check.check(&contact, &tilted).unwrap().is_clear());
    // A side grasp from +x under an overhang that covers the target: the
    // approach is clear, the lift is not.
    let roof = block([-0.011, -0.05, 0.1], [0.005, 0.05, 0.11]);
    let obstacles = MeshRayCaster::new(&[roof, table()]).unwrap();
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    let side = check.check(&Point3::new(0.012, 0.0, 0.03), &Vector3::new(-1.0, 0.0, 0.0)).unwrap();
    assert_eq!(side.approach_blocked, 0, "{side:?}");
    assert!(side.extraction_blocked > 0, "{side:?}");
    // Without the lift it goes through.
    let no_lift = GroundTruthParams { extraction: Extraction::lift(0.0), ..GroundTruthParams::default() };
    let check = GroundTruthChecker::new(&obstacles, &target, tool, no_lift).unwrap();
    assert!(check.check(&Point3::new(0.012, 0.0, 0.03), &Vector3::new(-1.0, 0.0, 0.0)).unwrap().is_clear());
}

/// The tool tilted 45 deg from vertical toward +x: into the target down
/// and toward -x, so it retreats up and toward +x.
fn tilted_45() -> Vector3<f64> {
    Vector3::new(-1.0, 0.0, -1.0).normalize()
}

#[test]
fn ground_truth_retreats_along_the_approach_under_an_overhang_that_blocks_the_lift() {
    let tool = ToolModel::default();
    let target = block([-0.012, -0.012, 0.0], [0.012, 0.012, 0.05]);
    let contact = Point3::new(0.0, 0.0, 0.05);
    let a = tilted_45();
    // A slab at z in [0.12, 0.13] over x <= 30 mm covers the target. The
    // tilted tool's lower edge at those heights is at x >= 49 mm (the axis
    // at x = z - 0.05, less the shaft's 15 mm / cos 45 deg), so the approach
    // clears it; the target lifted straight up meets it.
    let slab = block([-0.06, -0.05, 0.12], [0.03, 0.05, 0.13]);
    let obstacles = MeshRayCaster::new(&[slab.clone(), table()]).unwrap();
    let with = |extraction: Extraction| {
        let params = GroundTruthParams { extraction, ..GroundTruthParams::default() };
        GroundTruthChecker::new(&obstacles, &target, tool, params).unwrap().check(&contact, &a).unwrap()
    };
    let lift = with(Extraction::lift(0.15));
    assert_eq!((lift.approach_blocked, lift.target_blocked), (0, 0), "{lift:?}");
    assert!(lift.extraction_blocked > 0, "{lift:?}");
    // Retreating 0.15 m along the approach, the target's top reaches the
    // slab's height (z = 0.12) only 70 mm along x, 28 mm past the slab.
    let retreat = with(Extraction::retreat(0.15, 0.0));
    assert!(retreat.is_clear(), "{retreat:?}");
    // A lift after the retreat starts beside the slab and clears it too.
    let retreat_lift = with(Extraction::retreat(0.15, 0.05));
    assert!(retreat_lift.is_clear(), "{retreat_lift:?}");
    // Lifted 0.2 m after a 30 mm retreat, the target (x <= 12 + 21 mm) still
    // passes under the slab's edge at x = 30 mm: blocked.
    assert!(with(Extraction::retreat(0.03, 0.2)).extraction_blocked > 0);
    // Either way out: the retreat is clear, so the attempt is.
    assert!(with(Extraction::either(0.15, 0.15)).is_clear());

    // A low neighbour behind the target along -approach (x >= 30 mm, 30 mm
    // tall): 23 mm under the tool's lowest point (the shaft's lip at x = 25
    // mm, z = 53.5 mm), so the approach clears it, and beside the lift's
    // path; the target's own retreat runs into it.
    let neighbour = block([0.03, -0.05, 0.0], [0.06, 0.05, 0.03]);
    let obstacles = MeshRayCaster::new(&[slab, neighbour, table()]).unwrap();
    let with = |extraction: Extraction| {
        let params = GroundTruthParams { extraction, ..GroundTruthParams::default() };
        GroundTruthChecker::new(&obstacles, &target, tool, params).unwrap().check(&contact, &a).unwrap()
    };
    let blocked = with(Extraction::retreat(0.15, 0.0));
    assert_eq!((blocked.approach_blocked, blocked.target_blocked), (0, 0), "{blocked:?}");
    assert!(blocked.extraction_blocked > 0, "{blocked:?}");
    // A 5 mm retreat stops short of it (the target's +x face reaches 16 mm).
    assert!(with(Extraction::retreat(0.005, 0.0)).is_clear());
    // With the slab above and the neighbour behind, neither way out is clear.
    let neither = with(Extraction::either(0.15, 0.15));
    assert!(neither.extraction_blocked > 0, "{neither:?}");
    // Without the slab, the lift is clear while the retreat is not: either is clear.
    let obstacles = MeshRayCaster::new(&[block([0.03, -0.05, 0.0], [0.06, 0.05, 0.03]), table()]).unwrap();
    let params = GroundTruthParams { extraction: Extraction::either(0.15, 0.15), ..GroundTruthParams::default() };
    let open = GroundTruthChecker::new(&obstacles, &target, tool, params).unwrap().check(&contact, &a).unwrap();
    assert!(open.is_clear(), "{open:?}");
}

#[test]
fn extraction_names_and_ranges() {
    assert_eq!("retreat".parse::<ExtractionKind>().unwrap(), ExtractionKind::Retreat);
    assert_eq!(ExtractionKind::Lift.to_string(), "lift");
    assert!("sideways".parse::<ExtractionKind>().is_err());
    assert_eq!(Extraction::default(), Extraction::lift(0.15));
    assert!(Extraction::retreat(0.15, 0.0).validate().is_ok());
    for bad in [
        Extraction::lift(-0.01),
        Extraction::lift(f64::NAN),
        Extraction::retreat(f64::NAN, 0.0),
        Extraction::retreat(-0.1, 0.0),
        Extraction::retreat(0.1, f64::INFINITY),
        Extraction::retreat(1.5, 0.0),
        Extraction { retreat_m: 0.1, ..Extraction::lift(0.15) },
    ] {
        let err = bad.validate().expect_err(&format!("{bad:?}")).to_string();
        assert!(err.contains("extraction"), "{err}");
    }
    // Bad extractions are refused by both checks, not met later.
    let obstacles = MeshRayCaster::new(&[table()]).unwrap();
    let target = block([-0.012, -0.012, 0.0], [0.012, 0.012, 0.05]);
    let extraction = Extraction::retreat(-0.1, 0.0);
    let truth = GroundTruthParams { extraction, ..GroundTruthParams::default() };
    assert!(GroundTruthChecker::new(&obstacles, &target, ToolModel::default(), truth).is_err());
    let cloud = PointCloudCheckParams { extraction, ..PointCloudCheckParams::default() };
    assert!(PointCloudChecker::new(vec![], vec![], ToolModel::default(), cloud).is_err());
    // JSON by name; a spec written before extractions had kinds reads as a lift.
    let json = serde_json::to_value(PointCloudCheckParams::default()).unwrap();
    assert_eq!(json["extraction"]["kind"], "lift");
    let old = r#"{"clearance_m": 0.0, "extraction_lift_m": 0.1, "floor_m": 0.002,
        "target_exclusion_m": 0.015, "view_sphere_radius_m": 0.6}"#;
    let read: PointCloudCheckParams = serde_json::from_str(old).unwrap();
    assert_eq!(read.extraction, Extraction::lift(0.1));
    let back: PointCloudCheckParams = serde_json::from_value(json).unwrap();
    assert_eq!(back, PointCloudCheckParams::default());
    // `either` by name, and its two ways out.
    let either: Extraction = serde_json::from_str(r#"{"kind": "either", "retreat_m": 0.1, "lift_m": 0.2}"#).unwrap();
    assert_eq!(either, Extraction::either(0.1, 0.2));
    assert_eq!(either.ways_out(), vec![Extraction::lift(0.2), Extraction::retreat(0.1, 0.0)]);
}

#[test]
fn point_check_lifts_the_tool_from_where_it_retreated_to() {
    let tool = ToolModel::default();
    // A side grasp from +x: the tool's axis along +x at z = 30 mm, from the
    // lip at x = 12 mm to its far end 0.25 m on.
    let contact = Point3::new(0.012, 0.0, 0.03);
    let a = Vector3::new(-1.0, 0.0, 0.0);
    let run = |extraction: Extraction, p: [f64; 3]| {
        let params = PointCloudCheckParams { extraction, ..PointCloudCheckParams::default() };
        let c = PointCloudChecker::new(vec![Point3::from(p)], vec![false], tool, params).unwrap();
        c.check(&contact, &a).unwrap()
    };
    let lift = Extraction::lift(0.05);
    let retreat = Extraction::retreat(0.1, 0.05);
    // 40 mm above the axis, 38 mm along it: in the tool lifted from the
    // contact, not in the tool lifted after retreating 0.1 m.
    let near = [0.05, 0.0, 0.07];
    assert_eq!(run(lift, near).extraction_points, 1);
    assert!(run(retreat, near).is_clear());
    // 0.288 m along: past the lifted tool's far end, inside the retreated one's.
    let far = [0.3, 0.0, 0.07];
    assert!(run(lift, far).is_clear());
    let hit = run(retreat, far);
    assert_eq!((hit.approach_points, hit.extraction_points), (0, 1));
    // Above the retreated lift: 10 mm over the lifted axis is inside the
    // shaft's 15 mm, 20 mm is not.
    assert_eq!(run(retreat, [0.2, 0.0, 0.09]).extraction_points, 1);
    assert!(run(retreat, [0.2, 0.0, 0.10]).is_clear());
    // Without the lift only the approach sweep counts.
    assert!(run(Extraction::retreat(0.1, 0.0), far).is_clear());
    // A retreat past the view sphere extends the approach sweep: on a 0.3 m
    // sphere the axis leaves it 0.29 m from the contact, so the tool's far
    // end reaches 0.54 m along it, and after a 0.5 m retreat 0.75 m.
    let small = |extraction: Extraction| {
        let params =
            PointCloudCheckParams { extraction, view_sphere_radius_m: 0.3, ..PointCloudCheckParams::default() };
        let c = PointCloudChecker::new(vec![Point3::new(0.612, 0.0, 0.03)], vec![false], tool, params).unwrap();
        c.check(&contact, &a).unwrap()
    };
    assert!(small(Extraction::lift(0.0)).is_clear());
    assert_eq!(small(Extraction::retreat(0.5, 0.0)).approach_points, 1);
}

#[test]
fn the_shaft_cannot_reach_into_a_slot_of_the_target_narrower_than_itself() {
    // A U-shaped target: two walls 20 mm apart (inner faces at x = +-10 mm)
    // on a base; the contact at the slot's floor. The cup (7.5 mm) fits, the
    // shaft (15 mm) does not.
    let mut target = block([-0.03, -0.02, 0.0], [0.03, 0.02, 0.01]);
    target.append(&block([-0.03, -0.02, 0.01], [-0.01, 0.02, 0.06]));
    target.append(&block([0.01, -0.02, 0.01], [0.03, 0.02, 0.06]));
    let obstacles = MeshRayCaster::new(&[table()]).unwrap();
    let tool = ToolModel::default();
    let check = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
    let v = check.check(&Point3::new(0.0, 0.0, 0.01), &Vector3::new(0.0, 0.0, -1.0)).unwrap();
    assert!(v.target_blocked > 0 && v.approach_blocked == 0, "{v:?}");
    let lax = GroundTruthParams { shaft_clears_target: false, ..GroundTruthParams::default() };
    let check = GroundTruthChecker::new(&obstacles, &target, tool, lax).unwrap();
    assert_eq!(check.check(&Point3::new(0.0, 0.0, 0.01), &Vector3::new(0.0, 0.0, -1.0)).unwrap().target_blocked, 0);
}

#[test]
fn point_cloud_check_tests_the_tools_real_radius() {
    let tool = ToolModel::default();
    let contact = Point3::new(0.0, 0.0, 0.05);
    let down = Vector3::new(0.0, 0.0, -1.0);
    let params = PointCloudCheckParams::default();
    let at = |x: f64, z: f64, target: bool| (Point3::new(x, 0.0, z), target);
    let run = |pts: &[(Point3<f64>, bool)]| {
        let c =
            PointCloudChecker::new(pts.iter().map(|p| p.0).collect(), pts.iter().map(|p| p.1).collect(), tool, params)
                .unwrap();
        c.check(&contact, &down).unwrap()
    };
    // Beside the shaft: inside its radius blocks, outside does not.
    assert!(run(&[at(0.0145, 0.1, false)]).approach_points == 1);
    assert!(run(&[at(0.0155, 0.1, false)]).is_clear());
    // Beside the cup (10 mm up): its 7.5 mm radius counts there.
    assert!(run(&[at(0.0070, 0.06, false)]).approach_points == 1);
    assert!(run(&[at(0.0080, 0.06, false)]).is_clear());
    // A 1 mm clearance refuses the point 0.5 mm outside the shaft.
    let careful = PointCloudCheckParams { clearance_m: 0.001, ..params };
    let c = PointCloudChecker::new(vec![Point3::new(0.0155, 0.0, 0.1)], vec![false], tool, careful).unwrap();
    assert_eq!(c.check(&contact, &down).unwrap().approach_points, 1);
    // The grasped surface itself and the target near the contact never block.
    assert!(run(&[at(0.0, 0.05, true), at(0.005, 0.0505, false), at(0.01, 0.055, true)]).is_clear());
    // The target farther up the axis does (the tool cannot pass through it).
    assert!(run(&[at(0.0, 0.08, true)]).approach_points == 1);
    // Above the lifted tool's path: a point 5 mm beside the shaft but 1 cm
    // above its far end is hit when the tool lifts straight up.
    let top = 0.05 + tool.length();
    let hit = run(&[at(0.0, top + 0.01, false)]);
    assert!(hit.approach_points == 1 || hit.extraction_points == 1);
    // Sizes must match; points must be finite.
    assert!(PointCloudChecker::new(vec![Point3::origin()], vec![], tool, params).is_err());
    assert!(PointCloudChecker::new(vec![Point3::new(f64::NAN, 0.0, 0.0)], vec![false], tool, params).is_err());
}

#[test]
fn check_tally_counts_both_kinds_of_disagreement() {
    let mut t = CheckTally::default();
    assert_eq!(t.disagreement_rate(), 0.0);
    for (truth, predicted) in [(true, true), (true, false), (true, false), (false, true), (false, false)] {
        t.add(truth, predicted);
    }
    assert_eq!((t.total, t.truly_clear, t.false_collisions, t.missed_collisions), (5, 3, 2, 1));
    assert!((t.disagreement_rate() - 0.6).abs() < 1e-12);
}

#[cfg(feature = "native")]
mod octree {
    use super::*;
    use avplug::backends::native::OcTree;
    use avplug::grasp::{compare_checks, octree_ray_check, CheckDisagreement, OctreeRayParams};
    use avplug::map::{InsertOptions, OccupancyMap, RayOutcome};

    /// Renders `meshes` (target first) from each camera, deprojects, inserts
    /// the points into a map of resolution `res` and returns the map with
    /// the observed points and their target flags.
    fn observe(meshes: &[TriangleMesh], cameras: &[Isometry3<f64>], res: f64) -> (OcTree, Vec<Point3<f64>>, Vec<bool>) {
        let caster = MeshRayCaster::new(meshes).unwrap();
        let intrinsics = Intrinsics::default();
        let mut map = OcTree::new(res).unwrap();
        let (mut points, mut flags) = (Vec::new(), Vec::new());
        for camera in cameras {
            let frame = caster.render(&intrinsics, camera).unwrap();
            let mask: Vec<bool> = frame.ids.iter().map(|&id| id == 0).collect();
            let all = frame.depth.deproject(&intrinsics, camera, None).unwrap();
            let on_target: Vec<bool> = frame
                .depth
                .depth
                .iter()
                .zip(&mask)
                .filter(|(d, _)| **d != DepthImage::NO_RETURN)
                .map(|(_, m)| *m)
                .collect();
            map.insert_point_cloud(&all, Point3::from(camera.translation.vector), &InsertOptions::default()).unwrap();
            points.extend(all);
            flags.extend(on_target);
        }
        (map, points, flags)
    }

    #[test]
    fn the_octree_ray_refuses_a_gap_of_one_and_a_half_voxels_that_the_tool_fits_through() {
        // Fig. 8: two tall boxes with a gap 1.5 voxels wide; the target stands
        // in it and the tool comes straight down its middle. At R = 25 mm the
        // gap is 37.5 mm: 3.75 mm to spare on each side of the 30 mm shaft.
        // The axis sits at x = 3 mm so the right box's face (x = 21.75 mm)
        // falls 3.25 mm into the voxel [0, 25] mm, which then overhangs the
        // axis by 3 mm.
        let res = 0.025;
        let tool = ToolModel::default();
        let x0 = 0.003;
        let half_gap = 0.75 * res;
        let target = block([x0 - 0.012, -0.012, 0.0], [x0 + 0.012, 0.012, 0.05]);
        let left = block([x0 - half_gap - 0.06, -0.06, 0.0], [x0 - half_gap, 0.06, 0.15]);
        let right = block([x0 + half_gap, -0.06, 0.0], [x0 + half_gap + 0.06, 0.06, 0.15]);
        let contact = Point3::new(x0, 0.0, 0.05);
        let down = Vector3::new(0.0, 0.0, -1.0);
        let camera = top_down_camera(x0, 0.0, 0.6);
        let (map, points, flags) = observe(&[target.clone(), left.clone(), right.clone(), table()], &[camera], res);
        let outcome = octree_ray_check(&map, &contact, &down, &OctreeRayParams::default()).unwrap();
        assert!(matches!(outcome, RayOutcome::Occupied { .. }), "{outcome:?}");
        let cloud = PointCloudChecker::new(points, flags, tool, PointCloudCheckParams::default()).unwrap();
        assert!(cloud.check(&contact, &down).unwrap().is_clear());
        let obstacles = MeshRayCaster::new(&[left, right, table()]).unwrap();
        let truth = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
        assert!(truth.check(&contact, &down).unwrap().is_clear());

        // A gap the shaft does not fit (26 mm): every check refuses it.
        let narrow = 0.013;
        let left = block([x0 - narrow - 0.06, -0.06, 0.0], [x0 - narrow, 0.06, 0.15]);
        let right = block([x0 + narrow, -0.06, 0.0], [x0 + narrow + 0.06, 0.06, 0.15]);
        let (map, points, flags) = observe(&[target.clone(), left.clone(), right.clone(), table()], &[camera], res);
        let cloud = PointCloudChecker::new(points, flags, tool, PointCloudCheckParams::default()).unwrap();
        assert!(!cloud.check(&contact, &down).unwrap().is_clear());
        let obstacles = MeshRayCaster::new(&[left, right, table()]).unwrap();
        let truth = GroundTruthChecker::new(&obstacles, &target, tool, GroundTruthParams::default()).unwrap();
        assert!(!truth.check(&contact, &down).unwrap().is_clear());
        assert!(!octree_ray_check(&map, &contact, &down, &OctreeRayParams::default()).unwrap().is_clear());
    }

    /// A target box among random neighbour boxes (at least `min_gap` from
    /// it), observed from above and two oblique views; grasps on its top
    /// tilted by up to `max_tilt_deg`.
    fn clutter_disagreement(
        seed: u64, res: f64, tool: ToolModel, min_gap: f64, max_tilt_deg: f64,
    ) -> CheckDisagreement {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let target = block([-0.015, -0.015, 0.0], [0.015, 0.015, 0.06]);
        let mut meshes = vec![target.clone()];
        let mut obstacles = vec![table()];
        while meshes.len() < 7 {
            let (x, y) = (rng.random_range(-0.12..0.12), rng.random_range(-0.12..0.12));
            let (hx, hy, hz) =
                (rng.random_range(0.01..0.03), rng.random_range(0.01..0.03), rng.random_range(0.05..0.2));
            // Keep a few millimetres between the neighbour and the target.
            let gap_x = (f64::abs(x) - hx - 0.015).max(0.0);
            let gap_y = (f64::abs(y) - hy - 0.015).max(0.0);
            if gap_x < min_gap && gap_y < min_gap {
                continue;
            }
            let b = block([x - hx, y - hy, 0.0], [x + hx, y + hy, hz]);
            meshes.push(b.clone());
            obstacles.push(b);
        }
        meshes.push(table());
        let cameras: Vec<Isometry3<f64>> = [(0.0f64, 0.0f64), (40.0, 30.0), (40.0, -150.0)]
            .iter()
            .map(|&(polar, az)| {
                let (t, f) = (polar.to_radians(), az.to_radians());
                let eye = Point3::new(t.sin() * f.cos(), t.sin() * f.sin(), t.cos()) * 0.6;
                look_at(&eye, &Point3::new(0.0, 0.0, 0.03), &Vector3::x()).unwrap()
            })
            .collect();
        let (map, points, flags) = observe(&meshes, &cameras, res);
        let cloud = PointCloudChecker::new(points, flags, tool, PointCloudCheckParams::default()).unwrap();
        let obstacle_caster = MeshRayCaster::new(&obstacles).unwrap();
        let truth = GroundTruthChecker::new(&obstacle_caster, &target, tool, GroundTruthParams::default()).unwrap();
        let grasps: Vec<(Point3<f64>, Vector3<f64>)> = (0..60)
            .map(|_| {
                let c = Point3::new(rng.random_range(-0.007..0.007), rng.random_range(-0.007..0.007), 0.06);
                let (tilt, az) =
                    (rng.random_range(0.0..max_tilt_deg).to_radians(), rng.random_range(0.0..std::f64::consts::TAU));
                (c, -Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos()))
            })
            .collect();
        compare_checks(&grasps, &truth, &map, &OctreeRayParams::default(), &cloud).unwrap()
    }

    #[test]
    fn over_cluttered_scenes_the_sub_voxel_check_disagrees_with_the_ground_truth_less_than_the_octree_ray() {
        let total = clutter_total(ToolModel::default(), 0.003, 40.0);
        assert_eq!(total.octree_ray.total, 240);
        // Both classes occur: tilted approaches that hit a neighbour and ones that clear.
        assert!(total.octree_ray.truly_clear > 20 && total.octree_ray.truly_clear < 220, "{total:?}");
        // The zero-width ray cannot see the tool's body brush a neighbour.
        assert!(total.octree_ray.missed_collisions > 0, "{total:?}");
        assert!(total.point_cloud.false_collisions <= total.octree_ray.false_collisions, "{total:?}");
        assert!(total.point_cloud.disagreement_rate() < total.octree_ray.disagreement_rate(), "{total:?}");
    }

    #[test]
    fn with_a_thin_tool_in_tight_clutter_the_sub_voxel_check_still_disagrees_less() {
        // A tool no wider than the cup (7.5 mm), neighbours from 0.5 mm
        // away, approaches tilted up to 30 deg.
        let thin = ToolModel { shaft_radius_m: 0.0075, ..ToolModel::default() };
        let total = clutter_total(thin, 0.0005, 30.0);
        assert!(total.octree_ray.truly_clear > 20 && total.octree_ray.truly_clear < 235, "{total:?}");
        assert!(total.point_cloud.false_collisions <= total.octree_ray.false_collisions, "{total:?}");
        assert!(total.point_cloud.disagreement_rate() < total.octree_ray.disagreement_rate(), "{total:?}");
    }

    fn clutter_total(tool: ToolModel, min_gap: f64, max_tilt_deg: f64) -> CheckDisagreement {
        let mut total = CheckDisagreement::default();
        for seed in 0..4 {
            let d = clutter_disagreement(seed, 0.01, tool, min_gap, max_tilt_deg);
            for (sum, part) in [(&mut total.octree_ray, d.octree_ray), (&mut total.point_cloud, d.point_cloud)] {
                sum.total += part.total;
                sum.truly_clear += part.truly_clear;
                sum.false_collisions += part.false_collisions;
                sum.missed_collisions += part.missed_collisions;
            }
        }
        eprintln!(
            "tool radius {} mm, gaps >= {} mm, tilts <= {max_tilt_deg} deg: {total:?}",
            tool.shaft_radius_m * 1e3,
            min_gap * 1e3
        );
        eprintln!(
            "octree ray {:.1} %, sub-voxel {:.1} %",
            100.0 * total.octree_ray.disagreement_rate(),
            100.0 * total.point_cloud.disagreement_rate()
        );
        total
    }
}

// ---------------------------------------------------------------- CLI

#[cfg(feature = "cli")]
#[test]
fn grasps_command_prints_statistics_json_and_a_picture() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    // In folders that do not exist yet.
    let png = dir.path().join("pictures/new/grasps.png");
    let (cache_s, png_s) = (cache.to_str().unwrap(), png.to_str().unwrap());
    let out = avplug(&["grasps", "lightbulb", "--count", "150", "--cache", cache_s, "--json", "--png", png_s]);
    ok(&out);
    let grasps: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(grasps.len(), 150);
    for g in &grasps {
        let c: Vec<f64> = serde_json::from_value(g["contact"].clone()).unwrap();
        let a: Vec<f64> = serde_json::from_value(g["approach"].clone()).unwrap();
        let q = g["quality"].as_f64().unwrap();
        assert_eq!(c.len(), 3);
        assert!(((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() - 1.0).abs() < 1e-9);
        assert!((0.0..=1.0).contains(&q));
        // On the A19 bulb: inside its 60 x 60 x 110 mm box.
        assert!(c[0].abs() <= 0.031 && c[1].abs() <= 0.031 && (-0.001..=0.111).contains(&c[2]), "{c:?}");
    }
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1);
    // The picture: two 400 px panels with red and green dots on a grey bulb,
    // under a title band and beside a quality scale from red to green.
    let img = image::open(&png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w > 800 + 60 && h > 400 + 30, "{w} x {h}");
    let panels = image::imageops::crop_imm(&img, 0, h - 400, 800, 400).to_image();
    let green = panels.pixels().filter(|p| p[1] > 150 && p[0] < 100).count();
    let red = panels.pixels().filter(|p| p[0] > 180 && p[1] < 60).count();
    assert!(green > 200 && red > 50, "green {green} red {red}");
    assert_scale_beside(&img, 800);
    // Statistics from the cache: same grasps, histogram of 10 bins summing to the count.
    let out = avplug(&["grasps", "lightbulb", "--count", "150", "--cache", cache_s]);
    let text = ok(&out);
    assert!(text.contains("grasps      150"), "{text}");
    let counted: usize = text
        .lines()
        .filter(|l| l.trim_start().starts_with('['))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(counted, 150, "{text}");
    // Bad input fails with a message.
    let out = avplug(&["grasps", "no_such_object"]);
    assert!(fails(&out).contains("no_such_object"));
}

#[cfg(feature = "cli")]
#[test]
fn grasps_command_reads_mesh_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("box.obj");
    avplug::scene::write_obj(&path, &block([-0.03, -0.03, 0.0], [0.03, 0.03, 0.04])).unwrap();
    let out = avplug(&["grasps", path.to_str().unwrap(), "--count", "100", "--json"]);
    ok(&out);
    let grasps: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    // About half of a 6 cm box's surface lies a cup radius or more from an
    // edge: those grasps seal, the ones over an edge do not.
    let good = grasps.iter().filter(|g| g["quality"].as_f64().unwrap() >= 0.75).count();
    let bad = grasps.iter().filter(|g| g["quality"].as_f64().unwrap() < 0.25).count();
    assert!(good >= 30 && bad >= 15, "{good} good, {bad} bad of 100");
}

#[cfg(feature = "cli")]
#[test]
fn quality_map_command_writes_json_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    let out = avplug(&["quality-map", "lightbulb", "--count", "150", "--png", png.to_str().unwrap()]);
    ok(&out);
    let map: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(map["polar_bins"].as_u64(), Some(36));
    assert_eq!(map["azimuth_bins"].as_u64(), Some(72));
    let values: Vec<f64> = serde_json::from_value(map["values"].clone()).unwrap();
    assert_eq!(values.len(), 36 * 72);
    // An expected quality relative to the best direction: in [0, 1], peaking at 1.
    assert!(values.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    assert_eq!(values.iter().cloned().fold(0.0, f64::max), 1.0);
    assert_eq!(map["max_value"].as_f64(), Some(1.0));
    assert!(map["peak_density"].as_f64().is_some_and(|p| p > 0.0));
    // Cells of 8 px, with axes and their labels around them and the colour scale beside.
    let img = image::open(&png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w > 72 * 8 + 100 && h > 36 * 8 + 60, "{w} x {h}");
    let dark = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 90))
            .count()
    };
    // Tick labels and the axis names: dark text left of and below the cells.
    assert!(dark(0, 0, 50, h) > 200 && dark(0, h - 40, w, h) > 200, "no axis labels");
    assert_scale_beside(&img, w - 100);
}

/// A colour scale right of column `x0`: a strip holding both the red of q = 0 and the green of q = 1.
#[cfg(feature = "cli")]
fn assert_scale_beside(img: &image::RgbImage, x0: u32) {
    use avplug::grasp::quality_map::quality_colour;
    let (w, h) = img.dimensions();
    let strip: Vec<[u8; 3]> =
        (0..h).flat_map(|y| (x0..w).map(move |x| (x, y))).map(|(x, y)| img.get_pixel(x, y).0).collect();
    for q in [0.0, 1.0] {
        let want = quality_colour(q).0;
        let near = strip.iter().filter(|p| p.iter().zip(&want).all(|(a, b)| a.abs_diff(*b) <= 12)).count();
        assert!(near > 50, "q = {q}: {near} pixels of its colour in the scale");
    }
}

#[cfg(feature = "cli")]
#[test]
fn depth_survey_command_reports_answer_rates_and_refuses_unknown_targets() {
    let out = avplug(&["depth-survey", "--targets", "lightbulb", "--draws", "1", "--json"]);
    let surveys: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let s = &surveys[0];
    assert_eq!(s["target"], "lightbulb");
    let views = s["views"].as_u64().unwrap();
    // The robot's 7 x 19 grid; the bulb alone shows from nearly all of it.
    assert!(views > 100 && views <= 133, "{views}");
    for kind in ["exact", "quantised", "noisy"] {
        let rate = s[kind]["rate"].as_f64().unwrap();
        assert!(rate > 0.5 && rate <= 1.0, "{kind}: {rate}");
    }
    assert_eq!(s["quantisation"]["views"].as_u64(), Some(views));
    assert!(s["mesh"]["grasps"].as_u64().unwrap() > 0);
    assert!(s["per_view"].as_array().unwrap().iter().all(|v| v["target_pixels"].as_u64().unwrap() >= 200));
    let err = fails(&avplug(&["depth-survey", "--targets", "teapot"]));
    assert!(err.contains("teapot"), "{err}");
}

//! The SuctionNet-1Billion seal score (known answers on planes, steps, box
//! edges, spheres and cylinders), the rank correlation, and the CLI's
//! `--model suctionnet` and `--compare-models`.

use std::f64::consts::PI;

use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::compare::average_ranks;
use avplug::grasp::suctionnet::suction_frame;
use avplug::grasp::{
    spearman_rho, Gravity, RigidBody, ScoreStats, SealScore, SuctionCup, SuctionGrasp, SuctionModel, SuctionNetModel,
    SuctionNetParams,
};
use avplug::scene::shapes::{revolve, uv_sphere};
use avplug::Error;
use nalgebra::{Point3, UnitQuaternion, Vector3};

use crate::support::block;
#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok};

fn net(mesh: &TriangleMesh) -> SuctionNetModel {
    SuctionNetModel::new(mesh, SuctionNetParams::default()).unwrap()
}

fn score(mesh: &TriangleMesh, p: [f64; 3], n: [f64; 3]) -> SealScore {
    net(mesh).score(&Point3::from(p), &Vector3::from(n)).unwrap()
}

/// A 10 x 10 cm slab with its top face at z = 0.
fn slab() -> TriangleMesh {
    block([-0.05, -0.05, -0.02], [0.05, 0.05, 0.0])
}

/// A cylinder of `radius` about z, 120 mm long.
fn cylinder(radius: f64) -> TriangleMesh {
    revolve(&[(0.0, -0.06), (radius, -0.06), (radius, 0.06), (0.0, 0.06)], 256, |r, _, _| r).unwrap()
}

#[test]
fn a_plane_scores_one_whichever_way_its_normal_points() {
    let mesh = slab();
    // +z and -z are where SuctionNet's own frame divides by zero.
    for (p, n) in [([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), ([0.01, -0.01, -0.02], [0.0, 0.0, -1.0])] {
        let s = score(&mesh, p, n);
        assert_eq!((s.score, s.fit, s.deform), (1.0, 1.0, 1.0), "{s:?}");
        assert!(!s.collision && s.empty_bin.is_none() && s.heights.len() == 72);
        assert!(s.heights.iter().all(|h| h.abs() < 1e-12));
    }
    let side = block([-0.05, -0.05, -0.05], [0.05, 0.05, 0.05]);
    assert_eq!(score(&side, [0.05, 0.0, 0.0], [1.0, 0.0, 0.0]).score, 1.0);
}

#[test]
fn the_suction_frame_is_right_handed_and_follows_suctionnet_off_the_poles() {
    for n in [Vector3::z(), -Vector3::z(), Vector3::new(1e-12, 0.0, 1.0).normalize(), Vector3::new(0.3, -0.5, 0.8)] {
        let n = n.normalize();
        let (x, y, z) = suction_frame(&n);
        assert_eq!(z, n);
        for (a, b) in [(x, y), (y, z), (z, x)] {
            assert!(a.dot(&b).abs() < 1e-12 && (a.norm() - 1.0).abs() < 1e-12);
        }
        assert!((x.cross(&y) - z).norm() < 1e-12, "{n:?}");
    }
    let n = Vector3::new(0.3, -0.5, 0.8).normalize();
    let (_, y, _) = suction_frame(&n);
    assert!((y - Vector3::new(n.y, -n.x, 0.0).normalize()).norm() < 1e-12);
}

#[test]
fn an_axis_tilted_on_a_plane_loses_fit_and_deform_as_the_analysis_says() {
    // Axis tilted by a from the plane's normal: ring heights r tan(a) cos(theta),
    // so the variance is (r tan a)^2 / 2 and the steepest edge's ratio cos(a).
    let a: f64 = 0.2;
    let n = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a) * Vector3::z();
    let s = score(&slab(), [0.0, 0.0, 0.0], n.into());
    let r = 0.01;
    let fit = (-1e5 * (r * a.tan()).powi(2) / 2.0).exp();
    // Each bin keeps the highest of its rays, which widens the heights a little.
    assert!((s.fit - fit).abs() < 0.03, "fit {} against {fit}", s.fit);
    assert!((s.deform - a.cos()).abs() < 0.01, "deform {} against {}", s.deform, a.cos());
    assert!((s.score - s.fit * s.deform).abs() < 1e-15);
}

#[test]
fn a_ring_over_a_box_edge_has_empty_bins() {
    let cube = block([-0.025, -0.025, -0.025], [0.025, 0.025, 0.025]);
    // 5 mm from the edge the 10 mm ring hangs over it: the rays there miss.
    let s = score(&cube, [0.02, 0.0, 0.025], [0.0, 0.0, 1.0]);
    assert_eq!((s.score, s.fit, s.deform), (0.0, 0.0, 0.0));
    assert!(s.empty_bin.is_some() && s.heights.is_empty());
    // 12 mm from every edge the whole annulus (out to 11 mm) is on the face.
    assert_eq!(score(&cube, [0.013, 0.013, 0.025], [0.0, 0.0, 1.0]).score, 1.0);
}

#[test]
fn a_step_under_the_ring_deforms_it_by_the_step_and_a_tall_one_collides() {
    // A slab with a raised block beyond x = 4 mm: the ring's heights are 0
    // or h, and the two edges across the step have ideal / hypot(ideal, h).
    let ideal = SuctionNetParams::default().ideal_edge_length();
    assert!((ideal - 2.0 * 0.01 * (PI / 72.0).sin()).abs() < 1e-15);
    for (h, collides) in [(0.001, false), (0.006, true)] {
        let mut mesh = slab();
        mesh.append(&block([0.004, -0.05, -0.01], [0.05, 0.05, h]));
        let s = score(&mesh, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((s.deform - ideal / ideal.hypot(h)).abs() < 1e-12, "h {h}: {s:?}");
        let high = s.heights.iter().filter(|&&z| (z - h).abs() < 1e-12).count();
        assert_eq!(high + s.heights.iter().filter(|&&z| z.abs() < 1e-12).count(), 72);
        let f = high as f64 / 72.0;
        assert!((s.fit - (-1e5 * f * (1.0 - f) * h * h).exp()).abs() < 1e-12);
        assert!(f > 0.2 && f < 0.5, "{high} bins on the step");
        assert_eq!(s.collision, collides, "h {h}");
    }
}

#[test]
fn a_ball_scores_one_whatever_its_size_until_the_ring_misses_it() {
    // All ring heights on a ball are equal: SuctionNet's seal score does not
    // see uniform curvature, unlike Dex-Net's springs. Each bin keeps its
    // innermost ray, the highest on a convex surface.
    for radius in [0.01, 0.02, 0.03] {
        let ball = uv_sphere(Point3::origin(), radius, 256).unwrap();
        let s = score(&ball, [0.0, 0.0, radius], [0.0, 0.0, 1.0]);
        assert!(s.score > 0.99 && s.fit > 0.995, "R {radius}: {s:?}");
        let rho: f64 = 0.01 - 2.0 * 0.001 / 3.0;
        let sag = radius - (radius * radius - rho * rho).sqrt();
        assert!(s.heights.iter().all(|z| (z + sag).abs() < 2e-4), "R {radius}: sag {sag}, {:?}", &s.heights[..3]);
    }
    // Narrower than the annulus: every ray misses.
    let marble = uv_sphere(Point3::origin(), 0.008, 128).unwrap();
    let s = score(&marble, [0.0, 0.0, 0.008], [0.0, 0.0, 1.0]);
    assert!(s.score == 0.0 && s.empty_bin == Some(0));
}

#[test]
fn a_cylinder_loses_fit_and_flat_faces_beat_small_curves_under_both_models() {
    let radius = 0.02;
    let rod = cylinder(radius);
    let s = score(&rod, [radius, 0.0, 0.0], [1.0, 0.0, 0.0]);
    // Across the axis the ring falls by R - sqrt(R^2 - (r cos t)^2), 2.7 mm at most.
    assert!(s.fit < 0.97 && s.fit > 0.8, "{s:?}");
    assert!(s.deform < 0.99 && s.deform > 0.9, "{s:?}");
    let flat = score(&slab(), [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]).score;
    let thin = score(&cylinder(0.0125), [0.0125, 0.0, 0.0], [1.0, 0.0, 0.0]).score;
    assert!(flat > s.score && s.score > thin, "flat {flat}, 20 mm rod {}, 12.5 mm rod {thin}", s.score);
    // Dex-Net agrees on the order of the flat face and the rod.
    let dexnet = |mesh: TriangleMesh, c: [f64; 3], a: [f64; 3]| {
        let body = RigidBody::new(mesh, 0.05, Point3::origin()).unwrap();
        let m = SuctionModel::new(body, SuctionCup::default()).unwrap();
        m.quality_seeded(&Point3::from(c), &Vector3::from(a), Gravity::AlongApproach, 3).unwrap()
    };
    let flat_q = dexnet(block([-0.05, -0.05, -0.01], [0.05, 0.05, 0.01]), [0.0, 0.0, 0.01], [0.0, 0.0, -1.0]);
    let rod_q = dexnet(cylinder(radius), [radius, 0.0, 0.0], [-1.0, 0.0, 0.0]);
    assert!(flat_q > rod_q, "dexnet flat {flat_q}, rod {rod_q}");
}

#[test]
fn a_grasp_is_scored_with_its_axis_against_the_approach() {
    let m = net(&slab());
    let g = SuctionGrasp { contact: Point3::origin(), approach: -Vector3::z(), quality: 0.3 };
    assert_eq!(m.score_grasp(&g).unwrap().score, 1.0);
    let scores = m.score_grasps(&[g, SuctionGrasp { contact: Point3::new(0.048, 0.0, 0.0), ..g }]).unwrap();
    assert_eq!(scores.iter().map(|s| s.score).collect::<Vec<_>>(), [1.0, 0.0]);
}

#[test]
fn bad_parameters_and_axes_are_errors() {
    let d = SuctionNetParams::default();
    for (bad, what) in [
        (SuctionNetParams { radius_m: 0.0, ..d }, "radius_m"),
        (SuctionNetParams { radius_m: f64::NAN, ..d }, "radius_m"),
        (SuctionNetParams { bins: 2, ..d }, "bins"),
        (SuctionNetParams { band_half_width_m: 0.01, ..d }, "band_half_width_m"),
        (SuctionNetParams { fit_scale_per_m2: -1.0, ..d }, "fit_scale_per_m2"),
        (SuctionNetParams { collision_height_m: 0.0, ..d }, "collision_height_m"),
        (SuctionNetParams { radial_samples: 0, ..d }, "radial_samples"),
        (SuctionNetParams { angular_samples: 17, ..d }, "angular_samples"),
        (SuctionNetParams { collision_rings: 0, ..d }, "collision_rings"),
    ] {
        match SuctionNetModel::new(&slab(), bad) {
            Err(Error::InvalidInput { what: w, .. }) => assert_eq!(w, format!("suctionnet {what}")),
            other => panic!("{bad:?}: {other:?}"),
        }
    }
    let m = net(&slab());
    assert!(matches!(m.score(&Point3::origin(), &Vector3::zeros()), Err(Error::InvalidInput { .. })));
    assert!(matches!(m.score(&Point3::new(f64::NAN, 0.0, 0.0), &Vector3::z()), Err(Error::InvalidInput { .. })));
    let broken = TriangleMesh { vertices: vec![Point3::origin()], triangles: vec![[0, 1, 2]] };
    assert!(SuctionNetModel::new(&broken, d).is_err());
}

#[test]
fn spearman_uses_average_ranks_for_ties() {
    assert_eq!(average_ranks(&[0.5, 0.0, 0.5, 1.0]), [2.5, 1.0, 2.5, 4.0]);
    let a = [1.0, 2.0, 3.0, 4.0, 5.0];
    assert_eq!(spearman_rho(&a, &[2.0, 4.0, 8.0, 16.0, 32.0]).unwrap(), Some(1.0));
    assert_eq!(spearman_rho(&a, &[5.0, 4.0, 3.0, 2.0, 1.0]).unwrap(), Some(-1.0));
    // Ranks of b: 1, 2, 3.5, 5, 3.5; rho = 8 / sqrt(10 * 9.5).
    let rho = spearman_rho(&a, &[5.0, 6.0, 7.0, 8.0, 7.0]).unwrap().unwrap();
    assert!((rho - 8.0 / 95f64.sqrt()).abs() < 1e-12, "{rho}");
    assert_eq!(spearman_rho(&a, &[0.0; 5]).unwrap(), None);
    assert_eq!(spearman_rho(&[1.0], &[2.0]).unwrap(), None);
    assert!(spearman_rho(&a, &[1.0]).is_err());
    assert!(spearman_rho(&[1.0, f64::NAN], &[1.0, 2.0]).is_err());
    let stats = ScoreStats::of(&[0.0, 0.5, 0.75, 1.0]);
    assert_eq!((stats.count, stats.mean, stats.share_at_least_075, stats.share_zero), (4, 0.5625, 0.5, 0.25));
}

#[cfg(feature = "cli")]
#[test]
fn the_cli_scores_a_mesh_with_suctionnet_and_compares_the_models() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("box.obj");
    avplug::scene::write_obj(&path, &block([-0.05, -0.015, -0.075], [0.05, 0.015, 0.075])).unwrap();
    let p = path.to_str().unwrap();
    let text = ok(&avplug(&["grasps", p, "--count", "40", "--mass", "0.05", "--model", "suctionnet"]));
    assert!(text.contains("model       suctionnet") && text.contains("empty bin"), "{text}");
    let json: serde_json::Value =
        serde_json::from_str(&ok(&avplug(&["grasps", p, "--count", "40", "--model", "suctionnet", "--json"]))).unwrap();
    let grasps = json.as_array().unwrap();
    assert_eq!(grasps.len(), 40);
    for g in grasps {
        // A box face scores 1 away from its edges and 0 over them.
        let q = g["quality"].as_f64().unwrap();
        assert!((q == 1.0) != g["seal"]["empty_bin"].is_number() && q == g["seal"]["score"].as_f64().unwrap());
    }
    let out = ok(&avplug(&["grasps", p, "--count", "40", "--mass", "0.05", "--compare-models", "--json"]));
    let cmp: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(cmp["grasps"], 40);
    let rho = cmp["spearman_rho"].as_f64().unwrap();
    assert!(rho > 0.5 && rho <= 1.0, "{cmp}");
    let text = ok(&avplug(&["grasps", p, "--count", "40", "--mass", "0.05", "--compare-models"]));
    assert!(text.contains(&format!("spearman    {rho:.3}")), "{text}");
    assert!(fails(&avplug(&["grasps", p, "--model", "graspnet"])).contains("graspnet"));
    assert!(!fails(&avplug(&["grasps", p, "--compare-models", "--png", "x.png"])).is_empty());
}

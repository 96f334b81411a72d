//! `avplug crosscheck` and the comparison functions it is built from.

use avplug::backends::conformance::contours::{compare_morphology, hausdorff, random_grids};
use avplug::backends::conformance::map::{cell_centres, compare_occupancy_maps};
use avplug::backends::conformance::minkowski::{compare_minkowski, random_minkowski_cases, raster_iou};
use avplug::backends::conformance::{ScanFrame, Tolerances};
use avplug::geometry::{
    BinaryGrid, Contour, ContourTracer, Kernel, MinkowskiSum, Polygon, PolygonWithHoles, PureContours, PureMinkowski,
};
use avplug::map::{Aabb, InsertOptions, MapFactory, OccupancyMap, VoxelMap};
use nalgebra::{Point3, Vector3};

fn square(x0: f64, y0: f64, side: f64) -> Polygon {
    Polygon::from_xy(&[(x0, y0), (x0 + side, y0), (x0 + side, y0 + side), (x0, y0 + side)])
}

#[test]
fn hausdorff_and_raster_iou_have_known_answers() {
    assert_eq!(hausdorff(&[(0, 0), (3, 4)], &[(0, 0)]), 5.0);
    assert_eq!(hausdorff(&[(1, 1)], &[(1, 1)]), 0.0);
    assert_eq!(hausdorff(&[], &[]), 0.0);
    assert!(hausdorff(&[(0, 0)], &[]).is_infinite());
    // [0, 2]^2 against [0, 1] x [0, 2]: the right half differs.
    let a = [PolygonWithHoles::without_holes(square(0.0, 0.0, 2.0))];
    let b = [PolygonWithHoles::without_holes(Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)]))];
    assert!((raster_iou(&a, &b, 100) - 0.5).abs() < 1e-12);
    assert_eq!(raster_iou(&a, &a, 50), 1.0);
    let bounds = Aabb::new(Point3::new(0.0, 0.0, 0.0), Point3::new(0.05, 0.05, 0.01)).unwrap();
    let cells = cell_centres(&bounds, 0.02).unwrap();
    assert_eq!(cells.len(), 3 * 3 * 1);
    assert!((cells[0] - Point3::new(0.01, 0.01, 0.01)).norm() < 1e-12);
}

/// A Minkowski sum that forgets the holes: the harness must notice.
struct HolelessSum;
impl MinkowskiSum for HolelessSum {
    fn name(&self) -> &'static str {
        "holeless"
    }
    fn minkowski_sum(&self, region: &PolygonWithHoles, convex: &Polygon) -> avplug::Result<Vec<PolygonWithHoles>> {
        let outer = PolygonWithHoles::without_holes(region.outer.clone());
        Ok(PureMinkowski
            .minkowski_sum(&outer, convex)?
            .into_iter()
            .map(|p| PolygonWithHoles::without_holes(p.outer))
            .collect())
    }
}

/// Erosion and dilation one iteration short.
struct LazyMorphology(PureContours);
impl ContourTracer for LazyMorphology {
    fn name(&self) -> &'static str {
        "lazy"
    }
    fn contours(&self, grid: &BinaryGrid) -> avplug::Result<Vec<Contour>> {
        self.0.contours(grid)
    }
    fn erode(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> avplug::Result<BinaryGrid> {
        self.0.erode(grid, kernel, iterations.saturating_sub(1))
    }
    fn dilate(&self, grid: &BinaryGrid, kernel: Kernel, iterations: usize) -> avplug::Result<BinaryGrid> {
        self.0.dilate(grid, kernel, iterations.saturating_sub(1))
    }
}

/// Voxel maps with cells `scale` times the asked resolution.
struct ScaledVoxels(f64);
impl MapFactory for ScaledVoxels {
    fn name(&self) -> &'static str {
        "scaled voxel"
    }
    fn new_map(&self, resolution: f64) -> avplug::Result<Box<dyn OccupancyMap>> {
        Ok(Box::new(VoxelMap::new(self.0 * resolution)?))
    }
}

#[test]
fn comparisons_pass_an_implementation_against_itself_and_catch_a_wrong_one() {
    let tol = Tolerances::default();
    let cases = random_minkowski_cases(4, 8);
    assert!(cases.iter().any(|(r, _)| !r.holes.is_empty()));
    let same = compare_minkowski(&PureMinkowski, &PureMinkowski, &cases, &tol).unwrap();
    assert!(same.passed, "{same:?}");
    let wrong = compare_minkowski(&PureMinkowski, &HolelessSum, &cases, &tol).unwrap();
    assert!(!wrong.passed, "{wrong:?}");
    assert!(wrong.metrics.iter().any(|m| m.name == "IoU min" && m.value < 1.0 && !m.passed));

    let grids = random_grids(2, 20);
    assert!(compare_morphology(&PureContours::new(), &PureContours::new(), &grids, 1, &tol).unwrap().passed);
    let lazy = compare_morphology(&PureContours::new(), &LazyMorphology(PureContours::new()), &grids, 1, &tol).unwrap();
    assert!(!lazy.passed, "{lazy:?}");
    assert!(lazy.metrics.iter().any(|m| m.name == "erode/dilate cell disagreement" && !m.passed));

    // Maps: one cell-centred point per table cell gives 40 x 40 occupied
    // cells; a coarser map disagrees with the finer one on labels.
    let origin = Point3::new(0.005, 0.005, 0.6);
    let points: Vec<Point3<f64>> = (0..40)
        .flat_map(|i| (0..40).map(move |j| Point3::new(-0.195 + 0.01 * i as f64, -0.195 + 0.01 * j as f64, 0.005)))
        .collect();
    let frames = [ScanFrame { origin, points }];
    let bounds = Aabb::new(Point3::new(-0.2, -0.2, -0.02), Point3::new(0.2, 0.2, 0.1)).unwrap();
    let rays = [(origin, Vector3::new(0.0, 0.0, -1.0), 1.0)];
    let (fine, coarse) = (&ScaledVoxels(1.0), &ScaledVoxels(2.0));
    let opts = InsertOptions::default();
    let same = compare_occupancy_maps(fine, fine, 0.01, &opts, &frames, &bounds, &rays, &tol).unwrap();
    assert!(same.passed, "{same:?}");
    assert!(same.metrics.iter().any(|m| m.name == "occupied cells" && m.value == 1600.0), "{same:?}");
    assert!(!compare_occupancy_maps(fine, coarse, 0.01, &opts, &frames, &bounds, &rays, &tol).unwrap().passed);
}

#[cfg(feature = "cli")]
#[test]
#[cfg(feature = "native")]
fn cli_quick_crosscheck_passes_and_reports_every_component() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("crosscheck.json");
    let out = crate::support::avplug(&["crosscheck", "--quick", "--json", "--out", out_file.to_str().unwrap()]);
    crate::support::ok(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("crosscheck JSON");
    assert_eq!(
        report,
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&out_file).unwrap()).unwrap()
    );
    assert_eq!(report["passed"], true);
    assert_eq!(report["options"]["quick"], true);
    let components = report["components"].as_array().unwrap();
    let names: Vec<&str> = components.iter().map(|c| c["component"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["occupancy map", "minkowski sum", "contours", "morphology", "polygon fill", "depth render", "end to end"]
    );
    for c in components {
        assert!(c["cases"].as_u64().unwrap() > 0, "{c}");
        assert_eq!(c["passed"], true, "{c}");
        assert!(c["metrics"].as_array().unwrap().iter().all(|m| m["passed"] == true), "{c}");
    }
    assert!(!report["rollouts"].as_array().unwrap().is_empty());
    // The table form says the same.
    let table = crate::support::avplug(&["crosscheck", "--quick"]);
    let text = crate::support::ok(&table);
    assert!(text.contains("all components agree within tolerance"), "{text}");
}

/// Native and pure backends make the same decisions where they share them:
/// over 12 tier-3 scenes of the tabletop and the counter (the counter's
/// cabinet makes the policy move), at most a quarter of the rollouts
/// differ in steps, success or views (`Tolerances::rollout_disagreement`,
/// docs/conventions.md §8), the first move agrees in at least 10 of the
/// 12, and the success counts are within one of each other.
#[test]
#[cfg(feature = "native")]
fn native_and_pure_rollouts_agree_over_many_scenes() {
    use avplug::backends::BackendChoice;
    use avplug::experiment::crosscheck::{compare_rollouts, sample_scenes};
    use avplug::scene::EnvironmentKind;
    use avplug::sim::setup::{PolicyKind, RolloutSetup};
    let setup = |backends| RolloutSetup {
        backends,
        cache_dir: Some(crate::support::test_cache_dir().to_path_buf()),
        ..RolloutSetup::default()
    };
    let (native, pure) = (setup(BackendChoice::Native), setup(BackendChoice::Pure));
    let seeds: Vec<u64> = (0..6).map(|k| 7100 + k).collect();
    let mut scenes = sample_scenes(EnvironmentKind::Tabletop, 3, &seeds).unwrap();
    scenes.extend(sample_scenes(EnvironmentKind::Counter, 3, &seeds).unwrap());
    let tol = Tolerances::default();
    let (report, pairs) = compare_rollouts(&scenes, PolicyKind::Avplug, [&native, &pure], &tol).unwrap();
    assert_eq!(pairs.len(), 12);
    assert!(report.passed, "{report:?}\n{pairs:?}");
    assert!(pairs.iter().any(|[a, _]| a.steps > 1), "some rollout moves: {pairs:?}");
    let same_first_move = pairs
        .iter()
        .filter(|[a, b]| match (a.views.get(1), b.views.get(1)) {
            (Some(u), Some(v)) => (0..3).all(|i| (u[i] - v[i]).abs() <= tol.rollout_view_m),
            (None, None) => true,
            _ => false,
        })
        .count();
    assert!(same_first_move >= 10, "{same_first_move} of 12 first moves agree: {pairs:?}");
    let successes = |k: usize| pairs.iter().filter(|p| p[k].success).count() as i64;
    assert!((successes(0) - successes(1)).abs() <= 1, "{pairs:?}");
}

//! Fixtures only the benches use, and the tests' own (`tests/support.rs`,
//! as [`support`]): a grid of blobs, planner-like rays,
//! the map-insert timing loop and the planner benches' hidden scene.

use avplug::geometry::{BinaryGrid, SphericalAngles, View};
use avplug::map::{InsertOptions, OccupancyMap};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use support::{repo, test_cache_dir};

/// The tests' fixtures.
#[path = "../tests/support.rs"]
pub mod support;

/// 20 seeded blobs on a 400x400 grid: discs and rectangles, some with holes.
pub fn blobs() -> BinaryGrid {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let mut g = BinaryGrid::new(400, 400);
    for i in 0..20 {
        let (cx, cy) = (rng.random_range(30..370) as i64, rng.random_range(30..370) as i64);
        let r = rng.random_range(8..28) as i64;
        for y in (cy - r).max(0)..(cy + r).min(400) {
            for x in (cx - r).max(0)..(cx + r).min(400) {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                let inside = if i % 2 == 0 { d2 <= r * r } else { true };
                let hole = i % 5 == 0 && d2 <= (r / 3).pow(2);
                if inside && !hole {
                    g.set(x as usize, y as usize, true);
                }
            }
        }
    }
    g
}

/// Planner-like ray queries over the synthetic frame's table: from just
/// above the worksurface outward over the upper hemisphere (seeded).
pub fn planner_like_rays(seed: u64, count: usize) -> Vec<(Point3<f64>, Vector3<f64>)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let origin = Point3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), 0.015);
            let (polar, azimuth) = (rng.random_range(0.0..85f64.to_radians()), rng.random_range(-1.6..1.6));
            (origin, Vector3::new(polar.sin() * f64::cos(azimuth), polar.sin() * f64::sin(azimuth), polar.cos()))
        })
        .collect()
}

/// Times inserting `points` seen from `eye` into a fresh map from `new_map`,
/// one map per iteration made outside the timed part.
pub fn bench_insert<M: OccupancyMap>(
    b: &mut criterion::Bencher, new_map: impl Fn() -> M, points: &[Point3<f64>], eye: Point3<f64>,
    options: &InsertOptions,
) {
    b.iter_batched(
        new_map,
        |mut map| {
            map.insert_point_cloud(std::hint::black_box(points), eye, options).unwrap();
            map
        },
        criterion::BatchSize::PerIteration,
    )
}

/// `scenes/test/hidden.toml` as the planner benches use it: the scene, the
/// default rollout setup (grasp sets cached in the temp dir), the target and
/// its workspace.
pub struct HiddenScene {
    pub sim: avplug::scene::SimScene,
    pub setup: avplug::sim::setup::RolloutSetup,
    pub target: avplug::planner::TargetKnowledge,
    pub workspace: avplug::planner::Workspace,
}

impl HiddenScene {
    /// The scene, rendered with `backends`' ray casters.
    pub fn load(backends: &avplug::backends::Backends) -> Self {
        use avplug::sim::setup::{prepare_target, RolloutSetup};
        let sim =
            avplug::scene::SimScene::load(&repo("scenes/test/hidden.toml"), backends.ray_casters.clone()).unwrap();
        let setup = RolloutSetup { cache_dir: Some(test_cache_dir().to_path_buf()), ..RolloutSetup::default() };
        let target = prepare_target(&sim, &setup).unwrap();
        let workspace = avplug::sim::world::workspace_of(&sim).unwrap();
        HiddenScene { sim, setup, target, workspace }
    }

    /// The view from `(polar, azimuth)` at the worksurface centre, its whole
    /// observation and the oracle's grasps on it.
    pub fn observe(&self, polar: f64, azimuth: f64) -> (View, avplug::sensor::Frame, Vec<avplug::grasp::SuctionGrasp>) {
        use avplug::planner::{ObservationUse, World};
        let view = View::on_sphere(
            &self.workspace.sphere,
            SphericalAngles { polar_deg: polar, azimuth_deg: azimuth },
            Point3::origin(),
        );
        let obstacles = self.sim.obstacle_caster().unwrap();
        let (oracle, tool) = (self.setup.oracle, self.setup.tool);
        let mut world =
            avplug::sim::world::SimWorld::new(&self.sim, obstacles, self.target.grasps.clone(), oracle, tool, 0.75)
                .unwrap();
        let observation = world.observe(&view, &ObservationUse::EVERYTHING).unwrap();
        let grasps = world.plan_grasps(&view, &observation).unwrap();
        (view, observation, grasps)
    }
}

//! The occupancy-map kit: the same scans into two maps, then labels at every
//! cell centre of a box and ray outcomes under both unknown policies.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ComponentReport, Metric, ScanFrame, Tolerances};
use crate::map::{Aabb, InsertOptions, MapFactory, Occupancy, RayBatches, RayOutcome, UnknownPolicy};
use crate::{Error, Result};

/// Inserts the same `frames` into a map from each factory (at `resolution`,
/// with `options`), then compares the labels at every cell centre of
/// `query_box` and the outcomes of `rays` (`(origin, direction, range)`)
/// under both unknown policies.
pub fn compare_occupancy_maps(
    make_a: &dyn MapFactory, make_b: &dyn MapFactory, resolution: f64, options: &InsertOptions, frames: &[ScanFrame],
    query_box: &Aabb, rays: &[(Point3<f64>, Vector3<f64>, f64)], tol: &Tolerances,
) -> Result<ComponentReport> {
    let (mut a, mut b) = (make_a.new_map(resolution)?, make_b.new_map(resolution)?);
    for f in frames {
        a.insert_point_cloud(&f.points, f.origin, options)?;
        b.insert_point_cloud(&f.points, f.origin, options)?;
    }
    let probes = cell_centres(query_box, resolution)?;
    let (la, lb) = (a.classify_many(&probes)?, b.classify_many(&probes)?);
    let differing = la.iter().zip(&lb).filter(|(x, y)| x != y).count();
    let count = |l: Occupancy| la.iter().filter(|&&x| x == l).count() as f64;
    let mut ray_total = 0usize;
    let mut ray_differing = 0usize;
    let mut distance_error = 0.0f64;
    for policy in [UnknownPolicy::Block, UnknownPolicy::PassThrough] {
        let (ra, rb) = (a.cast_rays_with_ranges(rays, policy)?, b.cast_rays_with_ranges(rays, policy)?);
        for (x, y) in ra.iter().zip(&rb) {
            ray_total += 1;
            match (x, y) {
                (RayOutcome::Occupied { point: p, distance: d }, RayOutcome::Occupied { point: q, distance: e })
                | (RayOutcome::Unknown { point: p, distance: d }, RayOutcome::Unknown { point: q, distance: e })
                    if (p - q).norm() < resolution / 2.0 =>
                {
                    distance_error = distance_error.max((d - e).abs());
                }
                (RayOutcome::Clear, RayOutcome::Clear) => {}
                _ => ray_differing += 1,
            }
        }
    }
    let n = probes.len().max(1) as f64;
    Ok(ComponentReport::new(
        "occupancy map",
        frames.len(),
        vec![
            Metric::info("query cells", probes.len() as f64),
            Metric::info("occupied cells", count(Occupancy::Occupied)),
            Metric::info("free cells", count(Occupancy::Free)),
            Metric::at_most("label disagreement", differing as f64 / n, tol.voxel_label_disagreement),
            Metric::info("rays", ray_total as f64),
            Metric::at_most(
                "ray outcome disagreement",
                ray_differing as f64 / ray_total.max(1) as f64,
                tol.ray_outcome_disagreement,
            ),
            Metric::at_most("ray distance error max (m)", distance_error, tol.ray_distance_error_m),
        ],
    ))
}

/// Every cell centre (of the grid at `resolution` anchored at the origin) in `bounds`.
pub fn cell_centres(bounds: &Aabb, resolution: f64) -> Result<Vec<Point3<f64>>> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::invalid("resolution", format!("{resolution} must be positive")));
    }
    let range = |i: usize| ((bounds.min[i] / resolution).floor() as i64, (bounds.max[i] / resolution).floor() as i64);
    let (x, y, z) = (range(0), range(1), range(2));
    let cells = (x.1 - x.0 + 1) * (y.1 - y.0 + 1) * (z.1 - z.0 + 1);
    if cells > 50_000_000 {
        return Err(Error::invalid("query box", format!("{cells} cells at {resolution} m is too many")));
    }
    let c = |k: i64| (k as f64 + 0.5) * resolution;
    Ok((x.0..=x.1)
        .flat_map(|i| (y.0..=y.1).flat_map(move |j| (z.0..=z.1).map(move |k| Point3::new(c(i), c(j), c(k)))))
        .collect())
}

/// `count` seeded rays from random points of `bounds` in random directions,
/// with ranges of 0.05–0.8 m.
pub fn random_map_rays(seed: u64, bounds: &Aabb, count: usize) -> Vec<(Point3<f64>, Vector3<f64>, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |lo: f64, hi: f64| if hi > lo { rng.random_range(lo..hi) } else { lo };
    (0..count)
        .map(|_| {
            let o = Point3::new(
                draw(bounds.min.x, bounds.max.x),
                draw(bounds.min.y, bounds.max.y),
                draw(bounds.min.z, bounds.max.z),
            );
            let mut d = Vector3::new(draw(-1.0, 1.0), draw(-1.0, 1.0), draw(-1.0, 1.0));
            if d.norm() < 1e-3 {
                d = Vector3::z();
            }
            (o, d, draw(0.05, 0.8))
        })
        .collect()
}

//! Where the planner works: the view sphere, the allowed views and the
//! worksurface (§III-A), and how an observation updates the map (§IV-A).

use nalgebra::Point3;

use crate::geometry::{ViewBounds, ViewSphere};
use crate::grasp::gripper::Extraction;
use crate::map::{Aabb, InsertOptions, OccupancyMap};
use crate::planner::PlannerConfig;
use crate::scene::Environment;
use crate::sensor::Frame;
use crate::{Error, Result};

/// The part of the world the planner may use: where views may be and where
/// objects rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// The view sphere V.
    pub sphere: ViewSphere,
    /// Allowed views on it.
    pub bounds: ViewBounds,
    /// Half extents of the worksurface (x, y), metres.
    pub half_size: [f64; 2],
    /// How a grasped target leaves the clutter, for the point check
    /// ([`crate::scene::Environment::extraction`]).
    pub extraction: Extraction,
}

impl Workspace {
    /// The box above the worksurface that map updates are limited to.
    pub fn map_bounds(&self, height: f64, pad: f64, resolution: f64) -> Result<Aabb> {
        Aabb::new(
            Point3::new(-self.half_size[0] - pad, -self.half_size[1] - pad, -2.0 * resolution),
            Point3::new(self.half_size[0] + pad, self.half_size[1] + pad, height),
        )
    }

    /// The box whose map leaves pictures and recordings show: the map's box
    /// with 20 cm (and four cells) around the worksurface, so occluders at
    /// its edge are in view.
    pub fn shown_map_bounds(&self, config: &PlannerConfig) -> Result<Aabb> {
        let pad = config.resolution * 4.0 + 0.2;
        self.map_bounds(config.workspace_height, pad, config.resolution)
    }
}

impl Workspace {
    /// The planner's view of an environment: its worksurface, view sphere,
    /// allowed views and extraction, with optional overrides (a real robot's sphere and
    /// reach). Errors if the bounds are invalid or the sphere does not clear
    /// the worksurface's corners.
    pub fn of_environment(
        env: &Environment, radius: Option<f64>, polar_deg: Option<[f64; 2]>, azimuth_deg: Option<[f64; 2]>,
    ) -> Result<Self> {
        let bounds = ViewBounds {
            polar_deg: polar_deg.unwrap_or(env.view_bounds.polar_deg),
            azimuth_deg: azimuth_deg.unwrap_or(env.view_bounds.azimuth_deg),
        };
        bounds.validate()?;
        let radius = radius.unwrap_or(env.sphere_radius);
        let [wx, wy] = env.worksurface;
        let half_diagonal = 0.5 * (wx * wx + wy * wy).sqrt();
        if !(radius.is_finite() && radius > half_diagonal) {
            return Err(Error::invalid(
                "sphere radius",
                format!("{radius} m must be finite and clear the worksurface's corners ({half_diagonal:.3} m away)"),
            ));
        }
        Ok(Workspace {
            sphere: ViewSphere::new(radius)?,
            bounds,
            half_size: [wx / 2.0, wy / 2.0],
            extraction: env.extraction(),
        })
    }
}

/// Inserts an observation into `map` (§IV-A): deprojects the depth with the
/// intrinsics and camera pose and inserts it with the camera as sensor origin,
/// limited to the workspace box (padded by `pad`) when so configured, and to
/// the configured `max_range` (farther returns carve free space only).
pub fn insert_observation(
    map: &mut dyn OccupancyMap, observation: &Frame, config: &PlannerConfig, workspace: &Workspace, pad: f64,
) -> Result<()> {
    MapInsert::of(observation, config, workspace, pad)?.apply(map)
}

/// One observation's map update, prepared (validated and deprojected) but
/// not yet applied: a policy that needs its map only now and then can queue
/// these and apply them in order when it does, with the same resulting map.
#[derive(Debug, Clone)]
pub struct MapInsert {
    points: Vec<Point3<f64>>,
    origin: Point3<f64>,
    options: InsertOptions,
}

impl MapInsert {
    /// The update `observation` makes under `config` (see [`insert_observation`]).
    pub fn of(observation: &Frame, config: &PlannerConfig, workspace: &Workspace, pad: f64) -> Result<Self> {
        observation.validate()?;
        let points = observation.depth.deproject_strided(
            &observation.intrinsics,
            &observation.world_from_camera,
            None,
            config.insert_stride,
        )?;
        let origin = Point3::from(observation.world_from_camera.translation.vector);
        let bounds = if config.limit_to_workspace {
            Some(workspace.map_bounds(config.workspace_height, pad, config.resolution)?)
        } else {
            None
        };
        Ok(MapInsert {
            points,
            origin,
            options: InsertOptions { max_range: config.max_range, discretize: config.discretize, bounds },
        })
    }

    /// Inserts the points into `map`.
    pub fn apply(&self, map: &mut dyn OccupancyMap) -> Result<()> {
        map.insert_point_cloud(&self.points, self.origin, &self.options)
    }
}

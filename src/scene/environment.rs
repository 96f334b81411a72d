//! The environments of the paper's simulated scenes (§V-B) as real geometry.
//!
//! World frame (docs/conventions.md §1): origin at the centre of the worksurface, z up, the
//! worksurface top at z = 0. The camera and the robot are on the +x side
//! (azimuths in [-90, 90] deg put the camera at x >= 0), looking toward -x.
//!
//! - **Tabletop**: a 1.2 m x 1.2 m table slab, 40 mm thick, top at z = 0.
//! - **Counter**: a counter top at z = 0 against a back wall at
//!   x = -(worksurface/2 + 50 mm), with a cabinet hanging from the wall above
//!   it. The cabinet's underside sits 5 mm above the highest camera position
//!   the view bounds allow (`r cos(polar_min)`: 0.349 m for the paper's
//!   polar >= 55 deg at r = 0.6 m) and it reaches out past the view sphere, so
//!   every camera position on V with a polar angle below about 54.4 deg is
//!   inside the cabinet: those views, and approaches from there, are blocked
//!   by geometry, not only by the bounds. Allowed views see under it.
//! - **Robot**: the counter as the paper's robot met it (§V-E): the same
//!   pieces under the robot's kinematic bounds, polar 45–75 deg, azimuth
//!   ±45 deg, on a 0.5 m view sphere (cabinet underside at 0.359 m).
//! - **Shelf**: one bay of a shelf unit, open toward +x: the bay's floor
//!   board is the worksurface (top at z = 0), with a back wall at
//!   x = -(worksurface/2 + 25 mm), side walls 25 mm beside the worksurface
//!   and a board above; every board ends at the front face
//!   x = worksurface/2 + 25 mm. The board above sits 30 mm (more than the
//!   tool's radius) above the highest camera position the bounds allow, so
//!   every camera height fits between the floor and that board, and an
//!   approach from an allowed view, which never rises above the camera,
//!   passes under it. The bounds (polar 60 to 90 deg, azimuth -40 to 40
//!   deg) keep every camera position in front of the front face, and the
//!   line of sight from each to the bay's centre passes the side walls'
//!   front edges with room for the tool; [`Environment::validate`] refuses
//!   bounds that do not.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::geometry::{TriangleMesh, ViewBounds};
use crate::grasp::gripper::Extraction;
use crate::sensor::Intrinsics;
use crate::{Error, Result};

crate::named::named_enum! {
    "environment";
    /// Which environment a scene is set in.
    pub enum EnvironmentKind {
        /// A table: views from polar 0 to 85 deg.
        Tabletop = "tabletop",
        /// A counter with a back wall and a cabinet above: views from polar 55 to 85 deg.
        Counter = "counter",
        /// The counter with the physical robot's bounds (§V-E): polar 45 to 75
        /// deg, azimuth -45 to 45 deg, view sphere radius 0.5 m.
        Robot = "robot",
        /// A shelf bay open toward +x: views from polar 60 to 90 deg, azimuth -40 to 40 deg.
        Shelf = "shelf",
    }
}

impl EnvironmentKind {
    /// The paper's allowed views in this environment (the shelf's are
    /// avplug's, see [`ViewBounds::SHELF`]).
    pub fn default_view_bounds(self) -> ViewBounds {
        match self {
            EnvironmentKind::Tabletop => ViewBounds::TABLETOP,
            EnvironmentKind::Counter => ViewBounds::COUNTER,
            EnvironmentKind::Robot => ViewBounds::ROBOT,
            EnvironmentKind::Shelf => ViewBounds::SHELF,
        }
    }

    /// The view sphere's radius in this environment, metres.
    pub fn default_sphere_radius(self) -> f64 {
        match self {
            EnvironmentKind::Robot => ROBOT_SPHERE_RADIUS,
            _ => DEFAULT_SPHERE_RADIUS,
        }
    }

    /// How the ground truth and the planners' point checks extract a grasped
    /// target here.
    ///
    /// Tabletop and counter: straight up 0.15 m, the paper's simulation
    /// ("extracts the grasped target with an upward motion", §IV-E, Fig.
    /// 3(e)); their Table I cells are the paper's.
    ///
    /// Robot and shelf: either way out, whichever is clear (a lift of
    /// 0.15 m, or a 0.15 m retreat along the approach), as an arm whose
    /// motion planner may take either path out. Neither alone fits: the
    /// robot's cabinet and the shelf's board sit 5 mm and 30 mm above the
    /// highest camera position, so a straight lift meets them at the
    /// steeper approaches; a retreat drags the target's unseen lower part
    /// through the clutter in front of it (in the noisy Table II run at
    /// seed 0, 401 of the 435 failed attempts of tier 1 were the target's
    /// retreat), and in the shelf's tier 3 example scene a retreat is
    /// blocked from every grid view. docs/reproduction.md gives the runs.
    pub fn default_extraction(self) -> Extraction {
        match self {
            EnvironmentKind::Tabletop | EnvironmentKind::Counter => Extraction::lift(0.15),
            EnvironmentKind::Robot | EnvironmentKind::Shelf => Extraction::either(0.15, 0.15),
        }
    }

    /// Whether the environment is the counter with its back wall and cabinet.
    pub fn has_cabinet(self) -> bool {
        matches!(self, EnvironmentKind::Counter | EnvironmentKind::Robot)
    }
}

/// An environment with its data: worksurface, view sphere, allowed views and
/// camera. The defaults are the paper's (§V-B).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Environment {
    /// Which environment.
    pub kind: EnvironmentKind,
    /// Worksurface size `[x, y]` in metres, centred on the origin.
    pub worksurface: [f64; 2],
    /// Radius of the view sphere V, metres.
    pub sphere_radius: f64,
    /// Allowed slice of V.
    pub view_bounds: ViewBounds,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// The extraction, when a scene file sets one; `None`: the kind's
    /// ([`EnvironmentKind::default_extraction`]). See [`Environment::extraction`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extraction: Option<Extraction>,
}

/// The paper's worksurface: 0.4 m x 0.4 m.
pub const DEFAULT_WORKSURFACE: [f64; 2] = [0.4, 0.4];
/// The paper's simulated view sphere radius, metres.
pub const DEFAULT_SPHERE_RADIUS: f64 = 0.6;
/// The paper's physical robot's view sphere radius, metres (§V-E).
pub const ROBOT_SPHERE_RADIUS: f64 = 0.5;
/// Thickness of the table and counter slabs, metres.
pub const SLAB_THICKNESS: f64 = 0.04;
/// Clearance between the highest allowed camera position and the cabinet's underside, metres.
pub const CABINET_CLEARANCE: f64 = 0.005;
/// Thickness of the shelf's boards and walls, metres.
pub const SHELF_BOARD_THICKNESS: f64 = 0.02;
/// Gap between the worksurface's edges and the shelf's walls and front face, metres.
pub const SHELF_MARGIN: f64 = 0.025;
/// Clearance between the highest allowed camera position and the shelf's
/// board above, metres: more than the tool's radius (15 mm), so the tool
/// passes under the board on every approach from an allowed view.
pub const SHELF_BOARD_CLEARANCE: f64 = 0.03;
/// Least distance of every allowed camera position in front of the shelf's
/// front face, metres: the camera housing (15 mm radius) with as much again.
pub const SHELF_CAMERA_CLEARANCE: f64 = 0.03;
/// Least distance between a side wall's front edge and the line of sight
/// from an allowed camera position to the bay's centre, metres: the tool's
/// radius (15 mm) and 5 mm.
pub const SHELF_SIGHT_CLEARANCE: f64 = 0.02;
/// Gap objects keep below the board or cabinet above them, metres.
pub const HEADROOM_GAP: f64 = 0.02;

/// The shelf bay's interior, world frame: the box objects stand in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShelfBay {
    /// x of the back wall's front face (the bay's back).
    pub back_x: f64,
    /// x of the front face, where the boards end (the opening).
    pub front_x: f64,
    /// |y| of the side walls' inner faces.
    pub side_y: f64,
    /// z of the board above's underside.
    pub underside_z: f64,
}

impl Environment {
    /// `kind` with the paper's worksurface, sphere, view bounds and the default camera.
    pub fn new(kind: EnvironmentKind) -> Self {
        Environment {
            kind,
            worksurface: DEFAULT_WORKSURFACE,
            sphere_radius: kind.default_sphere_radius(),
            view_bounds: kind.default_view_bounds(),
            intrinsics: Intrinsics::default(),
            extraction: None,
        }
    }

    /// How a grasped target is extracted here: the scene's override, else
    /// the kind's ([`EnvironmentKind::default_extraction`], which says why).
    pub fn extraction(&self) -> Extraction {
        self.extraction.unwrap_or_else(|| self.kind.default_extraction())
    }

    /// Checks sizes, radius, bounds, intrinsics and the extraction.
    pub fn validate(&self) -> Result<()> {
        let [wx, wy] = self.worksurface;
        if !(wx.is_finite() && wy.is_finite() && wx > 0.0 && wy > 0.0) {
            return Err(Error::invalid("worksurface", format!("size [{wx}, {wy}] must be positive and finite")));
        }
        if !(self.sphere_radius.is_finite() && self.sphere_radius > 0.0) {
            return Err(Error::invalid("sphere radius", format!("{} must be positive and finite", self.sphere_radius)));
        }
        let half_diagonal = 0.5 * (wx * wx + wy * wy).sqrt();
        if self.sphere_radius <= half_diagonal {
            return Err(Error::invalid(
                "sphere radius",
                format!(
                    "{} m does not clear the worksurface's corners ({half_diagonal:.3} m away)",
                    self.sphere_radius
                ),
            ));
        }
        self.view_bounds.validate()?;
        self.intrinsics.validate()?;
        if let Some(e) = &self.extraction {
            e.validate()?;
        }
        if self.kind.has_cabinet() && self.view_bounds.polar_deg[0] <= 0.0 {
            return Err(Error::invalid("view bounds", "a counter's cabinet needs a minimum polar angle above 0 deg"));
        }
        if self.kind == EnvironmentKind::Shelf {
            self.validate_shelf_views()?;
        }
        Ok(())
    }

    /// A shelf is seen only from in front of its opening and between its
    /// boards: polar angles in (0, 90] deg, azimuths within (-90, 90) deg,
    /// every allowed camera position at least [`SHELF_CAMERA_CLEARANCE`] in
    /// front of the front face, and the line of sight from each to the bay's
    /// centre at least [`SHELF_SIGHT_CLEARANCE`] inside the side walls'
    /// front edges.
    fn validate_shelf_views(&self) -> Result<()> {
        let [t0, t1] = self.view_bounds.polar_deg;
        let [f0, f1] = self.view_bounds.azimuth_deg;
        if t0 <= 0.0 || t1 > 90.0 {
            return Err(Error::invalid(
                "view bounds",
                format!("a shelf's polar range [{t0}, {t1}] must lie in (0, 90] deg: the camera stays between the floor and the board above"),
            ));
        }
        if f0 <= -90.0 || f1 >= 90.0 {
            return Err(Error::invalid(
                "view bounds",
                format!("a shelf's azimuth range [{f0}, {f1}] must lie within (-90, 90) deg: the opening faces +x"),
            ));
        }
        // x = r sin(t) cos(f) is least at the smallest polar angle (t <= 90)
        // and the largest |azimuth|.
        let widest = f0.abs().max(f1.abs()).to_radians();
        let nearest_x = self.sphere_radius * t0.to_radians().sin() * widest.cos();
        let bay = self.shelf_bay();
        if nearest_x < bay.front_x + SHELF_CAMERA_CLEARANCE {
            return Err(Error::invalid(
                "view bounds",
                format!(
                    "the shelf's allowed camera positions come within {:.3} m of its front face (x = {:.3} m), less than {SHELF_CAMERA_CLEARANCE} m: raise the minimum polar angle, narrow the azimuths or enlarge the sphere",
                    nearest_x - bay.front_x,
                    bay.front_x
                ),
            ));
        }
        // Seen from above, the line from a camera at azimuth f to the centre
        // runs along (cos f, sin f); its distance to the front edge of the
        // side wall on that side is side_y cos f - front_x sin |f|.
        let sight = bay.side_y * widest.cos() - bay.front_x * widest.sin();
        if sight < SHELF_SIGHT_CLEARANCE {
            return Err(Error::invalid(
                "view bounds",
                format!(
                    "from azimuth {:.1} deg the line of sight to the shelf's centre passes {:.3} m inside a side wall's front edge, less than {SHELF_SIGHT_CLEARANCE} m: narrow the azimuths",
                    widest.to_degrees(),
                    sight
                ),
            ));
        }
        Ok(())
    }

    /// The shelf bay's interior for this worksurface, sphere and bounds
    /// (whatever the kind; only the shelf builds it).
    pub fn shelf_bay(&self) -> ShelfBay {
        let [wx, wy] = self.worksurface;
        ShelfBay {
            back_x: -(wx / 2.0 + SHELF_MARGIN),
            front_x: wx / 2.0 + SHELF_MARGIN,
            side_y: wy / 2.0 + SHELF_MARGIN,
            underside_z: self.sphere_radius * self.view_bounds.polar_deg[0].to_radians().cos() + SHELF_BOARD_CLEARANCE,
        }
    }

    /// The height objects must stay below: the cabinet's or the board's
    /// underside less [`HEADROOM_GAP`]; `None` with nothing above.
    pub fn headroom(&self) -> Option<f64> {
        match self.kind {
            EnvironmentKind::Tabletop => None,
            EnvironmentKind::Counter | EnvironmentKind::Robot => Some(self.cabinet_underside() - HEADROOM_GAP),
            EnvironmentKind::Shelf => Some(self.shelf_bay().underside_z - HEADROOM_GAP),
        }
    }

    /// Height of the counter cabinet's underside: just above the highest
    /// camera position the bounds allow.
    pub fn cabinet_underside(&self) -> f64 {
        self.sphere_radius * self.view_bounds.polar_deg[0].to_radians().cos() + CABINET_CLEARANCE
    }

    /// The environment's geometry as named boxes (closed, outward-wound meshes).
    pub fn pieces(&self) -> Result<Vec<(&'static str, TriangleMesh)>> {
        self.validate()?;
        let r = self.sphere_radius;
        let [wx, wy] = self.worksurface;
        let t = SLAB_THICKNESS;
        Ok(match self.kind {
            EnvironmentKind::Tabletop => {
                let hx = (wx / 2.0 + 0.4).max(0.6);
                let hy = (wy / 2.0 + 0.4).max(0.6);
                vec![("table", box_mesh([-hx, -hy, -t], [hx, hy, 0.0]))]
            }
            EnvironmentKind::Counter | EnvironmentKind::Robot => {
                let wall_x = -(wx / 2.0 + 0.05);
                let reach = r + 0.05;
                let hy = (wy / 2.0).max(r) + 0.1;
                let under = self.cabinet_underside();
                vec![
                    ("counter", box_mesh([wall_x, -hy, -t], [reach, hy, 0.0])),
                    ("back wall", box_mesh([wall_x - 0.05, -hy, -t], [wall_x, hy, under + 0.4])),
                    ("cabinet", box_mesh([wall_x, -hy, under], [reach, hy, under + 0.3])),
                ]
            }
            EnvironmentKind::Shelf => {
                let ShelfBay { back_x, front_x, side_y, underside_z } = self.shelf_bay();
                let b = SHELF_BOARD_THICKNESS;
                let (outer_y, top) = (side_y + b, underside_z + b);
                vec![
                    ("shelf floor", box_mesh([back_x, -outer_y, -b], [front_x, outer_y, 0.0])),
                    ("back wall", box_mesh([back_x - b, -outer_y, -b], [back_x, outer_y, top])),
                    ("board above", box_mesh([back_x, -outer_y, underside_z], [front_x, outer_y, top])),
                    ("side wall -y", box_mesh([back_x, -outer_y, 0.0], [front_x, -side_y, underside_z])),
                    ("side wall +y", box_mesh([back_x, side_y, 0.0], [front_x, outer_y, underside_z])),
                ]
            }
        })
    }

    /// Every piece of [`Environment::pieces`] in one mesh.
    pub fn mesh(&self) -> Result<TriangleMesh> {
        let mut mesh = TriangleMesh::default();
        for (_, piece) in self.pieces()? {
            mesh.append(&piece);
        }
        Ok(mesh)
    }
}

/// A closed axis-aligned box from `lo` to `hi`, triangles wound
/// counter-clockwise seen from outside.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> TriangleMesh {
    let corner = |i: usize| {
        Point3::new(
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        )
    };
    let vertices = (0..8).map(corner).collect();
    // Corner index bits: x = 1, y = 2, z = 4.
    let quads: [[u32; 4]; 6] = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    TriangleMesh { vertices, triangles }
}

//! The backends: which implementation of each component trait a run uses,
//! chosen in one place.
//!
//! A [`Backends`] value holds the occupancy-map factory, the contour tracer,
//! the Minkowski sum and the ray-caster factory. [`Backends::native`] is
//! OctoMap, OpenCV, CGAL and Embree (feature `native`, through `src/ffi/`);
//! [`Backends::pure`] is the pure-Rust voxel map, contour tracer, i_overlay
//! sums and mesh ray caster. [`BackendChoice`] is the `--backends` switch
//! that picks one of them for every component at once, and
//! [`Backends::names`] says what ran, for `rollout --json` and `plan --json`.
//!
//! [`conformance`] holds per-component kits that check any implementation
//! of a component trait against another on the same inputs.

pub mod conformance;
#[cfg(feature = "native")]
pub mod native;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::geometry::{ContourTracer, MinkowskiSum, PureContours, PureMinkowski, SumFill};
use crate::map::{MapFactory, VoxelMaps};
use crate::render::{PureRayCasters, RayCasterFactory};
use crate::Result;

crate::named::named_enum! {
    "backend choice";
    /// Which backends a run uses: the value of `--backends`.
    #[derive(Default)]
    pub enum BackendChoice {
        /// OctoMap, OpenCV, CGAL and Embree (the default of a `native` build).
        #[cfg_attr(feature = "native", default)]
        Native = "native",
        /// The pure-Rust twins of each (the default without `native`).
        #[cfg_attr(not(feature = "native"), default)]
        Pure = "pure",
    }
}

impl BackendChoice {
    /// The backends this choice names.
    pub fn backends(self) -> Result<Backends> {
        match self {
            BackendChoice::Native => Backends::native(),
            BackendChoice::Pure => Ok(Backends::pure()),
        }
    }
}

/// One implementation of every component trait.
#[derive(Clone)]
pub struct Backends {
    /// Makes the occupancy maps (§IV-A).
    pub maps: Arc<dyn MapFactory>,
    /// Contour tracing and morphology (§IV-B).
    pub contours: Arc<dyn ContourTracer>,
    /// Minkowski sums (§IV-B).
    pub minkowski: Arc<dyn MinkowskiSum>,
    /// Builds the ray casters that render scenes and check tool paths.
    pub ray_casters: Arc<dyn RayCasterFactory>,
    /// How the location estimate fills its sums unless the planner's
    /// configuration says otherwise: native backends build CGAL's exact
    /// sums, the pure ones fill the exact decomposition (their i_overlay
    /// sums are the cross-check).
    pub location_sums: SumFill,
}

impl std::fmt::Debug for Backends {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Backends")
            .field("maps", &self.maps.name())
            .field("contours", &self.contours.name())
            .field("minkowski", &self.minkowski.name())
            .field("ray_casters", &self.ray_casters.name())
            .field("location_sums", &self.location_sums)
            .finish()
    }
}

impl Default for Backends {
    /// The build's default: native with the `native` feature, else pure.
    fn default() -> Self {
        #[cfg(feature = "native")]
        {
            native::backends()
        }
        #[cfg(not(feature = "native"))]
        {
            Backends::pure()
        }
    }
}

impl Backends {
    /// OctoMap, OpenCV, CGAL and Embree; an error in a build without the
    /// `native` feature.
    pub fn native() -> Result<Self> {
        #[cfg(feature = "native")]
        {
            Ok(native::backends())
        }
        #[cfg(not(feature = "native"))]
        {
            Err(crate::Error::invalid(
                "backends",
                "this build has no native backends (build with the `native` feature)",
            ))
        }
    }

    /// The pure-Rust voxel map, contour tracer, i_overlay sums and mesh ray caster.
    pub fn pure() -> Self {
        Backends {
            maps: Arc::new(VoxelMaps),
            contours: Arc::new(PureContours::new()),
            minkowski: Arc::new(PureMinkowski),
            ray_casters: Arc::new(PureRayCasters),
            location_sums: SumFill::Decomposed,
        }
    }

    /// How the location estimate fills its sums when the configuration
    /// asks for `configured` (`None`: these backends' own way).
    pub fn sum_fill(&self, configured: Option<SumFill>) -> SumFill {
        configured.unwrap_or(self.location_sums)
    }

    /// Which implementation runs each component when the configuration
    /// asks the location estimate to fill its sums as `sums` says.
    pub fn names(&self, sums: Option<SumFill>) -> BackendNames {
        BackendNames {
            map: self.maps.name().into(),
            contours: self.contours.name().into(),
            minkowski: self.sum_fill(sums).implementation(self.minkowski.as_ref()).into(),
            ray_caster: Some(self.ray_casters.name().into()),
        }
    }
}

/// The implementation of each component a run was given, as reports print
/// it. AVPLUG and its visibility variant run all four; GridSearch runs only
/// the map and the ray caster.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BackendNames {
    /// Occupancy map ("octomap", "voxel").
    pub map: String,
    /// Contours and morphology ("opencv", "imageproc").
    pub contours: String,
    /// Minkowski sums of the location estimate ("cgal", "i_overlay", or
    /// "decomposed" for the exact decomposed fill, which runs no backend).
    pub minkowski: String,
    /// Ray casting and depth rendering ("embree", "parry3d"); `None` where
    /// nothing was rendered (planning from recorded frames).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ray_caster: Option<String>,
}

/// Versions of the linked native libraries, as `(library, version)`; empty
/// in a build without the `native` feature.
pub fn native_versions() -> Vec<(&'static str, String)> {
    #[cfg(feature = "native")]
    {
        native::versions()
    }
    #[cfg(not(feature = "native"))]
    {
        Vec::new()
    }
}

/// The outcome of one native bridge's known-answer check.
#[derive(Debug)]
pub struct BridgeCheck {
    /// The library ("octomap", "cgal", "opencv", "embree").
    pub library: &'static str,
    /// A one-line summary of what was checked, or the failure.
    pub outcome: Result<String>,
}

/// Every native bridge's known-answer check (`avplug selftest`); empty in a
/// build without the `native` feature.
pub fn selftest() -> Vec<BridgeCheck> {
    #[cfg(feature = "native")]
    {
        native::selftest::run()
    }
    #[cfg(not(feature = "native"))]
    {
        Vec::new()
    }
}

//! The one integration-test binary (every extra binary relinks the native libraries).

mod cli;

#[cfg(feature = "native")]
mod contour;
#[cfg(feature = "native")]
mod map;
#[cfg(feature = "native")]
mod minkowski;
mod planner;
#[cfg(feature = "native")]
mod render;
mod sensor;
mod backends;

//! The one integration-test binary (every extra binary relinks the native libraries).

#[cfg(feature = "native")]
mod map;
mod planner;
mod sensor;
mod contour;
mod minkowski;

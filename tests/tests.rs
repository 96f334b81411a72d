//! The one integration-test binary (every extra binary relinks the native libraries).

mod sensor;
mod grasp;

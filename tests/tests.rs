//! The one integration-test binary (every extra binary relinks the native libraries).

mod sensor;
#[cfg(feature = "native")]
mod render;

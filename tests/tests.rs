//! The one integration-test binary (every extra binary relinks the native libraries).

mod scene;
mod sensor;

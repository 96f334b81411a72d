//! Raw `cxx` bridges: the only `#[cxx::bridge]` modules in the crate, one per
//! native library. Private to the crate; safe wrappers live in the concept
//! modules (`map`, `geometry`, `render`) and never expose these types.

pub(crate) mod cgal;
pub(crate) mod embree;
pub(crate) mod octomap;
pub(crate) mod opencv;

//! Bridge to the octomap shim (`cpp/octomap.h`).

#[cxx::bridge(namespace = "avplug::octomap")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("avplug/cpp/octomap.h");

        /// Version string of the linked library.
        fn library_version() -> String;
    }
}

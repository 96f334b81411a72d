//! Bridge to the embree shim (`cpp/embree.h`).

#[cxx::bridge(namespace = "avplug::embree")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("avplug/cpp/embree.h");

        /// Version string of the linked library.
        fn library_version() -> String;
    }
}

//! Bridge to the cgal shim (`cpp/cgal.h`).

#[cxx::bridge(namespace = "avplug::cgal")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("avplug/cpp/cgal.h");

        /// Version string of the linked library.
        fn library_version() -> String;
    }
}

//! Bridge to the opencv shim (`cpp/opencv.h`).

#[cxx::bridge(namespace = "avplug::opencv")]
pub(crate) mod ffi {
    unsafe extern "C++" {
        include!("avplug/cpp/opencv.h");

        /// Version string of the linked library.
        fn library_version() -> String;
    }
}

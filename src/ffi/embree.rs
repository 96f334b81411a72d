//! Bridge to the Embree 3 shim (`cpp/embree.h`).
//!
//! Every function that can throw returns `Result`; validation failures carry
//! the `invalid input: <what>: <problem>` message that `Error::from_native`
//! turns into `Error::InvalidInput`.

#[cxx::bridge(namespace = "avplug::embree")]
pub(crate) mod ffi {
    /// A pinhole camera for `Scene::render_rows`.
    struct PinholeCamera {
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        /// `T_world_camera` as a row-major 3x4 matrix `[R | t]`.
        world_from_camera: [f64; 12],
    }

    unsafe extern "C++" {
        include!("avplug/cpp/embree.h");

        /// An `RTCDevice` reference.
        type Device;
        /// An `RTCScene` with a reference to its device.
        type Scene;

        /// Version string of the linked library.
        fn library_version() -> String;

        /// `rtcNewDevice(config)` with an error callback installed.
        fn new_device(config: &str) -> Result<UniquePtr<Device>>;
        /// A new, empty, robust scene on `device`; `build_quality` 0, 1, 2 is
        /// `RTC_BUILD_QUALITY_LOW`, `_MEDIUM`, `_HIGH` for the scene and its meshes.
        fn new_scene(device: &Device, build_quality: u8) -> Result<UniquePtr<Scene>>;

        /// Copies a triangle mesh (3 floats per vertex, 3 indices per
        /// triangle) into the scene under `geometry_id`.
        fn attach_triangle_mesh(
            self: Pin<&mut Scene>, geometry_id: u32, vertices: &[f32], indices: &[u32],
        ) -> Result<()>;
        /// Builds the acceleration structure; queries need it.
        fn commit(self: Pin<&mut Scene>) -> Result<()>;

        /// First hits of rays given as 8 floats each (origin, t_near,
        /// direction, t_far); misses have distance +inf and id `u32::MAX`,
        /// normals are raw geometric normals (3 floats per ray).
        fn intersect(
            self: &Scene, rays: &[f32], distance: &mut [f32], geometry_id: &mut [u32], primitive_id: &mut [u32],
            normal: &mut [f32],
        ) -> Result<()>;
        /// 1 where a ray's segment meets a surface, else 0.
        fn occluded(self: &Scene, rays: &[f32], occluded: &mut [u8]) -> Result<()>;
        /// Rays per coherent packet `render_rows` traces (16, 8 or 4).
        fn packet_width(self: &Scene) -> u32;
        /// Rows `[row_begin, row_end)` of a planar-depth, geometry-id and
        /// primitive-id render.
        fn render_rows(
            self: &Scene, camera: &PinholeCamera, row_begin: u32, row_end: u32, depth: &mut [f32], ids: &mut [u32],
            primitive_ids: &mut [u32],
        ) -> Result<()>;
    }
}

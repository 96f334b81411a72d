//! Bridge to the octomap shim (`cpp/octomap.h`): one shim class owning an
//! `octomap::OcTree`, queries as `&self` methods, inserts as `Pin<&mut>`.

#[cxx::bridge(namespace = "avplug::octomap")]
pub(crate) mod ffi {
    /// A point or direction (OctoMap stores coordinates as `float`).
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Vec3 {
        x: f64,
        y: f64,
        z: f64,
    }

    /// OctoMap's sensor model, as probabilities.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct SensorModelParams {
        prob_hit: f64,
        prob_miss: f64,
        occupancy_threshold: f64,
        clamping_min: f64,
        clamping_max: f64,
    }

    /// Arguments of one `insertPointCloud`.
    #[derive(Debug, Clone, Copy)]
    struct InsertParams {
        /// Sensor origin.
        origin: Vec3,
        /// `maxrange`; -1 for none.
        max_range: f64,
        /// Merge points per cell first.
        discretize: bool,
        /// Set OctoMap's BBX limit to `[bounds_min, bounds_max]` for this insert only.
        use_bounds: bool,
        bounds_min: Vec3,
        bounds_max: Vec3,
    }

    /// What `castRay` reported, plus facts about its end cell that tell an
    /// unknown cell from the maximum range (castRay returns false for both).
    #[derive(Debug, Clone, Copy)]
    struct RayReport {
        /// castRay's return value: true only on an occupied cell.
        hit: bool,
        /// The `end` point castRay wrote (a cell centre).
        end: Vec3,
        /// The end cell has a node (observed at least once).
        end_known: bool,
        /// The end cell is the cell containing the ray origin.
        end_is_start: bool,
    }

    /// One leaf from `begin_leafs_bbx`.
    #[derive(Debug, Clone, Copy)]
    struct LeafReport {
        center: Vec3,
        size: f64,
        occupied: bool,
    }

    /// Metric extent of the known cells; `empty` when the tree has no nodes.
    #[derive(Debug, Clone, Copy)]
    struct MetricBounds {
        empty: bool,
        min: Vec3,
        max: Vec3,
    }

    unsafe extern "C++" {
        include!("avplug/cpp/octomap.h");

        /// Version string of the linked library.
        fn library_version() -> String;

        /// Owner of one `octomap::OcTree`.
        type Tree;

        /// A new empty tree; throws on a resolution that is not finite and > 0.
        fn new_tree(resolution: f64) -> Result<UniquePtr<Tree>>;
        /// A tree from the bytes of a `.bt` file (`readBinary`).
        fn read_binary(data: &[u8]) -> Result<UniquePtr<Tree>>;

        /// Edge length of the smallest cell.
        fn resolution(self: &Tree) -> f64;
        /// Largest |coordinate| the tree's keys can address.
        fn coordinate_limit(self: &Tree) -> f64;
        /// Sets all five sensor-model parameters; throws if out of range.
        fn set_sensor_model(self: Pin<&mut Tree>, params: &SensorModelParams) -> Result<()>;
        /// `insertPointCloud` of `xyz` (flat x, y, z triples) with `params`.
        fn insert_point_cloud(self: Pin<&mut Tree>, xyz: &[f64], params: &InsertParams) -> Result<()>;
        /// Labels of the cells containing `xyz` (flat triples): -1 no node,
        /// 0 free, 1 occupied by the tree's threshold.
        fn classify(self: &Tree, xyz: &[f64], labels: &mut [i8]) -> Result<()>;
        /// One `castRay` with `maxRange = max_range` (> 0).
        fn cast_ray(
            self: &Tree, origin: &Vec3, direction: &Vec3, ignore_unknown: bool, max_range: f64,
        ) -> Result<RayReport>;
        /// Every leaf `begin_leafs_bbx(min, max)` visits.
        fn leaves_in_box(self: &Tree, min: &Vec3, max: &Vec3) -> Result<Vec<LeafReport>>;
        /// The tree as `.bt` bytes (`writeBinaryConst`: labels only, tree unchanged).
        fn write_binary(self: &Tree) -> Result<Vec<u8>>;
        /// `memoryUsage()` in bytes.
        fn memory_usage(self: &Tree) -> usize;
        /// `getNumLeafNodes()`.
        fn num_leaf_nodes(self: &Tree) -> usize;
        /// `getMetricMin` / `getMetricMax`.
        fn metric_bounds(self: &Tree) -> MetricBounds;
    }
}

// SAFETY: a `Tree` owns its `OcTree` exclusively (heap nodes reachable only
// from it, no thread-local or thread-affine state), so moving it to another
// thread is sound.
unsafe impl Send for ffi::Tree {}

// SAFETY: every method callable through `&Tree` (search, castRay, the leaf
// iterators, writeBinaryConst, memoryUsage, getNumLeafNodes and the const
// getMetricMin/Max) is a const member that only reads the tree: OctoMap has
// no `mutable` members and the const paths use no shared scratch buffers
// (the `keyrays` buffers belong to the insert paths, reachable only through
// `Pin<&mut Tree>`). Concurrent reads are therefore data-race free; Rust's
// borrow rules keep writes exclusive.
unsafe impl Sync for ffi::Tree {}

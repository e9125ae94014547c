//! The cxx bridge: plain shared structs and the shim's entry points (OpenVDB; OpenEXR's deep
//! images, which the `exr` crate cannot write). Nothing else in the
//! crate may name `ffi`; `src/vdb/mod.rs` wraps it in a typed, safe API.
//! Kept in its own file so that editing other Rust code does not rebuild the C++.

#[cxx::bridge(namespace = "pyrolight::vdb")]
pub(crate) mod ffi {
    /// One grid as described by the file's metadata (no voxels read).
    #[derive(Debug, Clone)]
    struct GridMeta {
        name: String,
        value_type: String,
        grid_class: String,
        /// `file_voxel_count` metadata, or -1 when the writer did not store it.
        file_voxel_count: i64,
        voxel_size: [f64; 3],
        /// Inclusive index bounds of the active voxels (`file_bbox_min/max`); min > max if empty.
        index_min: [i32; 3],
        index_max: [i32; 3],
        /// World bounds of the active voxels' extents (voxel i covers [i-1/2, i+1/2]).
        world_min: [f64; 3],
        world_max: [f64; 3],
        is_linear: bool,
        saved_as_half: bool,
        /// Row-vector OpenVDB matrix of the grid's linear map flattened row-major (= column-major
        /// of the column-vector index → world matrix); the identity for a non-linear transform.
        world_from_index: [f64; 16],
        /// Names of the grid's metadata entries (`class`, `file_voxel_count`, …), in file order.
        meta_names: Vec<String>,
    }

    /// A float grid copied out of OpenVDB: 8^3 leaf blocks plus active tiles.
    struct FloatGridData {
        name: String,
        background: f32,
        /// Row-vector OpenVDB matrix flattened row-major (= column-major of the column-vector
        /// matrix that maps index-space points to world space).
        world_from_index: [f64; 16],
        /// Origin (x, y, z) of each leaf, 3 ints per leaf.
        leaf_origins: Vec<i32>,
        /// 512 values per leaf, x-major (index = x*64 + y*8 + z, OpenVDB's order); inactive
        /// voxels are set to the background.
        leaf_values: Vec<f32>,
        /// Active tiles above leaf level: origin (3 ints), edge length, value.
        tile_origins: Vec<i32>,
        tile_sizes: Vec<i32>,
        tile_values: Vec<f32>,
        active_voxel_count: u64,
        file_voxel_count: i64,
        /// Statistics over active voxels (tiles counted per voxel).
        value_min: f32,
        value_max: f32,
        value_sum: f64,
        non_finite_count: u64,
    }

    /// A float grid to write (test fixtures): active voxels, active tiles, a transform.
    struct FloatGridSpec {
        name: String,
        background: f32,
        voxel_size: f64,
        /// Use a frustum (non-linear) transform instead of the linear `voxel_size` scale.
        frustum: bool,
        /// Active voxels: coordinates (3 ints each) and values.
        voxel_coords: Vec<i32>,
        voxel_values: Vec<f32>,
        /// Active tiles: origin (3 ints, multiple of `tile_size`), value; `tile_size` is 8^k
        /// (8 for internal level-1 tiles, 128 for level-2 tiles).
        tile_origins: Vec<i32>,
        tile_values: Vec<f32>,
        tile_size: i32,
        /// If not all zero: also write the metadata Blender's Mantaflow writer adds to every
        /// grid, `file_base_resolution` (this, vec3i) and `file_voxel_size` (float).
        base_resolution: [i32; 3],
    }

    /// A vec3s grid to write (test fixtures): active voxels and their vectors.
    struct VectorGridSpec {
        name: String,
        voxel_size: f64,
        /// OpenVDB's `staggered` grid class (a MAC grid: component c on the cell's −c face).
        staggered: bool,
        /// Active voxels: coordinates and vectors, 3 numbers each.
        voxel_coords: Vec<i32>,
        voxel_values: Vec<f32>,
    }

    /// A string metadata entry (a grid's or the file's).
    struct MetaEntry {
        key: String,
        value: String,
    }

    /// A vec3s grid written beside the copied grids of a cache (`write_baked`).
    struct BakedVectorGrid {
        name: String,
        /// The copied grid whose transform this grid takes (its index space is that grid's).
        transform_of: String,
        /// Origin (x, y, z) of each 8^3 leaf, 3 ints per leaf.
        leaf_origins: Vec<i32>,
        /// 512 vectors per leaf, OpenVDB's voxel order (x*64 + y*8 + z), 3 floats each; a zero
        /// vector is left inactive (the grid is sparse where the values are).
        leaf_values: Vec<f32>,
        /// Saved as half floats.
        half: bool,
        metadata: Vec<MetaEntry>,
    }

    /// A deep image: per pixel (row-major, top row first) a sample count, and per sample R, G,
    /// B, A (premultiplied), Z and ZBack, interleaved, pixel by pixel.
    struct DeepImageData {
        width: u32,
        height: u32,
        counts: Vec<u32>,
        samples: Vec<f32>,
        /// Imath row-vector matrices (16 each; empty: not written).
        world_to_camera: Vec<f32>,
        world_to_ndc: Vec<f32>,
        /// Red, green, blue and white (x, y) (8 numbers; empty: not written).
        chromaticities: Vec<f32>,
        pixel_aspect: f32,
        metadata: Vec<MetaEntry>,
    }

    unsafe extern "C++" {
        include!("pyrolight/cpp/vdb_shim.h");

        fn list_grids(path: &str) -> Result<Vec<GridMeta>>;
        fn read_float_grids(path: &str, names: &[String]) -> Result<Vec<FloatGridData>>;
        /// The x, y and z components of a vec3s or vec3d grid, each as a float grid named
        /// `<name>.x` etc. (same leaves and tiles).
        fn read_vector_grid(path: &str, name: &str) -> Result<Vec<FloatGridData>>;
        /// Writes float and vector grids to one file (test fixtures).
        fn write_grids(path: &str, grids: &[FloatGridSpec], vector_grids: &[VectorGridSpec]) -> Result<()>;
        /// Reads every grid of `input` fully as `write_baked` copies them and checks each:
        /// its active voxels against its `file_voxel_count` metadata, no NaN or infinite value.
        fn check_bake_input(input: &str) -> Result<()>;
        /// Copies every grid of `input` as read (but one named `baked.name`), each checked as
        /// `check_bake_input` checks it, and writes them with `baked` to `output`; the file's
        /// metadata is the input's with `file_meta` set.
        fn write_baked(input: &str, output: &str, baked: &BakedVectorGrid, file_meta: &[MetaEntry]) -> Result<()>;
        /// Writes a deep scanline EXR (channels R, G, B, A, Z, ZBack, 32-bit float).
        fn write_deep_exr(path: &str, image: &DeepImageData) -> Result<()>;
        /// Reads a deep scanline EXR's R, G, B, A, Z, ZBack (absent channels read as 0).
        fn read_deep_exr(path: &str) -> Result<DeepImageData>;
    }
}

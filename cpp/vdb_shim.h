// The narrow C++ side of the bridge (OpenVDB, and OpenEXR's deep images). This header must
// include neither:
// cxx's generated code includes it, and keeping OpenVDB out keeps those builds fast.
// Every function here may fail and is declared `-> Result<..>` in src/vdb/bridge.rs,
// so any exception becomes a Rust error. Messages start with "<kind>: " (see
// src/vdb/mod.rs, `VdbError::from_shim`).
#pragma once
#include "rust/cxx.h"

namespace pyrolight {
namespace vdb {

struct GridMeta;
struct FloatGridData;
struct FloatGridSpec;
struct VectorGridSpec;
struct BakedVectorGrid;
struct MetaEntry;
struct DeepImageData;

rust::Vec<GridMeta> list_grids(rust::Str path);
rust::Vec<FloatGridData> read_float_grids(rust::Str path, rust::Slice<const rust::String> names);
rust::Vec<FloatGridData> read_vector_grid(rust::Str path, rust::Str name);
void write_grids(rust::Str path, rust::Slice<const FloatGridSpec> grids,
                 rust::Slice<const VectorGridSpec> vector_grids);
void check_bake_input(rust::Str input);
void write_baked(rust::Str input, rust::Str output, const BakedVectorGrid& baked,
                 rust::Slice<const MetaEntry> file_meta);
void write_deep_exr(rust::Str path, const DeepImageData& image);
DeepImageData read_deep_exr(rust::Str path);

}  // namespace vdb
}  // namespace pyrolight

// Writing a baked frame: every grid of the input cache copied as read (names, types,
// transforms, metadata) once each is checked whole and usable, plus one vec3s grid computed in
// Rust, on the transform of one of the copied grids. Its own translation unit, beside the
// fixture writer.
#include "pyrolight/cpp/vdb_shim.h"
#include "pyrolight/src/vdb/bridge.rs.h"

#include "pyrolight/cpp/allocation_budget.h"
#include "pyrolight/cpp/vdb_init.h"

#include <openvdb/openvdb.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <sys/stat.h>

namespace pyrolight {
namespace vdb {
namespace {

bool finite_value(float v) { return std::isfinite(v); }
bool finite_value(double v) { return std::isfinite(v); }
template <typename T>
bool finite_value(const openvdb::math::Vec3<T>& v) {
    return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// Active voxels (tiles counted per voxel) of `grid` whose value is NaN or infinite (any
// component), and whether its background is.
template <typename GridT>
std::pair<uint64_t, bool> non_finite(const GridT& grid) {
    uint64_t n = 0;
    for (auto it = grid.tree().cbeginValueOn(); it; ++it) {
        if (!finite_value(*it)) n += it.getVoxelCount();
    }
    return {n, !finite_value(grid.background())};
}

// Refuses a grid read from a cache that is not whole (its active voxels disagree with its
// `file_voxel_count` metadata: OpenVDB reads a cut grid as a partial tree) or that holds a NaN
// or infinite value (float, double and vector grids; `pyrolight info` counts a float grid's).
void check_copyable(const openvdb::GridBase& grid) {
    const std::string name = grid.getName();
    const uint64_t active = grid.activeVoxelCount();
    auto meta = grid.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
    if (meta && (meta->value() < 0 || uint64_t(meta->value()) != active)) {
        throw std::runtime_error("truncated: grid '" + name + "' has " + std::to_string(active) +
                                 " active voxels, its metadata says " + std::to_string(meta->value()));
    }
    std::pair<uint64_t, bool> bad{0, false};
    if (auto g = dynamic_cast<const openvdb::FloatGrid*>(&grid)) {
        bad = non_finite(*g);
    } else if (auto g = dynamic_cast<const openvdb::DoubleGrid*>(&grid)) {
        bad = non_finite(*g);
    } else if (auto g = dynamic_cast<const openvdb::Vec3SGrid*>(&grid)) {
        bad = non_finite(*g);
    } else if (auto g = dynamic_cast<const openvdb::Vec3DGrid*>(&grid)) {
        bad = non_finite(*g);
    }
    if (bad.first > 0) {
        throw std::runtime_error("bad_values: grid '" + name + "': " + std::to_string(bad.first) + " of its " +
                                 std::to_string(active) + " active voxels are NaN or infinite");
    }
    if (bad.second) {
        throw std::runtime_error("bad_values: grid '" + name + "': its background is NaN or infinite");
    }
}

// Every grid of `input`, read fully (no delayed loading) under the file's allocation budget,
// each checked by `check_copyable`, in file order; and the file's metadata. The caller has
// checked the grid descriptors against the file's size.
openvdb::GridPtrVec read_copyable(const std::string& input, openvdb::MetaMap::Ptr* meta_out) {
    init_once();
    struct stat st;
    if (::stat(input.c_str(), &st) != 0) throw std::runtime_error("missing: no such file");
    AllocationBudget budget(static_cast<uint64_t>(st.st_size));
    openvdb::GridPtrVec grids;
    try {
        openvdb::io::File in(input);
        in.open(/*delayLoad=*/false);
        if (meta_out) *meta_out = in.getMetadata();
        for (auto it = in.beginName(); it != in.endName(); ++it) {
            openvdb::GridBase::Ptr grid = in.readGrid(it.gridName());
            check_copyable(*grid);
            grids.push_back(grid);
        }
        in.close();
    } catch (const std::runtime_error& e) {
        const std::string what = e.what();
        if (what.rfind("truncated: ", 0) == 0 || what.rfind("bad_values: ", 0) == 0) throw;
        throw std::runtime_error("corrupt: " + input + ": " + what);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("corrupt: ") + input + ": " + e.what());
    }
    return grids;
}

}  // namespace

void check_bake_input(rust::Str input) { read_copyable(std::string(input), nullptr); }

void write_baked(rust::Str input_str, rust::Str output_str, const BakedVectorGrid& baked,
                 rust::Slice<const MetaEntry> file_meta) {
    init_once();
    const std::string input(input_str);
    const std::string name(baked.name);
    if (baked.leaf_values.size() != baked.leaf_origins.size() / 3 * 512 * 3 || baked.leaf_origins.size() % 3 != 0) {
        throw std::runtime_error("invalid: leaf origin and value counts differ");
    }
    openvdb::MetaMap::Ptr meta_in;
    openvdb::GridPtrVec grids;
    openvdb::math::Transform::Ptr transform;
    for (const auto& grid : read_copyable(input, &meta_in)) {
        if (!transform && grid->getName() == std::string(baked.transform_of)) {
            transform = grid->transform().copy();
        }
        // A grid of the baked grid's name (a cache baked before) is replaced.
        if (grid->getName() != name) {
            grids.push_back(grid);
        }
    }
    if (!transform) {
        throw std::runtime_error("grid_missing: no grid '" + std::string(baked.transform_of) + "' in " + input);
    }
    auto grid = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
    grid->setName(name);
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setVectorType(openvdb::VEC_INVARIANT);
    grid->setTransform(transform);
    grid->setSaveFloatAsHalf(baked.half);
    for (const auto& m : baked.metadata) {
        grid->insertMeta(std::string(m.key), openvdb::StringMetadata(std::string(m.value)));
    }
    auto acc = grid->getAccessor();
    const size_t leaves = baked.leaf_origins.size() / 3;
    for (size_t l = 0; l < leaves; ++l) {
        const openvdb::Coord origin(baked.leaf_origins[3 * l], baked.leaf_origins[3 * l + 1],
                                    baked.leaf_origins[3 * l + 2]);
        const float* v = baked.leaf_values.data() + l * 512 * 3;
        for (int i = 0; i < 512; ++i) {
            const float r = v[3 * i], g = v[3 * i + 1], b = v[3 * i + 2];
            if (r != 0.0f || g != 0.0f || b != 0.0f) {
                acc.setValueOn(origin.offsetBy(i >> 6, (i >> 3) & 7, i & 7), openvdb::Vec3s(r, g, b));
            }
        }
    }
    grids.push_back(grid);
    openvdb::MetaMap out_meta = meta_in ? *meta_in : openvdb::MetaMap();
    for (const auto& m : file_meta) {
        out_meta.removeMeta(std::string(m.key));
        out_meta.insertMeta(std::string(m.key), openvdb::StringMetadata(std::string(m.value)));
    }
    try {
        openvdb::io::File(std::string(output_str)).write(grids, out_meta);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("write: ") + e.what());
    }
}

}  // namespace vdb
}  // namespace pyrolight

// Reading: grid metadata, truncation checks and float grids copied out as leaf blocks and
// active tiles. The only translation unit (with writer.cc) that includes OpenVDB for reading.
#include "pyrolight/cpp/vdb_shim.h"
#include "pyrolight/src/vdb/bridge.rs.h"

#include "pyrolight/cpp/allocation_budget.h"
#include "pyrolight/cpp/vdb_init.h"

#include <openvdb/openvdb.h>
#include <openvdb/io/GridDescriptor.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <sys/stat.h>
#include <vector>

namespace pyrolight {
namespace vdb {
namespace {

[[noreturn]] void fail(const char* kind, const std::string& msg) {
    throw std::runtime_error(std::string(kind) + ": " + msg);
}

uint64_t file_size_or_fail(const std::string& path) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) fail("missing", "no such file");
    if (!S_ISREG(st.st_mode)) fail("not_vdb", "not a regular file");
    return static_cast<uint64_t>(st.st_size);
}

// Walks the header and grid descriptors the way io::File::open does, to learn where each
// grid's data ends. OpenVDB 10 itself accepts truncated files and returns partial trees.
class DescriptorScan : public openvdb::io::Archive {
public:
    void check(const std::string& path, uint64_t size) {
        std::ifstream is(path, std::ios::binary);
        if (!is) fail("missing", "cannot open file");
        is.exceptions(std::ios::failbit | std::ios::badbit | std::ios::eofbit);
        try {
            readHeader(is);
        } catch (const BudgetExceeded& e) {
            fail("corrupt", e.what());
        } catch (const std::exception& e) {
            fail("not_vdb", std::string("not an OpenVDB file (") + e.what() + ")");
        }
        if (!inputHasGridOffsets()) fail("corrupt", "file has no grid offsets (unsupported)");
        setFormatVersion(is);
        setLibraryVersion(is);
        setDataCompression(is);
        try {
            openvdb::MetaMap meta;
            meta.readMeta(is);
            const int32_t count = readGridCount(is);
            if (count < 0) fail("corrupt", "negative grid count");
            for (int32_t i = 0; i < count; ++i) {
                openvdb::io::GridDescriptor gd;
                gd.read(is);
                const int64_t end = gd.getEndPos();
                if (end < 0 || static_cast<uint64_t>(end) > size) {
                    fail("truncated", "grid '" + gd.gridName() + "' ends at byte " +
                                          std::to_string(end) + " but the file has " +
                                          std::to_string(size) + " bytes");
                }
                is.seekg(end, std::ios_base::beg);
            }
        } catch (const BudgetExceeded& e) {
            fail("corrupt", e.what());
        } catch (const std::runtime_error& e) {
            const std::string what = e.what();
            if (what.rfind("truncated:", 0) == 0 || what.rfind("corrupt:", 0) == 0) throw;
            fail("truncated", "grid descriptors end early (" + what + ")");
        } catch (const std::exception& e) {
            fail("truncated", std::string("grid descriptors end early (") + e.what() + ")");
        }
    }
};

// Opens a file of `size` bytes fully (no delayed loading, so errors surface here, not on
// render threads) after checking its descriptors against the file size. The caller holds an
// AllocationBudget for the file.
std::unique_ptr<openvdb::io::File> open_checked(const std::string& path, uint64_t size) {
    init_once();
    if (size == 0) fail("not_vdb", "file is empty");
    DescriptorScan().check(path, size);
    auto file = std::make_unique<openvdb::io::File>(path);
    try {
        file->open(false);
    } catch (const BudgetExceeded& e) {
        fail("corrupt", e.what());
    } catch (const std::exception& e) {
        fail("not_vdb", std::string("cannot open as OpenVDB (") + e.what() + ")");
    }
    return file;
}

int64_t meta_voxel_count(const openvdb::GridBase& grid) {
    auto m = grid.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
    return m ? m->value() : -1;
}

std::array<double, 3> to_array(const openvdb::Vec3d& v) { return {v.x(), v.y(), v.z()}; }

GridMeta describe(const openvdb::GridBase& grid) {
    GridMeta meta;
    meta.name = grid.getName();
    meta.value_type = grid.valueType();
    meta.grid_class = openvdb::GridBase::gridClassToString(grid.getGridClass());
    meta.file_voxel_count = meta_voxel_count(grid);
    const auto& xform = grid.transform();
    meta.voxel_size = to_array(xform.voxelSize());
    meta.is_linear = xform.isLinear();
    auto half = grid.getMetadata<openvdb::BoolMetadata>(openvdb::GridBase::META_SAVE_HALF_FLOAT);
    meta.saved_as_half = half ? half->value() : false;
    auto bmin = grid.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
    auto bmax = grid.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
    openvdb::Vec3i lo(1, 1, 1), hi(0, 0, 0);
    if (bmin && bmax) {
        lo = bmin->value();
        hi = bmax->value();
    }
    meta.index_min = {lo.x(), lo.y(), lo.z()};
    meta.index_max = {hi.x(), hi.y(), hi.z()};
    openvdb::Vec3d wmin(std::numeric_limits<double>::infinity());
    openvdb::Vec3d wmax(-std::numeric_limits<double>::infinity());
    if (lo.x() <= hi.x() && lo.y() <= hi.y() && lo.z() <= hi.z()) {
        for (int c = 0; c < 8; ++c) {
            const openvdb::Vec3d corner((c & 1) ? hi.x() + 0.5 : lo.x() - 0.5,
                                        (c & 2) ? hi.y() + 0.5 : lo.y() - 0.5,
                                        (c & 4) ? hi.z() + 0.5 : lo.z() - 0.5);
            const openvdb::Vec3d w = xform.indexToWorld(corner);
            wmin = openvdb::math::minComponent(wmin, w);
            wmax = openvdb::math::maxComponent(wmax, w);
        }
    } else {
        wmin = wmax = openvdb::Vec3d(0.0);
    }
    meta.world_min = to_array(wmin);
    meta.world_max = to_array(wmax);
    for (int i = 0; i < 16; ++i) meta.world_from_index[i] = (i % 5 == 0) ? 1.0 : 0.0;
    if (xform.isLinear()) {
        const openvdb::math::Mat4d m = xform.baseMap()->getAffineMap()->getMat4();
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) meta.world_from_index[r * 4 + c] = m(r, c);
    }
    for (auto it = grid.beginMeta(); it != grid.endMeta(); ++it) meta.meta_names.push_back(rust::String(it->first));
    return meta;
}

// Copies one scalar view of a grid (`value(v)`: the float, or one component of a vector) as
// leaf blocks and active tiles; the statistics are over that view's active values.
template <typename GridT, typename View>
FloatGridData copy_view(const GridT& grid, const std::string& name, View value) {
    FloatGridData out;
    out.name = name;
    const float bg = value(grid.background());
    out.background = bg;
    const openvdb::math::Mat4d m = grid.transform().baseMap()->getAffineMap()->getMat4();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out.world_from_index[r * 4 + c] = m(r, c);
    out.file_voxel_count = meta_voxel_count(grid);

    using TreeT = typename GridT::TreeType;
    const auto& tree = grid.tree();
    const size_t leaves = tree.leafCount();
    out.leaf_origins.reserve(leaves * 3);
    out.leaf_values.reserve(leaves * 512);
    float vmin = std::numeric_limits<float>::infinity();
    float vmax = -std::numeric_limits<float>::infinity();
    double vsum = 0.0;
    uint64_t active = 0, non_finite = 0;
    auto account = [&](float v, uint64_t n) {
        if (!std::isfinite(v)) {
            non_finite += n;
            return;
        }
        vmin = std::min(vmin, v);
        vmax = std::max(vmax, v);
        vsum += double(v) * double(n);
    };
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        out.leaf_origins.push_back(o.x());
        out.leaf_origins.push_back(o.y());
        out.leaf_origins.push_back(o.z());
        const auto& mask = leaf->getValueMask();
        const auto* data = leaf->buffer().data();
        for (openvdb::Index i = 0; i < TreeT::LeafNodeType::SIZE; ++i) {
            if (mask.isOn(i)) {
                const float v = value(data[i]);
                out.leaf_values.push_back(v);
                account(v, 1);
                ++active;
            } else {
                out.leaf_values.push_back(bg);
            }
        }
    }
    auto it = tree.cbeginValueOn();
    it.setMaxDepth(TreeT::ValueOnCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (!it.isTileValue()) continue;
        const openvdb::CoordBBox box = it.getBoundingBox();
        const openvdb::Coord o = box.min();
        const int edge = box.dim().x();
        out.tile_origins.push_back(o.x());
        out.tile_origins.push_back(o.y());
        out.tile_origins.push_back(o.z());
        out.tile_sizes.push_back(edge);
        const float v = value(*it);
        out.tile_values.push_back(v);
        const uint64_t n = uint64_t(edge) * edge * edge;
        account(v, n);
        active += n;
    }
    out.active_voxel_count = active;
    out.value_min = active > non_finite ? vmin : 0.0f;
    out.value_max = active > non_finite ? vmax : 0.0f;
    out.value_sum = vsum;
    out.non_finite_count = non_finite;
    return out;
}

FloatGridData copy_float_grid(const openvdb::FloatGrid& grid) {
    return copy_view(grid, grid.getName(), [](float v) { return v; });
}

// The x, y and z components of a vector grid, each as a float grid of the same topology.
template <typename GridT>
rust::Vec<FloatGridData> copy_components(const GridT& grid) {
    rust::Vec<FloatGridData> out;
    const char* axes[3] = {"x", "y", "z"};
    for (int c = 0; c < 3; ++c) {
        out.push_back(copy_view(grid, grid.getName() + "." + axes[c],
                                [c](const typename GridT::ValueType& v) { return float(v[c]); }));
    }
    return out;
}

// Opens `name` of an open file, or fails naming it.
openvdb::GridBase::Ptr read_named(openvdb::io::File& file, const std::string& name) {
    if (!file.hasGrid(name)) fail("grid_missing", "grid '" + name + "' not found");
    try {
        return file.readGrid(name);
    } catch (const std::exception& e) {
        fail("corrupt", "grid '" + name + "': " + e.what());
    }
}

void check_count(const std::string& name, const FloatGridData& data) {
    if (data.file_voxel_count >= 0 && static_cast<uint64_t>(data.file_voxel_count) != data.active_voxel_count) {
        fail("truncated", "grid '" + name + "' has " + std::to_string(data.active_voxel_count) +
                              " active voxels, its metadata says " + std::to_string(data.file_voxel_count));
    }
}

void check_linear(const std::string& name, const openvdb::GridBase& grid) {
    if (!grid.transform().isLinear()) {
        fail("non_linear", "grid '" + name + "' has a non-linear (" + grid.transform().mapType() + ") transform");
    }
}

}  // namespace

rust::Vec<GridMeta> list_grids(rust::Str path_str) {
    const std::string path(path_str);
    const uint64_t size = file_size_or_fail(path);
    AllocationBudget budget(size);
    auto file = open_checked(path, size);
    rust::Vec<GridMeta> out;
    try {
        auto grids = file->readAllGridMetadata();
        for (const auto& g : *grids) out.push_back(describe(*g));
    } catch (const BudgetExceeded& e) {
        fail("corrupt", std::string("grid metadata: ") + e.what());
    } catch (const std::exception& e) {
        fail("corrupt", std::string("cannot read grid metadata (") + e.what() + ")");
    }
    return out;
}

rust::Vec<FloatGridData> read_float_grids(rust::Str path_str,
                                          rust::Slice<const rust::String> names) {
    const std::string path(path_str);
    const uint64_t size = file_size_or_fail(path);
    AllocationBudget budget(size);
    auto file = open_checked(path, size);
    rust::Vec<FloatGridData> out;
    for (const auto& rname : names) {
        const std::string name(rname);
        openvdb::GridBase::Ptr base = read_named(*file, name);
        auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        if (!grid) {
            fail("not_float", "grid '" + name + "' has value type " + base->valueType() +
                                  ", expected float");
        }
        check_linear(name, *grid);
        FloatGridData data = copy_float_grid(*grid);
        check_count(name, data);
        out.push_back(std::move(data));
    }
    try {
        file->close();
    } catch (...) {
    }
    return out;
}

rust::Vec<FloatGridData> read_vector_grid(rust::Str path_str, rust::Str name_str) {
    const std::string path(path_str), name(name_str);
    const uint64_t size = file_size_or_fail(path);
    AllocationBudget budget(size);
    auto file = open_checked(path, size);
    openvdb::GridBase::Ptr base = read_named(*file, name);
    check_linear(name, *base);
    rust::Vec<FloatGridData> out;
    if (auto g = openvdb::gridPtrCast<openvdb::Vec3SGrid>(base)) {
        out = copy_components(*g);
    } else if (auto g = openvdb::gridPtrCast<openvdb::Vec3DGrid>(base)) {
        out = copy_components(*g);
    } else {
        fail("not_vector", "grid '" + name + "' has value type " + base->valueType() + ", expected vec3s or vec3d");
    }
    for (const auto& c : out) check_count(name, c);
    try {
        file->close();
    } catch (...) {
    }
    return out;
}

}  // namespace vdb
}  // namespace pyrolight

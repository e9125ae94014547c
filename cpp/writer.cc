// Writing float and vector grids for test fixtures. Its own translation unit: it
// instantiates OpenVDB's writers, which are slow to compile.
#include "pyrolight/cpp/vdb_shim.h"
#include "pyrolight/src/vdb/bridge.rs.h"

#include "pyrolight/cpp/vdb_init.h"

#include <openvdb/openvdb.h>

#include <mutex>
#include <stdexcept>
#include <string>

namespace pyrolight {
namespace vdb {
namespace {
openvdb::math::Transform::Ptr make_transform(const FloatGridSpec& spec) {
    if (spec.frustum) {
        const openvdb::BBoxd box(openvdb::Vec3d(0.0), openvdb::Vec3d(63.0));
        return openvdb::math::Transform::createFrustumTransform(box, 0.5, 1.0, spec.voxel_size);
    }
    return openvdb::math::Transform::createLinearTransform(spec.voxel_size);
}
}  // namespace

void write_grids(rust::Str path_str, rust::Slice<const FloatGridSpec> specs,
                 rust::Slice<const VectorGridSpec> vector_specs) {
    init_once();
    openvdb::GridPtrVec grids;
    for (const auto& spec : specs) {
        if (spec.voxel_coords.size() != spec.voxel_values.size() * 3 ||
            spec.tile_origins.size() != spec.tile_values.size() * 3) {
            throw std::runtime_error("invalid: coordinate and value counts differ");
        }
        auto grid = openvdb::FloatGrid::create(spec.background);
        grid->setName(std::string(spec.name));
        grid->setGridClass(openvdb::GRID_FOG_VOLUME);
        grid->setTransform(make_transform(spec));
        auto acc = grid->getAccessor();
        for (size_t i = 0; i < spec.voxel_values.size(); ++i) {
            const openvdb::Coord c(spec.voxel_coords[3 * i], spec.voxel_coords[3 * i + 1],
                                   spec.voxel_coords[3 * i + 2]);
            acc.setValueOn(c, spec.voxel_values[i]);
        }
        // Tile levels: 1 = 8^3 (in the lower internal nodes), 2 = 128^3, 3 = 4096^3 (root tiles).
        if (spec.tile_size != 8 && spec.tile_size != 128 && spec.tile_size != 4096) {
            throw std::runtime_error("invalid: tile_size must be 8, 128 or 4096");
        }
        const openvdb::Index level = spec.tile_size == 8 ? 1 : spec.tile_size == 128 ? 2 : 3;
        for (size_t i = 0; i < spec.tile_values.size(); ++i) {
            const openvdb::Coord c(spec.tile_origins[3 * i], spec.tile_origins[3 * i + 1],
                                   spec.tile_origins[3 * i + 2]);
            grid->tree().addTile(level, c, spec.tile_values[i], true);
        }
        const auto& res = spec.base_resolution;
        if (res[0] != 0 || res[1] != 0 || res[2] != 0) {
            grid->insertMeta("file_base_resolution", openvdb::Vec3IMetadata(openvdb::Vec3i(res[0], res[1], res[2])));
            grid->insertMeta("file_voxel_size", openvdb::FloatMetadata(float(spec.voxel_size)));
        }
        grids.push_back(grid);
    }
    for (const auto& spec : vector_specs) {
        if (spec.voxel_coords.size() != spec.voxel_values.size()) {
            throw std::runtime_error("invalid: coordinate and value counts differ");
        }
        auto grid = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
        grid->setName(std::string(spec.name));
        grid->setGridClass(spec.staggered ? openvdb::GRID_STAGGERED : openvdb::GRID_UNKNOWN);
        grid->setVectorType(openvdb::VEC_CONTRAVARIANT_RELATIVE);
        grid->setTransform(openvdb::math::Transform::createLinearTransform(spec.voxel_size));
        auto acc = grid->getAccessor();
        for (size_t i = 0; i + 2 < spec.voxel_values.size(); i += 3) {
            const openvdb::Coord c(spec.voxel_coords[i], spec.voxel_coords[i + 1], spec.voxel_coords[i + 2]);
            acc.setValueOn(c, openvdb::Vec3s(spec.voxel_values[i], spec.voxel_values[i + 1], spec.voxel_values[i + 2]));
        }
        grids.push_back(grid);
    }
    try {
        openvdb::io::File(std::string(path_str)).write(grids);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("write: ") + e.what());
    }
}

}  // namespace vdb
}  // namespace pyrolight

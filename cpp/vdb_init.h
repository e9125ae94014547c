// OpenVDB's one-time initialisation, shared by the reader and writer translation units.
#pragma once
#include <openvdb/openvdb.h>

#include <mutex>

namespace pyrolight {
namespace vdb {
inline void init_once() {
    static std::once_flag flag;
    std::call_once(flag, [] { openvdb::initialize(); });
}
}  // namespace vdb
}  // namespace pyrolight

#pragma once
// The OpenVDB side of hmesh::VdbGrid, for volume/src and the benchmarks only
// (never installed: it needs OpenVDB's headers).
#include <openvdb/openvdb.h>

#include "hmesh/vdb_grid.h"

namespace hmesh {

struct VdbGrid::Impl {
  openvdb::GridBase::Ptr grid;  // a FloatGrid or a DoubleGrid
  ValueType type = ValueType::Float;
};

}  // namespace hmesh

#pragma once
/// The parallel component's `hmesh process` operations.
#include "hmesh/operations.h"

namespace hmesh {

/// Register laplacian_smooth, taubin_smooth, loop_subdivide, loop_split,
/// loop_smooth, cc_subdivide, cc_split and cc_smooth (pygel3d names and defaults).
void register_parallel_operations(OperationRegistry& registry);

}  // namespace hmesh

// The one registry behind `hmesh process` and `hmesh ops`. Each component
// exposes a register_<component>_operations(OperationRegistry&) function; to add
// one, include its header and add one line below. Order here is the order
// `hmesh ops` lists them in.
#include "commands.h"
#include "hmesh/operations.h"
#include "hmesh/parallel_operations.h"

namespace hmesh::cli {

OperationRegistry make_registry() {
  OperationRegistry r;
  register_kernel_operations(r);
  register_parallel_operations(r);
  return r;
}

}  // namespace hmesh::cli

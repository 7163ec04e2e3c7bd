#pragma once
/// The registry of named mesh operations behind `hmesh process` and
/// `hmesh batch`: each operation has pygel3d's name and parameter names, e.g.
/// "quadric_simplify:keep_fraction=0.2". There is no global registry: the
/// caller builds one and each component adds its own operations to it.
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

struct OpParam {
  enum class Type { Int, Double, Bool, String };
  std::string name;
  Type type = Type::Double;
  std::string default_value;  ///< as text; empty means "required"
  std::string help;
};

/// "int", "double", "bool" or "string".
const char* type_name(OpParam::Type t);

/// Parsed, typed arguments of one operation call (defaults filled in).
class OpArgs {
 public:
  int get_int(std::string_view name) const;
  double get_double(std::string_view name) const;
  bool get_bool(std::string_view name) const;
  const std::string& get_string(std::string_view name) const;
  /// The arguments as given, for logs: "keep_fraction=0.2,error_thresh=1".
  std::string to_string() const;
  std::map<std::string, std::string, std::less<>> values;
};

struct Operation {
  std::string name;
  std::string help;
  std::vector<OpParam> params;
  std::function<void(Manifold&, const OpArgs&)> run;
};

class OperationRegistry {
 public:
  /// @throws InvalidArgument if an operation of that name exists.
  void add(Operation op);
  const Operation* find(std::string_view name) const;
  const std::vector<Operation>& all() const { return ops_; }
  /// Parse "name" or "name:key=value,key=value" against the registered
  /// parameters (unknown operation or key, bad value, missing required value:
  /// InvalidArgument with a message naming it).
  std::pair<const Operation*, OpArgs> parse(std::string_view spec) const;
  /// Parse and run spec on m.
  void run(Manifold& m, std::string_view spec) const;

 private:
  std::vector<Operation> ops_;
};

/// The kernel's operations: cleanup, stitch, merge_coincident_boundary_vertices,
/// flip_orientation.
void register_kernel_operations(OperationRegistry& registry);

}  // namespace hmesh

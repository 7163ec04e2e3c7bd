// The operation registry behind `hmesh process`: spec parsing, typed arguments,
// and the kernel's own operations.
//
// Numbers are parsed with std::from_chars, which never consults the C locale,
// so "0.5" means one half whatever LC_NUMERIC a host pipeline has set.
#include "hmesh/operations.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>
#include <utility>

#include "hmesh/errors.h"
#include "hmesh/stitch.h"

namespace hmesh {
namespace {


std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// from_chars rejects a leading '+', which users type ("rad=+1e-6"); accept one.
std::string_view strip_plus(std::string_view s) {
  if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  return s;
}

bool parse_int(std::string_view s, int& out) {
  s = strip_plus(s);
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && p == end;
}

bool parse_double(std::string_view s, double& out) {
  s = strip_plus(s);
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, out, std::chars_format::general);
  // Non-finite values ("inf", "nan") are never a meaningful operation parameter.
  return ec == std::errc() && p == end && std::isfinite(out);
}

bool parse_bool(std::string_view s, bool& out) {
  if (s == "true" || s == "1") { out = true; return true; }
  if (s == "false" || s == "0") { out = false; return true; }
  return false;
}

// Check that text is a valid value of type t; returns the canonical text
// (bools become "true"/"false", numbers keep the user's spelling).
bool canonical_value(OpParam::Type t, std::string_view text, std::string& out) {
  switch (t) {
    case OpParam::Type::Int: {
      int v = 0;
      if (!parse_int(text, v)) return false;
      out = std::string(strip_plus(text));
      return true;
    }
    case OpParam::Type::Double: {
      double v = 0;
      if (!parse_double(text, v)) return false;
      out = std::string(strip_plus(text));
      return true;
    }
    case OpParam::Type::Bool: {
      bool v = false;
      if (!parse_bool(text, v)) return false;
      out = v ? "true" : "false";
      return true;
    }
    case OpParam::Type::String:
      out = std::string(text);
      return true;
  }
  return false;
}

const char* expected(OpParam::Type t) {
  switch (t) {
    case OpParam::Type::Int: return "an integer";
    case OpParam::Type::Double: return "a finite number";
    case OpParam::Type::Bool: return "true, false, 1 or 0";
    case OpParam::Type::String: return "a string";
  }
  return "?";
}

}  // namespace

const char* type_name(OpParam::Type t) {
  switch (t) {
    case OpParam::Type::Int: return "int";
    case OpParam::Type::Double: return "double";
    case OpParam::Type::Bool: return "bool";
    case OpParam::Type::String: return "string";
  }
  return "?";
}

// ------------------------------------------------------------------ OpArgs

namespace {
const std::string& lookup(const OpArgs& a, std::string_view name, const char* fn) {
  auto it = a.values.find(name);
  if (it == a.values.end())
    throw InvalidArgument(std::string("OpArgs::") + fn + ": no argument '" + std::string(name) +
                          "'");
  return it->second;
}
}  // namespace

int OpArgs::get_int(std::string_view name) const {
  const std::string& s = lookup(*this, name, "get_int");
  int v = 0;
  if (!parse_int(s, v))
    throw InvalidArgument("OpArgs::get_int: argument '" + std::string(name) + "' = '" + s +
                          "' is not an integer");
  return v;
}

double OpArgs::get_double(std::string_view name) const {
  const std::string& s = lookup(*this, name, "get_double");
  double v = 0;
  if (!parse_double(s, v))
    throw InvalidArgument("OpArgs::get_double: argument '" + std::string(name) + "' = '" + s +
                          "' is not a finite number");
  return v;
}

bool OpArgs::get_bool(std::string_view name) const {
  const std::string& s = lookup(*this, name, "get_bool");
  bool v = false;
  if (!parse_bool(s, v))
    throw InvalidArgument("OpArgs::get_bool: argument '" + std::string(name) + "' = '" + s +
                          "' is not true, false, 1 or 0");
  return v;
}

const std::string& OpArgs::get_string(std::string_view name) const {
  return lookup(*this, name, "get_string");
}

std::string OpArgs::to_string() const {
  std::string r;
  for (const auto& [k, v] : values) {
    if (!r.empty()) r += ',';
    r += k;
    r += '=';
    r += v;
  }
  return r;
}

// ------------------------------------------------------- OperationRegistry

void OperationRegistry::add(Operation op) {
  if (op.name.empty() || op.name.find_first_of(":,= \t") != std::string::npos)
    throw InvalidArgument("OperationRegistry::add: bad operation name '" + op.name + "'");
  if (find(op.name))
    throw InvalidArgument("OperationRegistry::add: operation '" + op.name +
                          "' is already registered");
  if (!op.run)
    throw InvalidArgument("OperationRegistry::add: operation '" + op.name + "' has no run function");
  for (std::size_t i = 0; i < op.params.size(); ++i) {
    const OpParam& p = op.params[i];
    if (p.name.empty() || p.name.find_first_of(":,= \t") != std::string::npos)
      throw InvalidArgument("OperationRegistry::add: operation '" + op.name +
                            "' has a bad parameter name '" + p.name + "'");
    for (std::size_t j = 0; j < i; ++j)
      if (op.params[j].name == p.name)
        throw InvalidArgument("OperationRegistry::add: operation '" + op.name +
                              "' declares parameter '" + p.name + "' twice");
    std::string canon;
    if (!p.default_value.empty() && !canonical_value(p.type, p.default_value, canon))
      throw InvalidArgument("OperationRegistry::add: default '" + p.default_value +
                            "' of parameter '" + op.name + ":" + p.name + "' is not " +
                            expected(p.type));
  }
  ops_.push_back(std::move(op));
}

const Operation* OperationRegistry::find(std::string_view name) const {
  for (const Operation& op : ops_)
    if (op.name == name) return &op;
  return nullptr;
}

std::pair<const Operation*, OpArgs> OperationRegistry::parse(std::string_view spec) const {
  const std::string spec_s(spec);
  const std::size_t colon = spec.find(':');
  const std::string_view name = trim(spec.substr(0, colon));
  if (name.empty())
    throw InvalidArgument("operation '" + spec_s + "': missing operation name");
  const Operation* op = find(name);
  if (!op)
    throw InvalidArgument("unknown operation '" + std::string(name) +
                          "' (`hmesh ops` lists the operations)");

  OpArgs args;
  if (colon != std::string_view::npos) {
    std::string_view rest = spec.substr(colon + 1);
    // "name:" with nothing after the colon is the same as "name".
    if (!trim(rest).empty()) {
      while (true) {
        const std::size_t comma = rest.find(',');
        const std::string_view item = trim(rest.substr(0, comma));
        const std::size_t eq = item.find('=');
        if (item.empty())
          throw InvalidArgument(op->name + ": empty parameter in '" + spec_s + "'");
        if (eq == std::string_view::npos)
          throw InvalidArgument(op->name + ": parameter '" + std::string(item) +
                                "' needs a value (key=value)");
        const std::string_view key = trim(item.substr(0, eq));
        const std::string_view text = trim(item.substr(eq + 1));
        const OpParam* param = nullptr;
        for (const OpParam& p : op->params)
          if (p.name == key) param = &p;
        if (!param) {
          std::string known;
          for (const OpParam& p : op->params) known += (known.empty() ? "" : ", ") + p.name;
          throw InvalidArgument(op->name + ": unknown parameter '" + std::string(key) + "' (" +
                                (known.empty() ? std::string("it takes none")
                                               : "it takes: " + known) +
                                ")");
        }
        if (args.values.count(key))
          throw InvalidArgument(op->name + ": parameter '" + std::string(key) + "' given twice");
        std::string canon;
        if (!canonical_value(param->type, text, canon))
          throw InvalidArgument(op->name + ": parameter '" + std::string(key) + "' = '" +
                                std::string(text) + "' is not " + expected(param->type) +
                                " (type " + type_name(param->type) + ")");
        args.values.emplace(std::string(key), std::move(canon));
        if (comma == std::string_view::npos) break;
        rest = rest.substr(comma + 1);
      }
    }
  }
  for (const OpParam& p : op->params) {
    if (args.values.count(p.name)) continue;
    if (p.default_value.empty())
      throw InvalidArgument(op->name + ": missing required parameter '" + p.name + "' (type " +
                            type_name(p.type) + ")");
    std::string canon;
    canonical_value(p.type, p.default_value, canon);  // checked by add()
    args.values.emplace(p.name, std::move(canon));
  }
  return {op, std::move(args)};
}

void OperationRegistry::run(Manifold& m, std::string_view spec) const {
  auto [op, args] = parse(spec);
  op->run(m, args);
}

// ------------------------------------------------------ kernel operations

namespace {
double checked_radius(const OpArgs& a, const char* op) {
  const double rad = a.get_double("rad");
  if (!(rad >= 0))
    throw InvalidArgument(std::string(op) + ": rad must be >= 0, got " + a.get_string("rad"));
  return rad;
}
}  // namespace

void register_kernel_operations(OperationRegistry& registry) {
  registry.add({"cleanup",
                "Remove dead elements and compact every array (Manifold::cleanup)",
                {},
                [](Manifold& m, const OpArgs&) { m.cleanup(); }});
  registry.add({"stitch",
                "Stitch boundary edges whose end points coincide within rad",
                {{"rad", OpParam::Type::Double, "1e-30", "distance below which points coincide"}},
                [](Manifold& m, const OpArgs& a) { stitch(m, checked_radius(a, "stitch")); }});
  registry.add({"merge_coincident_boundary_vertices",
                "Merge boundary vertices that coincide within rad",
                {{"rad", OpParam::Type::Double, "1e-30", "distance below which points coincide"}},
                [](Manifold& m, const OpArgs& a) {
                  merge_coincident_boundary_vertices(
                      m, checked_radius(a, "merge_coincident_boundary_vertices"));
                }});
  registry.add({"flip_orientation",
                "Reverse the orientation of every face",
                {},
                [](Manifold& m, const OpArgs&) { flip_orientation(m); }});
}

}  // namespace hmesh

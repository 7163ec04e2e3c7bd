// hmesh isocontour / hmesh level-set: the volume component on the command line.
//
//   hmesh isocontour VOLUME -o MESH [--tau T] [--dual] [--quads] [--low-inside]
//                    [--dims X,Y,Z --dtype uint8|uint16|float32|float64]
//   hmesh level-set MESH -o GRID.vdb --voxel S [--half-width W]
//
// VOLUME is a .vdb file (its first float/double grid) or a headerless raw file
// (x fastest, little-endian) described by --dims and --dtype. A level-set .vdb
// grid is negative inside, so for it the low side is inside unless --high-inside
// is given; raw volumes follow pygel3d's default (high values inside) unless
// --low-inside is given.
//
// This file is part of hmesh_cli_module.so (see module.h); the command line of
// both commands is defined in volume_cli.cpp, in the hmesh binary.
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "common.h"
#include "hmesh/errors.h"
#include "hmesh/volume.h"
#include "module.h"

namespace hmesh::cli {
namespace {

bool ends_with_vdb(const std::string& p) {
  if (p.size() < 4) return false;
  std::string ext = p.substr(p.size() - 4);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".vdb";
}

std::array<std::size_t, 3> parse_dims(const std::string& s) {
  std::array<std::size_t, 3> d{};
  std::stringstream in(s);
  std::string part;
  int i = 0;
  while (std::getline(in, part, ',')) {
    if (i == 3) throw UsageError("--dims wants X,Y,Z, got '" + s + "'");
    std::size_t pos = 0;
    unsigned long long v = 0;
    try {
      v = std::stoull(part, &pos);
    } catch (const std::exception&) {
      pos = std::string::npos;
    }
    if (pos != part.size() || part.empty() || part[0] == '-' || v < 2)
      throw UsageError("--dims wants three integers >= 2 as X,Y,Z, got '" + s + "'");
    d[i++] = static_cast<std::size_t>(v);
  }
  if (i != 3) throw UsageError("--dims wants X,Y,Z, got '" + s + "'");
  return d;
}

std::size_t dtype_size(const std::string& path, const std::string& t) {
  if (t == "uint8") return 1;
  if (t == "uint16") return 2;
  if (t == "float32") return 4;
  if (t == "float64") return 8;
  throw InputError(path + ": unknown --dtype '" + t + "' (uint8, uint16, float32 or float64)");
}

// The raw file's values as float (uint8/uint16/float32) or double (float64).
struct RawVolume {
  std::vector<float> f;
  std::vector<double> d;
};

RawVolume read_raw(const std::string& path, const std::array<std::size_t, 3>& dims, const std::string& dtype) {
  const std::size_t bytes_per = dtype_size(path, dtype);
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path + ": cannot open");
  const auto size = static_cast<std::uint64_t>(in.tellg());
  // dims are each >= 2; the product is checked against the file before any allocation.
  unsigned __int128 want = bytes_per;
  for (std::size_t n : dims) want *= n;
  if (want != size)
    throw InputError(path + ": " + std::to_string(size) + " bytes do not match --dims " + std::to_string(dims[0]) +
                     "," + std::to_string(dims[1]) + "," + std::to_string(dims[2]) + " of " + dtype + " (" +
                     (want > (unsigned __int128)(~std::uint64_t{0}) ? std::string("too many")
                                                                   : std::to_string(std::uint64_t(want))) +
                     " bytes)");
  in.seekg(0);
  std::vector<unsigned char> raw(size);
  if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(size)))
    throw InputError(path + ": read failed");
  const std::size_t n = size / bytes_per;
  RawVolume v;
  auto le = [&](std::size_t i, std::size_t w) {
    std::uint64_t x = 0;
    for (std::size_t b = 0; b < w; ++b) x |= std::uint64_t(raw[i * w + b]) << (8 * b);
    return x;
  };
  if (dtype == "float64") {
    v.d.resize(n);
    for (std::size_t i = 0; i < n; ++i) v.d[i] = std::bit_cast<double>(le(i, 8));
  } else {
    v.f.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (dtype == "uint8") v.f[i] = float(raw[i]);
      else if (dtype == "uint16") v.f[i] = float(le(i, 2));
      else v.f[i] = std::bit_cast<float>(static_cast<std::uint32_t>(le(i, 4)));
    }
  }
  return v;
}

}  // namespace

int run_isocontour(const IsoOptions& o) {
  check_output_extension(o.output);
  if (!std::isfinite(o.tau)) throw UsageError("--tau must be finite");
  if (o.low_inside && o.high_inside) throw UsageError("--low-inside and --high-inside exclude each other");
  const bool tri = !o.quads;
  Manifold m;
  Stopwatch sw;
  if (ends_with_vdb(o.input)) {
    if (!o.dims.empty() || !o.dtype.empty()) throw UsageError("--dims/--dtype are for raw volumes, not .vdb");
    VdbGrid g;
    try {
      g = VdbGrid::read(o.input);
    } catch (const IoError& e) {
      throw InputError(e.what());
    }
    const bool hi = o.high_inside || (!o.low_inside && !g.is_level_set());
    try {
      m = volumetric_isocontour(g, o.tau, tri, hi, o.dual);
    } catch (const InvalidArgument& e) {
      throw InputError(o.input + ": " + e.what());
    }
  } else {
    if (o.dims.empty() || o.dtype.empty())
      throw UsageError("a raw volume needs --dims X,Y,Z and --dtype (or give a .vdb file)");
    const auto dims = parse_dims(o.dims);
    const RawVolume v = read_raw(o.input, dims, o.dtype);
    const DenseGridView view = v.d.empty() ? DenseGridView(v.f, dims) : DenseGridView(v.d, dims);
    m = volumetric_isocontour(view, std::nullopt, std::nullopt, o.tau, tri, !o.low_inside, o.dual);
  }
  const double secs = sw.seconds();
  save_output(o.output, m);
  std::fprintf(stderr, "hmesh: isocontour %s: %zu vertices, %zu faces in %.3f s -> %s\n", o.input.c_str(),
               m.no_vertices(), m.no_faces(), secs, o.output.c_str());
  return kExitOk;
}

int run_level_set(const LevelSetOptions& o) {
  if (!ends_with_vdb(o.output)) throw UsageError("level-set writes a .vdb file, got '" + o.output + "'");
  if (!(o.voxel > 0) || !std::isfinite(o.voxel)) throw UsageError("--voxel must be a positive number");
  if (!(o.half_width >= 1) || !std::isfinite(o.half_width)) throw UsageError("--half-width must be >= 1");
  BuildReport report;
  const Manifold m = load_input(o.input, &report);
  Stopwatch sw;
  VdbGrid g;
  try {
    g = mesh_to_level_set(m, o.voxel, o.half_width);
  } catch (const InvalidArgument& e) {
    throw Failure(std::string("level-set: ") + e.what());
  }
  const double secs = sw.seconds();
  try {
    g.write(o.output);
  } catch (const IoError& e) {
    throw Failure(e.what());
  }
  std::fprintf(stderr, "hmesh: level-set %s: %zu active voxels in %zu leaves in %.3f s -> %s\n", o.input.c_str(),
               g.active_voxel_count(), g.leaf_count(), secs, o.output.c_str());
  return kExitOk;
}

}  // namespace hmesh::cli

// Dense grids: the front end that hands 9^3 voxel blocks of a DenseGridView to
// the engine in contour_core.cpp.
#include "hmesh/isocontour.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "contour_core.h"
#include "hmesh/errors.h"

namespace hmesh {
namespace {

std::size_t checked_size(std::array<std::size_t, 3> dims, std::size_t got) {
  std::size_t n = 1;
  for (std::size_t d : dims) {
    if (d < 2)
      throw InvalidArgument("DenseGridView: every dimension must be at least 2, got " + std::to_string(dims[0]) +
                            "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]));
    if (n > std::numeric_limits<std::size_t>::max() / d) throw InvalidArgument("DenseGridView: dims overflow");
    n *= d;
  }
  if (n != got)
    throw InvalidArgument("DenseGridView: " + std::to_string(got) + " values do not fill " +
                          std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                          std::to_string(dims[2]) + " = " + std::to_string(n) + " voxels");
  // Voxel coordinates must stay exact in the engine's 64-bit signed origins.
  for (std::size_t d : dims)
    if (d > (std::size_t{1} << 40)) throw InvalidArgument("DenseGridView: dimension too large");
  return n;
}

// Blocks cover cells with minimum corner -1 .. dims-1 on each axis, so that the
// layer beyond the grid (outside by definition) closes surfaces at the border.
template <class T>
class DenseSource final : public detail::BlockSource {
 public:
  DenseSource(const T* v, std::array<std::size_t, 3> dims) : v_(v) {
    for (int a = 0; a < 3; ++a) {
      dims_[a] = static_cast<std::int64_t>(dims[a]);
      nb_[a] = (dims_[a] + 1 + detail::kBlock - 1) / detail::kBlock;
    }
  }
  std::size_t size() const override { return static_cast<std::size_t>(nb_[0] * nb_[1] * nb_[2]); }
  std::array<std::int64_t, 3> origin(std::size_t b) const override {
    const auto i = static_cast<std::int64_t>(b);
    return {-1 + detail::kBlock * (i % nb_[0]), -1 + detail::kBlock * ((i / nb_[0]) % nb_[1]),
            -1 + detail::kBlock * (i / (nb_[0] * nb_[1]))};
  }
  std::size_t neighbour(std::size_t b, int dx, int dy, int dz) const override {
    const auto i = static_cast<std::int64_t>(b);
    const std::int64_t c[3] = {i % nb_[0] + dx, (i / nb_[0]) % nb_[1] + dy, i / (nb_[0] * nb_[1]) + dz};
    for (int a = 0; a < 3; ++a)
      if (c[a] < 0 || c[a] >= nb_[a]) return detail::kNoBlock;
    return static_cast<std::size_t>(c[0] + nb_[0] * (c[1] + nb_[1] * c[2]));
  }
  bool surely_uniform(std::size_t b, double tau, bool high_is_inside) const override {
    const auto o = origin(b);
    constexpr int G = detail::kGather;
    // The part of the block inside the grid.
    std::int64_t lo[3], hi[3];
    bool border = false;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max<std::int64_t>(o[a], 0);
      hi[a] = std::min<std::int64_t>(o[a] + G, dims_[a]);
      border |= lo[a] != o[a] || hi[a] != o[a] + G;
    }
    // Compare in T: for float values, v > tau exactly when v > t with t the
    // largest float <= tau (no float lies strictly between t and tau).
    T t = static_cast<T>(tau);
    if (static_cast<double>(t) > tau) t = std::nextafter(t, -std::numeric_limits<T>::infinity());
    if (!(std::abs(static_cast<double>(t)) < static_cast<double>(std::numeric_limits<T>::max()))) return false;
    const std::int64_t sy = dims_[0], sz = dims_[0] * dims_[1];
    const int nx = static_cast<int>(hi[0] - lo[0]);
    // Counts of values above tau and of values at or below it (NaN is neither);
    // rows of 9 as 8 + 1 so that the compiler vectorises the 8.
    int above = 0, below = 0;
    for (std::int64_t z = lo[2]; z < hi[2]; ++z)
      for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
        const T* row = v_ + (lo[0] + sy * y + sz * z);
        if (nx == G) {
          for (int x = 0; x < 8; ++x) {
            above += row[x] > t;
            below += row[x] <= t;
          }
          above += row[8] > t;
          below += row[8] <= t;
        } else {
          for (int x = 0; x < nx; ++x) {
            above += row[x] > t;
            below += row[x] <= t;
          }
        }
      }
    const std::int64_t n = nx * (hi[1] - lo[1]) * (hi[2] - lo[2]);
    // Beyond the grid everything is outside: a border block is uniform only
    // if its grid voxels are all outside too.
    if (border) return high_is_inside ? below == n : above == n;
    return above == n || below == n;
  }
  void gather(std::size_t b, double* val, std::uint8_t* oob) const override {
    const auto o = origin(b);
    constexpr int G = detail::kGather;
    const bool interior = o[0] >= 0 && o[1] >= 0 && o[2] >= 0 && o[0] + G <= dims_[0] &&
                          o[1] + G <= dims_[1] && o[2] + G <= dims_[2];
    const std::int64_t sy = dims_[0], sz = dims_[0] * dims_[1];
    if (interior) {
      for (int z = 0; z < G; ++z)
        for (int y = 0; y < G; ++y) {
          const T* row = v_ + (o[0] + sy * (o[1] + y) + sz * (o[2] + z));
          double* out = val + G * (y + G * z);
          std::uint8_t* ob = oob + G * (y + G * z);
          for (int x = 0; x < G; ++x) {
            out[x] = static_cast<double>(row[x]);
            ob[x] = 0;
          }
        }
      return;
    }
    for (int z = 0; z < G; ++z)
      for (int y = 0; y < G; ++y)
        for (int x = 0; x < G; ++x) {
          const std::int64_t gx = o[0] + x, gy = o[1] + y, gz = o[2] + z;
          const int i = x + G * (y + G * z);
          if (gx < 0 || gy < 0 || gz < 0 || gx >= dims_[0] || gy >= dims_[1] || gz >= dims_[2]) {
            val[i] = 0.0;
            oob[i] = 1;
          } else {
            val[i] = static_cast<double>(v_[gx + sy * gy + sz * gz]);
            oob[i] = 0;
          }
        }
  }

 private:
  const T* v_;
  std::int64_t dims_[3];
  std::int64_t nb_[3];
};

bool finite(const Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

}  // namespace

DenseGridView::DenseGridView(std::span<const float> values, std::array<std::size_t, 3> dims)
    : f_(values.data()), dims_(dims) {
  checked_size(dims, values.size());
}
DenseGridView::DenseGridView(std::span<const double> values, std::array<std::size_t, 3> dims)
    : d_(values.data()), dims_(dims) {
  checked_size(dims, values.size());
}

Manifold volumetric_isocontour(const DenseGridView& data, std::optional<Vec3> bbox_min,
                               std::optional<Vec3> bbox_max, double tau, bool make_triangles,
                               bool high_is_inside, bool dual_connectivity) {
  const auto& dims = data.dims();
  const Vec3 lo = bbox_min.value_or(Vec3::Zero());
  const Vec3 hi = bbox_max.value_or(Vec3(double(dims[0]), double(dims[1]), double(dims[2])));
  if (!finite(lo) || !finite(hi))
    throw InvalidArgument("volumetric_isocontour: bbox_min and bbox_max must be finite");
  if (!std::isfinite(tau)) throw InvalidArgument("volumetric_isocontour: tau must be finite");
  detail::ContourOptions o;
  o.tau = tau;
  o.make_triangles = make_triangles;
  o.high_is_inside = high_is_inside;
  o.dual_connectivity = dual_connectivity;
  // GEL's XForm(llf, urt, dims): voxel i maps to llf + i * (urt - llf) / (dims - 1);
  // a box with urt.x < llf.x means "no box": voxel coordinates as they are.
  if (!(hi[0] < lo[0])) {
    for (int a = 0; a < 3; ++a) o.xform.linear(a, a) = (hi[a] - lo[a]) / double(dims[a] - 1);
    o.xform.offset = lo;
  }
  if (data.floats()) return detail::contour(DenseSource<float>(data.floats(), dims), o);
  return detail::contour(DenseSource<double>(data.doubles(), dims), o);
}

}  // namespace hmesh

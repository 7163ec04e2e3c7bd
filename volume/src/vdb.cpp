// Everything that sees OpenVDB: the VdbGrid handle, .vdb files, the sparse
// front end of the isocontouring engine, and mesh -> level set. Kept in this
// one file because OpenVDB's headers take long to compile.
#include "hmesh/vdb_grid.h"

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <system_error>
#include <tuple>
#include <vector>

#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/MeshToVolume.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "contour_core.h"
#include "hmesh/errors.h"
#include "vdb_impl.h"

#if defined(__SANITIZE_ADDRESS__)
// OpenVDB 10 leaks the node it is reading when a truncated or corrupt file
// throws inside RootNode::readTopology (its error path, not ours); keep that
// one known third-party leak out of sanitizer runs. Weak, so that a program
// with its own suppressions wins.
extern "C" __attribute__((weak)) const char* __lsan_default_suppressions() {
  return "leak:openvdb::v10_0::tree::RootNode*::readTopology\n";
}
#endif

namespace hmesh {

namespace {

void init_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

template <class F>
decltype(auto) visit(const VdbGrid::Impl& impl, F&& f) {
  if (impl.type == VdbGrid::ValueType::Float)
    return f(static_cast<const openvdb::FloatGrid&>(*impl.grid));
  return f(static_cast<const openvdb::DoubleGrid&>(*impl.grid));
}

std::shared_ptr<const VdbGrid::Impl> wrap(openvdb::GridBase::Ptr g) {
  auto impl = std::make_shared<VdbGrid::Impl>();
  if (g->isType<openvdb::FloatGrid>()) impl->type = VdbGrid::ValueType::Float;
  else if (g->isType<openvdb::DoubleGrid>()) impl->type = VdbGrid::ValueType::Double;
  else throw InvalidArgument("VdbGrid: only float and double grids are supported");
  impl->grid = std::move(g);
  return impl;
}

using Coord3 = std::array<std::int32_t, 3>;

// Sparse front end: the visited blocks are the leaf nodes plus, for each leaf,
// the blocks at -8 along any subset of the axes (their cells reach into the
// leaf through their upper corners). A block is leaf-aligned, so its 9^3 values
// come from the 8^3 region at its origin and from the low faces, edges and
// corner of the regions at +8 along the axes: each a leaf node or a constant
// tile. Per leaf, the constructor records (in parallel) which sides of tau
// those parts of it hold, so that a block whose eight parts all lie on one side
// is skipped without reading its values.
template <class GridT>
class VdbSource final : public detail::BlockSource {
  using TreeT = typename GridT::TreeType;
  using LeafT = typename TreeT::LeafNodeType;

 public:
  VdbSource(const GridT& g, double tau) : tree_(g.tree()), tau_(tau) {
    std::vector<const LeafT*> leaves;
    leaves.reserve(tree_.leafCount());
    for (auto it = tree_.cbeginLeaf(); it; ++it) leaves.push_back(&*it);
    auto zyx = [](const Coord3& a, const Coord3& b) {
      return std::tie(a[2], a[1], a[0]) < std::tie(b[2], b[1], b[0]);
    };
    sorted_less_ = zyx;
    if (!leaves.empty()) {
      // Bounds of the blocks, in block units: the leaves and one below them.
      const openvdb::Coord o0 = leaves[0]->origin();
      lo_ = hi_ = {o0.x() >> 3, o0.y() >> 3, o0.z() >> 3};
      for (const LeafT* leaf : leaves) {
        const openvdb::Coord o = leaf->origin();
        for (int a = 0; a < 3; ++a) {
          lo_[a] = std::min(lo_[a], (o[a] >> 3) - 1);
          hi_[a] = std::max(hi_[a], o[a] >> 3);
        }
      }
      std::uint64_t cells = 1;
      for (int a = 0; a < 3; ++a) {
        ext_[a] = std::int64_t(hi_[a]) - lo_[a] + 1;
        cells *= static_cast<std::uint64_t>(ext_[a]);
        if (cells > (std::uint64_t{1} << 40)) break;
      }
      if (cells <= std::max<std::uint64_t>(16 * leaves.size(), 1u << 16)) {
        // A dense table over the bounds (for the neighbour lookups too): mark
        // the leaves (by index) and the blocks below them, then read the marks
        // in slot order, which is z, y, x order.
        constexpr std::size_t kBelow = detail::kNoBlock - 1;
        table_.assign(cells, detail::kNoBlock);
        for (std::size_t i = 0; i < leaves.size(); ++i) {
          const openvdb::Coord o = leaves[i]->origin();
          table_[slot({o.x(), o.y(), o.z()})] = i;
        }
        for (const LeafT* leaf : leaves) {
          const openvdb::Coord o = leaf->origin();
          for (int d = 1; d < 8; ++d) {
            std::size_t& t = table_[slot({o.x() - 8 * (d & 1), o.y() - 8 * ((d >> 1) & 1), o.z() - 8 * (d >> 2)})];
            if (t == detail::kNoBlock) t = kBelow;
          }
        }
        std::size_t n = 0;
        for (const std::size_t t : table_) n += t != detail::kNoBlock;
        blocks_.reserve(n);
        leaf_.reserve(n);
        std::size_t sl = 0;
        for (std::int64_t z = 0; z < ext_[2]; ++z)
          for (std::int64_t y = 0; y < ext_[1]; ++y)
            for (std::int64_t x = 0; x < ext_[0]; ++x, ++sl) {
              std::size_t& t = table_[sl];
              if (t == detail::kNoBlock) continue;
              blocks_.push_back({static_cast<std::int32_t>(8 * (lo_[0] + x)), static_cast<std::int32_t>(8 * (lo_[1] + y)),
                                 static_cast<std::int32_t>(8 * (lo_[2] + z))});
              leaf_.push_back(t == kBelow ? nullptr : leaves[t]);
              t = blocks_.size() - 1;
            }
      } else {
        // Sparse: sort the leaves and the blocks below them; binary search.
        blocks_.reserve(leaves.size() * 4);
        for (const LeafT* leaf : leaves) {
          const openvdb::Coord o = leaf->origin();
          for (int d = 0; d < 8; ++d)
            blocks_.push_back({o.x() - 8 * (d & 1), o.y() - 8 * ((d >> 1) & 1), o.z() - 8 * (d >> 2)});
        }
        tbb::parallel_sort(blocks_.begin(), blocks_.end(), zyx);
        blocks_.erase(std::unique(blocks_.begin(), blocks_.end()), blocks_.end());
        leaf_.assign(blocks_.size(), nullptr);
        for (const LeafT* leaf : leaves) {
          const openvdb::Coord o = leaf->origin();
          leaf_[find({o.x(), o.y(), o.z()})] = leaf;
        }
      }
    }
    sides_.resize(blocks_.size());
    tile_.resize(blocks_.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks_.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        // Unregistered accessor: this task's alone, and the tree is not edited.
                        openvdb::tree::ValueAccessor<const TreeT, false> acc(tree_);
                        for (std::size_t b = r.begin(); b != r.end(); ++b) {
                          if (leaf_[b]) {
                            summarise(*leaf_[b], sides_[b]);
                          } else {
                            const Coord3& o = blocks_[b];
                            tile_[b] = static_cast<double>(acc.getValue(openvdb::Coord(o[0], o[1], o[2])));
                            sides_[b].fill(side(tile_[b]));
                          }
                        }
                      });
  }

  std::size_t size() const override { return blocks_.size(); }
  std::array<std::int64_t, 3> origin(std::size_t b) const override {
    return {blocks_[b][0], blocks_[b][1], blocks_[b][2]};
  }
  std::size_t neighbour(std::size_t b, int dx, int dy, int dz) const override {
    return find({blocks_[b][0] + 8 * dx, blocks_[b][1] + 8 * dy, blocks_[b][2] + 8 * dz});
  }
  bool surely_uniform(std::size_t b, double tau, bool) const override {
    HMESH_ASSERT(tau == tau_);
    std::uint8_t all = 0;
    for (int d = 0; d < 8 && all != 3; ++d) {
      const int dx = d & 1, dy = (d >> 1) & 1, dz = d >> 2;
      const std::size_t nb = d ? neighbour(b, dx, dy, dz) : b;
      if (nb != detail::kNoBlock) {
        all |= sides_[nb][d];
      } else {
        // Not a visited block, so no leaf there: a tile.
        const Coord3& o = blocks_[b];
        all |= side(static_cast<double>(tree_.getValue(openvdb::Coord(o[0] + 8 * dx, o[1] + 8 * dy, o[2] + 8 * dz))));
      }
    }
    return all == 1 || all == 2;
  }
  void gather(std::size_t b, double* val, std::uint8_t* oob) const override {
    constexpr int G = detail::kGather;
    std::fill(oob, oob + detail::kGather3, std::uint8_t{0});
    const Coord3& o = blocks_[b];
    for (int d = 0; d < 8; ++d) {
      const int dx = d & 1, dy = (d >> 1) & 1, dz = d >> 2;
      const int x0 = 8 * dx, x1 = dx ? G : 8, y0 = 8 * dy, y1 = dy ? G : 8, z0 = 8 * dz, z1 = dz ? G : 8;
      const std::size_t nb = d ? neighbour(b, dx, dy, dz) : b;
      const LeafT* leaf = nb == detail::kNoBlock ? nullptr : leaf_[nb];
      if (leaf) {
        const auto* data = leaf->buffer().data();  // leaf order: offset = x << 6 | y << 3 | z
        for (int x = x0; x < x1; ++x)
          for (int y = y0; y < y1; ++y) {
            const auto* col = data + (((x - x0) << 6) | ((y - y0) << 3));
            for (int z = z0; z < z1; ++z) val[x + G * (y + G * z)] = static_cast<double>(col[z - z0]);
          }
      } else {
        const double v = nb != detail::kNoBlock
                             ? tile_[nb]
                             : static_cast<double>(tree_.getValue(openvdb::Coord(o[0] + x0, o[1] + y0, o[2] + z0)));
        for (int z = z0; z < z1; ++z)
          for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) val[x + G * (y + G * z)] = v;
      }
    }
  }

 private:
  // Bit 0: a value above tau; bit 1: a value at or below it; NaN sets both.
  std::uint8_t side(double v) const { return v > tau_ ? 1 : v <= tau_ ? 2 : 3; }

  // sides[d]: the sides held by the part of the leaf that a block at -8 * d
  // reads, i.e. the voxels whose local coordinate is 0 on every axis in d.
  void summarise(const LeafT& leaf, std::array<std::uint8_t, 8>& sides) const {
    const auto* v = leaf.buffer().data();  // offset = x << 6 | y << 3 | z
    std::uint8_t code[512];
    std::uint8_t full = 0;
    for (int i = 0; i < 512; ++i) {
      const double x = static_cast<double>(v[i]);
      const std::uint8_t gt = x > tau_, le = x <= tau_;
      code[i] = static_cast<std::uint8_t>(gt | (le << 1) | (3 * (1 - (gt | le))));  // NaN: 3
      full |= code[i];
    }
    if (full != 3) {  // one side throughout: so is every part
      sides.fill(full);
      return;
    }
    std::uint8_t px = 0, py = 0, pz = 0, lxy = 0, lxz = 0, lyz = 0;
    for (int i = 0; i < 64; ++i) px |= code[i];  // x = 0: offsets y << 3 | z
    for (int x = 0; x < 8; ++x)
      for (int z = 0; z < 8; ++z) py |= code[x << 6 | z];
    for (int x = 0; x < 8; ++x)
      for (int y = 0; y < 8; ++y) pz |= code[x << 6 | y << 3];
    for (int z = 0; z < 8; ++z) lxy |= code[z];
    for (int y = 0; y < 8; ++y) lxz |= code[y << 3];
    for (int x = 0; x < 8; ++x) lyz |= code[x << 6];
    // d = dx + 2 dy + 4 dz
    sides = {full, px, py, lxy, pz, lxz, lyz, code[0]};
  }

  std::size_t find(const Coord3& c) const {
    if (blocks_.empty()) return detail::kNoBlock;
    if (!table_.empty()) {
      for (int a = 0; a < 3; ++a)
        if ((c[a] >> 3) < lo_[a] || (c[a] >> 3) > hi_[a]) return detail::kNoBlock;
      return table_[slot(c)];
    }
    auto it = std::lower_bound(blocks_.begin(), blocks_.end(), c, sorted_less_);
    return it != blocks_.end() && *it == c ? static_cast<std::size_t>(it - blocks_.begin()) : detail::kNoBlock;
  }
  std::size_t slot(const Coord3& c) const {
    return static_cast<std::size_t>((std::int64_t(c[0] >> 3) - lo_[0]) +
                                    ext_[0] * ((std::int64_t(c[1] >> 3) - lo_[1]) +
                                               ext_[1] * (std::int64_t(c[2] >> 3) - lo_[2])));
  }

  const typename GridT::TreeType& tree_;
  double tau_;
  std::vector<Coord3> blocks_;
  std::vector<std::size_t> table_;
  std::array<std::int32_t, 3> lo_{}, hi_{};
  std::int64_t ext_[3] = {1, 1, 1};
  bool (*sorted_less_)(const Coord3&, const Coord3&) = nullptr;
  std::vector<const LeafT*> leaf_;                  // per block: its leaf node, or null
  std::vector<double> tile_;                        // per block without a leaf: the tile value
  std::vector<std::array<std::uint8_t, 8>> sides_;  // per block, see summarise()
};

}  // namespace

VdbGrid::VdbGrid() : VdbGrid(wrap(openvdb::FloatGrid::create(0.0f))) {}
VdbGrid::VdbGrid(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

VdbGrid VdbGrid::read(const std::string& path, const std::string& grid_name) {
  init_openvdb();
  openvdb::GridPtrVecPtr grids;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, std::string("cannot open: ") + std::strerror(errno));
  try {
    // Read through a stream that throws at the end of the file: OpenVDB reads
    // a block's size without checking that the read succeeded, and in a
    // truncated file then allocates whatever the unset size holds (seen:
    // 600 PB, an abort under AddressSanitizer, and a possible giant
    // allocation otherwise).
    in.exceptions(std::ios::failbit | std::ios::badbit | std::ios::eofbit);
    openvdb::io::Stream stream(in, /*delayLoad=*/false);
    grids = stream.getGrids();
  } catch (const openvdb::Exception& e) {
    throw IoError(path, std::string("not a readable .vdb file (") + e.what() + ")");
  } catch (const std::exception& e) {
    throw IoError(path, std::string("not a readable .vdb file (") + e.what() + ")");
  }
  if (grids)
    for (const auto& g : *grids) {
      if (!g || (!grid_name.empty() && g->getName() != grid_name)) continue;
      if (g->isType<openvdb::FloatGrid>() || g->isType<openvdb::DoubleGrid>()) return VdbGrid(wrap(g));
    }
  throw IoError(path, grid_name.empty() ? "no float or double grid in the file"
                                        : "no float or double grid named '" + grid_name + "'");
}

void VdbGrid::write(const std::string& path) const {
  init_openvdb();
  const std::string tmp = path + ".tmp-hmesh";
  try {
    openvdb::io::File file(tmp);
    openvdb::GridCPtrVec grids{impl_->grid};
    file.write(grids);
    file.close();
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw IoError(path, std::string("cannot write (") + e.what() + ")");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw IoError(path, "cannot write (" + ec.message() + ")");
  }
}

VdbGrid VdbGrid::from_dense(const DenseGridView& data, double background, double voxel_size) {
  if (!std::isfinite(background)) throw InvalidArgument("VdbGrid::from_dense: background must be finite");
  if (!(voxel_size > 0) || !std::isfinite(voxel_size))
    throw InvalidArgument("VdbGrid::from_dense: voxel_size must be positive and finite");
  const auto& d = data.dims();
  for (std::size_t n : d)
    if (n > std::size_t(1) << 30) throw InvalidArgument("VdbGrid::from_dense: grid too large");
  init_openvdb();
  const openvdb::CoordBBox box(openvdb::Coord(0, 0, 0),
                               openvdb::Coord(int(d[0]) - 1, int(d[1]) - 1, int(d[2]) - 1));
  auto convert = [&](auto* values, auto bg) -> openvdb::GridBase::Ptr {
    using T = std::remove_const_t<std::remove_pointer_t<decltype(values)>>;
    using GridT = openvdb::Grid<typename openvdb::tree::Tree4<T, 5, 4, 3>::Type>;
    auto grid = GridT::create(static_cast<T>(bg));
    // Dense only reads here (copyFromDense), the cast is for its constructor.
    openvdb::tools::Dense<T, openvdb::tools::LayoutXYZ> dense(box, const_cast<T*>(values));
    openvdb::tools::copyFromDense(dense, grid->tree(), /*tolerance=*/T(0), /*serial=*/false);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel_size));
    return grid;
  };
  if (data.floats()) return VdbGrid(wrap(convert(data.floats(), float(background))));
  return VdbGrid(wrap(convert(data.doubles(), background)));
}

VdbGrid::ValueType VdbGrid::value_type() const { return impl_->type; }
bool VdbGrid::is_level_set() const { return impl_->grid->getGridClass() == openvdb::GRID_LEVEL_SET; }
double VdbGrid::voxel_size() const { return impl_->grid->voxelSize()[0]; }
double VdbGrid::background() const {
  return visit(*impl_, [](const auto& g) { return static_cast<double>(g.background()); });
}
std::size_t VdbGrid::active_voxel_count() const { return impl_->grid->activeVoxelCount(); }
std::size_t VdbGrid::leaf_count() const {
  return visit(*impl_, [](const auto& g) { return static_cast<std::size_t>(g.tree().leafCount()); });
}
std::string VdbGrid::name() const { return impl_->grid->getName(); }
double VdbGrid::value(const std::array<std::int32_t, 3>& ijk) const {
  return visit(*impl_, [&](const auto& g) {
    return static_cast<double>(g.tree().getValue(openvdb::Coord(ijk[0], ijk[1], ijk[2])));
  });
}

Manifold volumetric_isocontour(const VdbGrid& grid, double tau, bool make_triangles, bool high_is_inside,
                               bool dual_connectivity) {
  if (!std::isfinite(tau)) throw InvalidArgument("volumetric_isocontour: tau must be finite");
  const openvdb::math::Transform& xf = grid.impl().grid->transform();
  if (!xf.isLinear()) throw InvalidArgument("volumetric_isocontour: the grid's transform is not linear");
  detail::ContourOptions o;
  o.tau = tau;
  o.make_triangles = make_triangles;
  o.high_is_inside = high_is_inside;
  o.dual_connectivity = dual_connectivity;
  const openvdb::Vec3d t = xf.indexToWorld(openvdb::Vec3d(0, 0, 0));
  for (int a = 0; a < 3; ++a) {
    openvdb::Vec3d e(0, 0, 0);
    e[a] = 1;
    const openvdb::Vec3d col = xf.indexToWorld(e) - t;
    for (int r = 0; r < 3; ++r) o.xform.linear(r, a) = col[r];
    o.xform.offset[a] = t[a];
  }
  return visit(grid.impl(), [&](const auto& g) {
    using GridT = std::decay_t<decltype(g)>;
    return detail::contour(VdbSource<GridT>(g, tau), o);
  });
}

VdbGrid mesh_to_level_set(const Manifold& m, double voxel_size, double half_width) {
  if (!(voxel_size > 0) || !std::isfinite(voxel_size))
    throw InvalidArgument("mesh_to_level_set: voxel_size must be positive and finite, got " +
                          std::to_string(voxel_size));
  if (!(half_width >= 1) || !std::isfinite(half_width))
    throw InvalidArgument("mesh_to_level_set: half_width must be at least 1 voxel, got " +
                          std::to_string(half_width));
  if (m.no_faces() == 0) throw InvalidArgument("mesh_to_level_set: the mesh has no faces");
  init_openvdb();
  std::vector<std::uint32_t> remap(m.no_allocated_vertices(), 0xffffffffu);
  std::vector<openvdb::Vec3s> points;
  points.reserve(m.no_vertices());
  for (VertexID v : m.vertices()) {
    const Vec3& p = m.pos(v);
    for (int a = 0; a < 3; ++a) {
      const double idx = p[a] / voxel_size;
      if (!std::isfinite(idx) || std::abs(idx) > double(1 << 30))
        throw InvalidArgument("mesh_to_level_set: the mesh spans more than 2^30 voxels (or has a non-finite "
                              "position) at voxel_size " + std::to_string(voxel_size));
    }
    remap[v.index()] = static_cast<std::uint32_t>(points.size());
    points.emplace_back(float(p[0]), float(p[1]), float(p[2]));
  }
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  tris.reserve(m.no_faces());
  std::vector<std::uint32_t> corners;
  for (FaceID f : m.faces()) {
    corners.clear();
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) { corners.push_back(remap[m.vert(h).index()]); });
    if (corners.size() == 4) {
      quads.emplace_back(corners[0], corners[1], corners[2], corners[3]);
    } else {
      for (std::size_t i = 1; i + 1 < corners.size(); ++i) tris.emplace_back(corners[0], corners[i], corners[i + 1]);
    }
  }
  const auto xform = openvdb::math::Transform::createLinearTransform(voxel_size);
  auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, tris, quads, float(half_width));
  return VdbGrid(wrap(grid));
}

}  // namespace hmesh

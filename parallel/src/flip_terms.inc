// The dihedral / curvature energy changes of a batch of edge flips, lane by
// lane (one edge per lane). Included twice by flips.cpp: once for SSE2 (two
// lanes per register) and once in an AVX2 region (four lanes), each time
// inside its own namespace that defines the register type vd, its width kW
// and the operations ld, st, set1, add, sub, mul, div, sqrt, min_, max_,
// and_ and gt (no fused multiply-add: every operation rounds once, as the
// scalar code does).
//
// Each lane goes through the operations evaluate() applies to its edge, in
// the same order (Eigen's cross product and its dot products and squared
// norms summed as (x + y) + z), so the results have the same bits whatever
// the register width; the batch layout only lets independent edges share
// registers and overlap their long square-root and division chains.

/// u . v, summed (x + y) + z as Eigen's dot() of two Vec3 does.
inline vd dot(const vd (&u)[3], const vd (&v)[3]) {
  return add(add(mul(u[0], v[0]), mul(u[1], v[1])), mul(u[2], v[2]));
}

/// Fill b.delta and b.tol for the lanes [0, n) of b (lanes up to
/// kBatchLanes(n) zero-filled by the caller). K is term_kind() of the
/// energy, inv_gamma its power (used by kPowAny only).
template <int K>
void batch_terms(TermBatch& b, std::size_t n, double inv_gamma) {
  static_assert(K >= 0);
  const std::size_t lanes = padded_lanes(n);
  const vd one = set1(1.0), minus_one = set1(-1.0), zero = set1(0.0);
  // Stage 1: the unit normals of the two new triangles, the six lengths and
  // the ten clamped cosines (terms in TermBatch order).
  for (std::size_t i = 0; i < lanes; i += kW) {
    vd p[4][3];
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 3; ++c) p[k][c] = ld(&b.p[k][c][i]);
    // cross(p1 - p0, p2 - p0) as Eigen computes it; g1 of (a, c, d), g2 of (b, d, c).
    auto unit_normal = [&](int k0, int k1, int k2, vd (&g)[3]) {
      const vd ux = sub(p[k1][0], p[k0][0]), uy = sub(p[k1][1], p[k0][1]), uz = sub(p[k1][2], p[k0][2]);
      const vd vx = sub(p[k2][0], p[k0][0]), vy = sub(p[k2][1], p[k0][1]), vz = sub(p[k2][2], p[k0][2]);
      const vd nx = sub(mul(uy, vz), mul(uz, vy));
      const vd ny = sub(mul(uz, vx), mul(ux, vz));
      const vd nz = sub(mul(ux, vy), mul(uy, vx));
      const vd l = sqrt(add(add(mul(nx, nx), mul(ny, ny)), mul(nz, nz)));
      const vd keep = gt(l, zero);  // a zero or NaN length gives the zero normal
      g[0] = and_(div(nx, l), keep);
      g[1] = and_(div(ny, l), keep);
      g[2] = and_(div(nz, l), keep);
    };
    vd g1[3], g2[3];
    unit_normal(0, 2, 3, g1);
    unit_normal(1, 3, 2, g2);
    auto length = [&](int k0, int k1) {
      const vd x = sub(p[k0][0], p[k1][0]), y = sub(p[k0][1], p[k1][1]), z = sub(p[k0][2], p[k1][2]);
      return sqrt(add(add(mul(x, x), mul(y, y)), mul(z, z)));
    };
    // a = 0, b = 1, c = 2, d = 3.
    const vd lab = length(0, 1), lcd = length(2, 3), lac = length(0, 2), lcb = length(2, 1),
             lbd = length(1, 3), lda = length(3, 0);
    auto load3 = [&](const double (&v)[3][kBatch], vd (&r)[3]) {
      for (int c = 0; c < 3; ++c) r[c] = ld(&v[c][i]);
    };
    vd na[3], nb[3], nc[3], nd[3], n1[3], n2[3];
    load3(b.no[0], na);
    load3(b.no[1], nb);
    load3(b.no[2], nc);
    load3(b.no[3], nd);
    load3(b.n[0], n1);
    load3(b.n[1], n2);
    // clamp_cos: min(c, 1) gives 1 for NaN as std::min(1.0, c) does.
    auto clamp = [&](vd c) { return max_(min_(c, one), minus_one); };
    const vd len[10] = {lab, lac, lcb, lbd, lda, lcd, lac, lcb, lbd, lda};
    const vd cs[10] = {dot(n1, n2), dot(n1, na), dot(n1, nb), dot(n2, nc), dot(n2, nd),
                       dot(g1, g2), dot(g1, na), dot(g2, nb), dot(g2, nc), dot(g1, nd)};
    for (int j = 0; j < 10; ++j) {
      st(&b.len[j][i], len[j]);
      st(&b.t[j][i], clamp(cs[j]));
    }
  }
  // Stage 2: f(c) times the length.
  if constexpr ((K & kAngle) != 0) {
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; ++i) b.t[j][i] = std::acos(b.t[j][i]);
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; i += kW) st(&b.t[j][i], mul(ld(&b.len[j][i]), ld(&b.t[j][i])));
  } else {
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; i += kW)
        st(&b.t[j][i], mul(ld(&b.len[j][i]), sub(one, ld(&b.t[j][i]))));
  }
  // Stage 3: the power 1 / gamma.
  constexpr int kPow = K & 3;
  if constexpr (kPow == kPowQuarter) {
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; i += kW) st(&b.t[j][i], sqrt(sqrt(ld(&b.t[j][i]))));
  } else if constexpr (kPow == kPowHalf) {
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; i += kW) st(&b.t[j][i], sqrt(ld(&b.t[j][i])));
  } else if constexpr (kPow == kPowAny) {
    for (int j = 0; j < 10; ++j)
      for (std::size_t i = 0; i < lanes; ++i) b.t[j][i] = std::pow(b.t[j][i], inv_gamma);
  }
  // Stage 4: the sums before and after, the outer terms only where a face
  // lies across (a skipped term adds +0.0, which changes no bit: the sums are
  // never -0.0), and the change with its tolerance.
  const vd rel = set1(1e-12), tiny = set1(std::numeric_limits<double>::min());
  for (std::size_t i = 0; i < lanes; i += kW) {
    vd before = ld(&b.t[0][i]), after = ld(&b.t[5][i]);
    for (int j = 1; j < 5; ++j) {
      const vd keep = ld(&b.keep[j - 1][i]);
      before = add(before, and_(ld(&b.t[j][i]), keep));
      after = add(after, and_(ld(&b.t[j + 5][i]), keep));
    }
    st(&b.delta[i], sub(after, before));
    st(&b.tol[i], add(mul(rel, add(before, after)), tiny));
  }
}

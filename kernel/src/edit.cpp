// Local topology edits of class Manifold: removal, flips, collapses, splits,
// stitching, merging and hole filling.
//
// Semantics follow GEL (src/GEL/HMesh/Manifold.cpp). The one structural
// difference is that our halfedges are paired for life (opp(h) == h ^ 1), so
// where GEL "glues" two halfedges of different edges we keep one edge, let its
// halfedge take the place of the other edge's halfedge in that loop, and kill
// the other edge (see replace_in_loop below).
//
// Every edit that may refuse checks all its preconditions before it writes
// anything, so a refusal leaves the mesh byte-identical. Ids that are not in
// use throw InvalidArgument (through check_vertex/check_face/check_halfedge).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {
namespace {

const HalfEdgeID kNoHalfEdge{};

bool is_hole(const Manifold& m, HalfEdgeID h) { return !m.face(h).valid(); }

/// The vertices adjacent to v, in ccw order from out(v).
std::vector<VertexID> one_ring(const Manifold& m, VertexID v) {
  std::vector<VertexID> r;
  m.for_each_outgoing(v, [&](HalfEdgeID h) { r.push_back(m.vert(h)); });
  return r;
}

std::vector<VertexID> sorted_ring(const Manifold& m, VertexID v) {
  std::vector<VertexID> r = one_ring(m, v);
  std::sort(r.begin(), r.end());
  return r;
}

/// The distinct faces around v (holes skipped), sorted.
std::vector<FaceID> sorted_faces(const Manifold& m, VertexID v) {
  std::vector<FaceID> r;
  m.for_each_outgoing(v, [&](HalfEdgeID h) {
    if (m.face(h).valid()) r.push_back(m.face(h));
  });
  std::sort(r.begin(), r.end());
  r.erase(std::unique(r.begin(), r.end()), r.end());
  return r;
}

template <class T>
std::vector<T> intersect_sorted(const std::vector<T>& a, const std::vector<T>& b) {
  std::vector<T> r;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(r));
  return r;
}

int valency_of(const Manifold& m, VertexID v) {
  int n = 0;
  m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
  return n;
}

/// By the out() invariant a vertex is on a boundary iff out(v) is a boundary
/// halfedge.
bool vertex_on_hole(const Manifold& m, VertexID v) {
  const HalfEdgeID h = m.out(v);
  return h.valid() && is_hole(m, h);
}

bool adjacent(const Manifold& m, VertexID a, VertexID b) {
  bool c = false;
  m.for_each_outgoing(a, [&](HalfEdgeID h) { c = c || m.vert(h) == b; });
  return c;
}

bool is_triangle_loop(const Manifold& m, HalfEdgeID h) {
  return m.next(m.next(m.next(h))) == h;
}

/// Halfedge `keep` takes the place of halfedge `gone` in gone's loop (same
/// direction and end points assumed). gone's edge must be killed afterwards.
void replace_in_loop(Manifold& m, HalfEdgeID keep, HalfEdgeID gone) {
  const HalfEdgeID p = m.prev(gone), n = m.next(gone);
  const FaceID f = m.face(gone);
  m.link(p, keep);
  m.link(keep, n);
  m.set_face(keep, f);
  if (f.valid() && m.last(f) == gone) m.set_last(f, keep);
}

void isolate_and_kill(Manifold& m, VertexID v) {
  m.set_out(v, kNoHalfEdge);
  m.kill_vertex(v);
}

/// Remove an edge with no face on either side, splicing the loops around it.
/// A vertex left without edges is removed.
void remove_faceless_edge(Manifold& m, HalfEdgeID a) {
  const HalfEdgeID b = Manifold::opp(a);
  const VertexID u = m.vert(b), w = m.vert(a);
  const HalfEdgeID pa = m.prev(a), na = m.next(a), pb = m.prev(b), nb = m.next(b);
  // At u the incoming/outgoing pairs are (pa, a) and (b, nb); without a and b
  // pa continues into nb. If nb == a, the edge was u's only one.
  if (nb == a) {
    isolate_and_kill(m, u);
  } else {
    m.link(pa, nb);
    m.set_out(u, nb);
  }
  if (na == b) {
    isolate_and_kill(m, w);
  } else {
    m.link(pb, na);
    m.set_out(w, na);
  }
  m.kill_edge(edge_of(a));
}

/// After a collapse, the loop of h may have shrunk to two halfedges {h, n}:
/// then the two edges h and n run between the same two vertices. Keep h's
/// edge (h takes the place of opp(n) on the far side), kill n's edge and the
/// 2-gon's face. Returns true if it did that.
bool remove_if_two_gon(Manifold& m, HalfEdgeID h) {
  const HalfEdgeID n = m.next(h);
  if (m.next(n) != h) return false;
  const FaceID f = m.face(h);
  const VertexID a = m.source(h), b = m.vert(h);  // h: a -> b, n: b -> a
  const HalfEdgeID far = Manifold::opp(n);         // a -> b, on the other side
  replace_in_loop(m, h, far);
  if (f.valid()) m.kill_face(f);
  m.kill_edge(edge_of(n));
  m.set_out(a, h);
  m.set_out(b, Manifold::opp(h));
  return true;
}

}  // namespace

// --------------------------------------------------------------------- fix_out
void Manifold::fix_out(VertexID v) {
  const HalfEdgeID h0 = out(v);
  if (!h0.valid() || !face(h0).valid()) return;
  HalfEdgeID h = h0;
  std::size_t guard = he_next_.size() + 1;
  do {
    if (!face(h).valid()) {
      set_out(v, h);
      return;
    }
    h = opp(prev(h));
  } while (h != h0 && --guard > 0);
}

// --------------------------------------------------------------------- removal
bool Manifold::remove_face(FaceID fid) {
  check_face(fid, "remove_face");
  // A corner of a removed face can end up touching two holes; as in GEL that
  // is allowed (valid() accepts it), so vertex ids stay stable.
  std::vector<HalfEdgeID> loop;
  std::vector<VertexID> corners;
  for_each_face_halfedge(fid, [&](HalfEdgeID h) {
    loop.push_back(h);
    corners.push_back(vert(h));
  });
  for (HalfEdgeID h : loop) set_face(h, InvalidFaceID);
  kill_face(fid);
  // Edges of the face that were on a boundary now have no face at all.
  for (HalfEdgeID h : loop)
    if (halfedge_in_use(h) && !face(opp(h)).valid()) remove_faceless_edge(*this, h);
  for (VertexID v : corners) {
    if (vertex_in_use(v)) fix_out(v);
  }
  return true;
}

bool Manifold::remove_edge(HalfEdgeID hid) {
  check_halfedge(hid, "remove_edge");
  const FaceID f0 = face(hid), f1 = face(opp(hid));
  if (f0.valid()) remove_face(f0);
  if (f1.valid() && face_in_use(f1)) remove_face(f1);
  if (halfedge_in_use(hid)) {
    // Only an edge that had no face on either side gets here.
    const VertexID a = vert(hid), b = vert(opp(hid));
    remove_faceless_edge(*this, hid);
    if (vertex_in_use(a)) fix_out(a);
    if (vertex_in_use(b)) fix_out(b);
  }
  return true;
}

bool Manifold::remove_vertex(VertexID vid) {
  check_vertex(vid, "remove_vertex");
  // Removing every face around vid leaves all its edges faceless; they go, and
  // vid with them (GEL: merge the one-ring into one face, then remove it).
  std::vector<FaceID> faces;
  for_each_outgoing(vid, [&](HalfEdgeID h) {
    const FaceID f = face(h);
    if (f.valid() && std::find(faces.begin(), faces.end(), f) == faces.end()) faces.push_back(f);
  });
  for (FaceID f : faces)
    if (face_in_use(f)) remove_face(f);
  if (vertex_in_use(vid)) {
    // An isolated vertex (GEL would keep it; removing it is what was asked),
    // or one whose only edges had no face (not produced by our edits).
    std::vector<HalfEdgeID> rest;
    for_each_outgoing(vid, [&](HalfEdgeID h) { rest.push_back(h); });
    for (HalfEdgeID h : rest) {
      if (!halfedge_in_use(h)) continue;
      const VertexID w = vert(h);
      remove_faceless_edge(*this, h);
      if (vertex_in_use(w)) fix_out(w);
    }
    if (vertex_in_use(vid)) isolate_and_kill(*this, vid);
  }
  return true;
}

// ------------------------------------------------------------------------ flip
bool Manifold::precond_flip_edge(HalfEdgeID h) const {
  check_halfedge(h, "precond_flip_edge");
  const HalfEdgeID ho = opp(h);
  const FaceID hf = face(h), hof = face(ho);
  if (!hf.valid() || !hof.valid()) return false;
  if (!is_triangle_loop(*this, h) || !is_triangle_loop(*this, ho)) return false;
  // As GEL: an interior end point must keep valency >= 3 (boundary end points
  // may drop to 2, which is still a valid boundary corner).
  const VertexID hv = vert(h), hov = vert(ho);
  if (valency_of(*this, hv) < 4 && !vertex_on_hole(*this, hv)) return false;
  if (valency_of(*this, hov) < 4 && !vertex_on_hole(*this, hov)) return false;
  const VertexID hnv = vert(next(h)), honv = vert(next(ho));
  if (hnv == honv || adjacent(*this, hnv, honv)) return false;
  return true;
}

bool Manifold::flip_edge(HalfEdgeID h) {
  check_halfedge(h, "flip_edge");
  if (!precond_flip_edge(h)) return false;
  const HalfEdgeID hn = next(h), hp = prev(h), ho = opp(h), hon = next(ho), hop = prev(ho);
  const FaceID hf = face(h), hof = face(ho);
  const VertexID hv = vert(h), hov = vert(ho), hnv = vert(hn), honv = vert(hon);
  // Before: hf = (h: hov->hv, hn: hv->hnv, hp: hnv->hov),
  //         hof = (ho: hv->hov, hon: hov->honv, hop: honv->hv).
  // After:  hf = (hn, h: hnv->honv, hop), hof = (hon, ho: honv->hnv, hp).
  set_face(hop, hf);
  set_face(hp, hof);
  set_last(hf, h);
  set_last(hof, ho);
  link(hn, h);
  link(h, hop);
  link(hop, hn);
  link(hon, ho);
  link(ho, hp);
  link(hp, hon);
  set_vert(h, honv);
  set_vert(ho, hnv);
  if (out(hv) == ho) set_out(hv, hn);
  if (out(hov) == h) set_out(hov, hon);
  return true;
}

// -------------------------------------------------------------------- collapse
bool Manifold::precond_collapse_edge(HalfEdgeID h) const {
  check_halfedge(h, "precond_collapse_edge");
  const HalfEdgeID ho = opp(h);
  const VertexID v0 = source(h), v1 = vert(h);

  // 1. vertices adjacent to both end points.
  std::vector<VertexID> link0 = sorted_ring(*this, v0), link1 = sorted_ring(*this, v1);
  std::vector<VertexID> lisect = intersect_sorted(link0, link1);

  // 7. a face in both one-rings that is not on the edge would become
  // non-simple. The faces on the edge are skipped through h and ho; holes
  // count as a face here too (both ends on a boundary, edge inside: test 6).
  std::vector<FaceID> faces0, faces1;
  for_each_outgoing(v0, [&](HalfEdgeID x) {
    if (x != h) faces0.push_back(face(x));
  });
  for_each_outgoing(v1, [&](HalfEdgeID x) {
    if (x != ho) faces1.push_back(face(x));
  });
  std::sort(faces0.begin(), faces0.end());
  std::sort(faces1.begin(), faces1.end());
  if (!intersect_sorted(faces0, faces1).empty()) return false;

  // 2 and 5. a triangle (or triangular hole) on the edge disappears; its
  // third vertex loses an edge and must keep at least two.
  const bool tri0 = is_triangle_loop(*this, h), tri1 = is_triangle_loop(*this, ho);
  VertexID apex0, apex1;
  if (tri0) {
    apex0 = vert(next(h));
    if (valency_of(*this, apex0) < 3) return false;
    lisect.erase(std::remove(lisect.begin(), lisect.end(), apex0), lisect.end());
  }
  if (tri1) {
    apex1 = vert(next(ho));
    if (valency_of(*this, apex1) < 3) return false;
    lisect.erase(std::remove(lisect.begin(), lisect.end(), apex1), lisect.end());
  }
  // Two triangles with the same third vertex: a pillow, nothing sensible left.
  if (tri0 && tri1 && apex0 == apex1) return false;
  // 3. any other common neighbour would end up joined twice to v1.
  if (!lisect.empty()) return false;
  // 4. tetrahedron test.
  if (tri0 && tri1 && link0.size() == 3 && link1.size() == 3) return false;
  // 6. do not merge holes.
  if (vertex_on_hole(*this, v0) && vertex_on_hole(*this, v1) && face(h).valid() &&
      face(ho).valid())
    return false;
  return true;
}

bool Manifold::collapse_edge(HalfEdgeID h, bool avg_vertices) {
  check_halfedge(h, "collapse_edge");
  if (!precond_collapse_edge(h)) return false;
  const HalfEdgeID ho = opp(h);
  const VertexID v0 = source(h), v1 = vert(h);
  const HalfEdgeID hn = next(h), hp = prev(h), hon = next(ho), hop = prev(ho);
  const FaceID f = face(h), fo = face(ho);

  if (avg_vertices) pos(v1) = 0.5 * (pos(v0) + pos(v1));

  // Every halfedge into v0 now goes into v1.
  std::vector<HalfEdgeID> incoming;
  for_each_outgoing(v0, [&](HalfEdgeID x) { incoming.push_back(opp(x)); });
  for (HalfEdgeID x : incoming) set_vert(x, v1);

  // Take h and ho out of their loops.
  link(hp, hn);
  if (f.valid() && last(f) == h) set_last(f, hn);
  link(hop, hon);
  if (fo.valid() && last(fo) == ho) set_last(fo, hon);
  isolate_and_kill(*this, v0);
  kill_edge(edge_of(h));
  set_out(v1, hn);

  // Triangles on the edge have become 2-gons. When v0 or v1 had valency 2,
  // the edge killed by the first removal can be hon's (or hn's) own edge.
  const VertexID a0 = vert(hn), a1 = vert(hon);
  remove_if_two_gon(*this, hn);
  if (halfedge_in_use(hon)) remove_if_two_gon(*this, hon);
  // hn and hon both leave v1 now; at least one of them survives.
  set_out(v1, halfedge_in_use(hn) ? hn : hon);
  fix_out(v1);
  fix_out(a0);
  fix_out(a1);
  return true;
}

// ----------------------------------------------------------------------- split
FaceID Manifold::split_face_by_edge(FaceID fid, VertexID v0, VertexID v1) {
  check_face(fid, "split_face_by_edge");
  check_vertex(v0, "split_face_by_edge");
  check_vertex(v1, "split_face_by_edge");
  if (v0 == v1) return InvalidFaceID;
  // h0: the halfedge of fid leaving v0; h: the one arriving at v1 after it.
  HalfEdgeID h0, h;
  for_each_face_halfedge(fid, [&](HalfEdgeID x) {
    if (source(x) == v0) h0 = x;
  });
  if (!h0.valid()) return InvalidFaceID;
  for (HalfEdgeID x = h0;;) {
    if (vert(x) == v1) {
      h = x;
      break;
    }
    x = next(x);
    if (x == h0) break;
  }
  if (!h.valid()) return InvalidFaceID;
  // Adjacent corners, or already joined elsewhere: the new edge would duplicate one.
  if (adjacent(*this, v0, v1)) return InvalidFaceID;

  const HalfEdgeID h1 = next(h), hl = prev(h0);  // h1 .. hl go to the new face
  const HalfEdgeID ha = add_edge_element();      // v1 -> v0, stays in fid
  const HalfEdgeID hb = opp(ha);                 // v0 -> v1, in the new face
  const FaceID f2 = add_face_element();
  fattr_.copy_element(fid.index(), f2.index());
  for (HalfEdgeID x = h1;; x = next(x)) {
    set_face(x, f2);
    if (x == hl) break;
  }
  link(h, ha);
  link(ha, h0);
  set_vert(ha, v0);
  set_face(ha, fid);
  set_last(fid, ha);
  link(hl, hb);
  link(hb, h1);
  set_vert(hb, v1);
  set_face(hb, f2);
  set_last(f2, hb);
  return f2;
}

VertexID Manifold::split_face_by_vertex(FaceID fid) {
  check_face(fid, "split_face_by_vertex");
  std::vector<HalfEdgeID> loop;
  Vec3 c = Vec3::Zero();
  for_each_face_halfedge(fid, [&](HalfEdgeID x) {
    loop.push_back(x);
    c += pos(vert(x));
  });
  const std::size_t n = loop.size();
  c /= static_cast<double>(n);
  const VertexID v = add_vertex(c);
  // Spoke i joins corner vert(loop[i]) and v: spoke[i] points to v, opp(spoke[i])
  // leaves v. Triangle i is (opp(spoke[i-1]), loop[i], spoke[i]).
  std::vector<HalfEdgeID> spoke(n);
  for (std::size_t i = 0; i < n; ++i) spoke[i] = add_edge_element();
  for (std::size_t i = 0; i < n; ++i) {
    const HalfEdgeID in = spoke[i], out_h = opp(spoke[(i + n - 1) % n]), e = loop[i];
    const FaceID fi = add_face_element();
    fattr_.copy_element(fid.index(), fi.index());
    set_vert(in, v);
    set_vert(opp(in), vert(e));
    link(out_h, e);
    link(e, in);
    link(in, out_h);
    set_face(out_h, fi);
    set_face(e, fi);
    set_face(in, fi);
    set_last(fi, out_h);
  }
  set_out(v, opp(spoke[n - 1]));
  kill_face(fid);
  return v;
}

VertexID Manifold::split_edge(HalfEdgeID h) {
  check_halfedge(h, "split_edge");
  const HalfEdgeID ho = opp(h);
  const VertexID v = vert(h), vo = vert(ho);  // h: vo -> v
  const HalfEdgeID hp = prev(h), hon = next(ho);
  const VertexID vn = add_vertex(0.5 * (pos(v) + pos(vo)));
  const HalfEdgeID hn = add_edge_element();  // vo -> vn, new prev of h
  const HalfEdgeID hno = opp(hn);            // vn -> vo, new next of ho
  eattr_.copy_element(edge_of(h).index(), edge_of(hn).index());
  hattr_.copy_element(h.index(), hn.index());
  hattr_.copy_element(ho.index(), hno.index());
  // h now runs vn -> v and ho runs v -> vn.
  set_vert(hn, vn);
  set_vert(ho, vn);
  set_vert(hno, vo);
  set_face(hn, face(h));
  set_face(hno, face(ho));
  link(hp, hn);
  link(hn, h);
  link(ho, hno);
  link(hno, hon);
  if (out(vo) == h) set_out(vo, hn);
  set_out(vn, face(h).valid() ? hno : h);
  return vn;
}

// -------------------------------------------------------------------- stitching
bool Manifold::stitch_boundary_edges(HalfEdgeID h0, HalfEdgeID h1) {
  check_halfedge(h0, "stitch_boundary_edges");
  check_halfedge(h1, "stitch_boundary_edges");
  if (h0 == h1 || h1 == opp(h0)) return false;
  if (face(h0).valid() || face(h1).valid()) return false;
  const HalfEdgeID h0o = opp(h0), h1o = opp(h1);
  const FaceID f0 = face(h0o), f1 = face(h1o);
  if (!f0.valid() || !f1.valid() || f0 == f1) return false;
  // h0: v1a -> v0a, h1: v0b -> v1b. v0b merges into v0a and v1b into v1a.
  const VertexID v0a = vert(h0), v1a = vert(h0o), v0b = vert(h1o), v1b = vert(h1);
  if (adjacent(*this, v0a, v0b) || adjacent(*this, v1a, v1b)) return false;
  const bool weld0 = v0a != v0b, weld1 = v1a != v1b;
  if (weld0 && weld1 && (adjacent(*this, v0a, v1b) || adjacent(*this, v1a, v0b))) return false;
  const HalfEdgeID h0n = next(h0), h0p = prev(h0), h1n = next(h1), h1p = prev(h1);
  // A notch: the boundary runs v0a -> x -> v0b between h0 and h1. Welding
  // closes it, and its two edges (both to x) are zipped into one as well.
  const bool notch0 = weld0 && next(h0n) == h1p;
  const bool notch1 = weld1 && next(h1n) == h0p;
  auto weld_ok = [&](VertexID a, VertexID b, bool other_same, VertexID other, bool notch,
                     VertexID x) {
    // No face may hold both (it would visit the merged vertex twice) and no
    // vertex may be joined to both (it would be joined twice), except the
    // ones whose two edges merge as part of this stitch.
    if (!intersect_sorted(sorted_faces(*this, a), sorted_faces(*this, b)).empty()) return false;
    std::vector<VertexID> common = intersect_sorted(sorted_ring(*this, a), sorted_ring(*this, b));
    for (VertexID w : common) {
      if (other_same && w == other) continue;
      if (notch && w == x) continue;
      return false;
    }
    return true;
  };
  if (weld0 && !weld_ok(v0a, v0b, !weld1, v1a, notch0, vert(h0n))) return false;
  if (weld1 && !weld_ok(v1a, v1b, !weld0, v0a, notch1, vert(h1n))) return false;

  // ---- all checks done; edit.
  std::vector<HalfEdgeID> in0, in1;
  if (weld0) for_each_outgoing(v0b, [&](HalfEdgeID x) { in0.push_back(opp(x)); });
  if (weld1) for_each_outgoing(v1b, [&](HalfEdgeID x) { in1.push_back(opp(x)); });
  for (HalfEdgeID x : in0) set_vert(x, v0a);
  for (HalfEdgeID x : in1) set_vert(x, v1a);
  // Take h0 and h1 out of the boundary loops: at the merged V0 the boundary
  // that came in through h1p continues with h0n, at V1 h0p continues with h1n.
  if (h0n != h1) link(h1p, h0n);
  if (h1n != h0) link(h0p, h1n);
  // h0 becomes the halfedge of f1 that h1o was; h1's edge goes.
  replace_in_loop(*this, h0, h1o);
  kill_edge(edge_of(h1));
  if (weld0) isolate_and_kill(*this, v0b);
  if (weld1) isolate_and_kill(*this, v1b);
  set_out(v0a, h0o);
  set_out(v1a, h0);
  VertexID x0, x1;
  if (notch0) {
    // Loop h0n (V0 -> x), h1p (x -> V0): keep h0n's edge.
    x0 = vert(h0n);
    replace_in_loop(*this, h0n, opp(h1p));
    kill_edge(edge_of(h1p));
    set_out(x0, opp(h0n));
  }
  if (notch1) {
    x1 = vert(h1n);
    replace_in_loop(*this, h1n, opp(h0p));
    kill_edge(edge_of(h0p));
    set_out(x1, opp(h1n));
  }
  fix_out(v0a);
  fix_out(v1a);
  if (x0.valid()) fix_out(x0);
  if (x1.valid()) fix_out(x1);
  return true;
}

// --------------------------------------------------------------- merge / close
bool Manifold::merge_faces(HalfEdgeID h) {
  check_halfedge(h, "merge_faces");
  const HalfEdgeID ho = opp(h);
  const FaceID f = face(h), fo = face(ho);
  if (!f.valid() || !fo.valid() || f == fo) return false;
  const VertexID v = vert(h), vo = vert(ho);  // h: vo -> v
  // An end point of valency 2 would be left dangling.
  if (valency_of(*this, v) < 3 || valency_of(*this, vo) < 3) return false;
  // GEL refuses when next(h) and next(ho) end at the same vertex; more
  // generally, if the faces share any vertex besides v and vo (hence any
  // other edge) the merged polygon would visit it twice: refuse.
  std::vector<VertexID> cf, cfo;
  for_each_face_halfedge(f, [&](HalfEdgeID x) { cf.push_back(vert(x)); });
  for_each_face_halfedge(fo, [&](HalfEdgeID x) { cfo.push_back(vert(x)); });
  std::sort(cf.begin(), cf.end());
  std::sort(cfo.begin(), cfo.end());
  if (intersect_sorted(cf, cfo).size() != 2) return false;

  const HalfEdgeID hn = next(h), hp = prev(h), hon = next(ho), hop = prev(ho);
  for (HalfEdgeID x = hon; x != ho; x = next(x)) set_face(x, f);
  link(hop, hn);
  link(hp, hon);
  set_last(f, hn);
  if (out(vo) == h) set_out(vo, hon);
  if (out(v) == ho) set_out(v, hn);
  kill_edge(edge_of(h));
  kill_face(fo);
  return true;
}

FaceID Manifold::close_hole(HalfEdgeID h) {
  check_halfedge(h, "close_hole");
  if (face(h).valid()) return face(h);
  const FaceID f = add_face_element();
  std::vector<VertexID> corners;
  HalfEdgeID x = h;
  do {
    set_face(x, f);
    corners.push_back(vert(x));
    x = next(x);
  } while (x != h);
  set_last(f, h);
  // A corner may still lie on another hole; otherwise out() stays as it is.
  for (VertexID v : corners) fix_out(v);
  return f;
}

}  // namespace hmesh

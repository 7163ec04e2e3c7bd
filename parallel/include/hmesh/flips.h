#pragma once
/// Edge-flip optimisation (pygel3d minimize_curvature, minimize_dihedral_angle,
/// maximize_min_angle, optimize_valency, randomize_mesh), in parallel.
///
/// All five flip edges and never move a vertex. They run in deterministic
/// parallel rounds instead of GEL's sequential priority queue: each round
/// evaluates the energy change of flipping every edge whose neighbourhood
/// changed, picks the improving flips that are the best (lowest energy change,
/// ties by edge id) among all candidates sharing one of their four vertices,
/// and applies those together. Selected flips touch disjoint vertex sets, so
/// the result is bit-identical for any thread count. Rounds repeat until no
/// flip improves the energy (at most 10000 rounds, GEL's per-edge limit).
///
/// A flip is only considered where the kernel's precond_flip_edge holds (two
/// triangles, end points keep valency >= 3, the new diagonal does not exist
/// yet); boundary edges are never flipped. Non-triangle faces are left alone.
///
/// Annealing (anneal = true) follows GEL's schedule: the temperature starts at
/// -2 x the most negative energy change, falls by 10% every fifth pass; each
/// pass visits every interior edge once, in an order given by a counter-based
/// hash, flips it if that lowers the energy or else with probability
/// min(0.9999, exp(-delta / T)); it stops after a pass without flips or
/// max_iter passes. The random numbers are hashes of (pass, edge id), so the
/// result is reproducible and independent of the thread count. As in GEL,
/// annealing skips flips that would leave a dihedral angle cosine below -0.4;
/// unlike GEL it also skips flips that would make a zero-area triangle (on a
/// flat grid GEL's randomize_mesh makes such slivers, which no later flip can
/// always undo).
///
/// Cost: every edge is evaluated once, then each round evaluates only the
/// edges next to the previous round's flips (found by a scan of one flag byte
/// per edge, in id order, and evaluated in batches whose memory reads are
/// prefetched together); extra memory about 15 bytes per vertex, 1 per face
/// (plus 24 for dihedral, curvature and annealing: the face normals), 1 per
/// edge and 32 per candidate flip. Thread safety: the mesh is edited in place;
/// no other access to it may run meanwhile.
#include "hmesh/manifold.h"

namespace hmesh {

/// Minimise the integrated absolute mean curvature, sum over edges of
/// length x dihedral angle (GEL's CurvatureEnergy, which sums the same edge
/// terms per vertex ring), by flipping edges.
void minimize_curvature(Manifold& m, bool anneal = false);

/// Minimise the dihedral energy, sum over interior edges of
/// (length x (1 - cos angle))^(1/gamma), or (length x angle)^(1/gamma) when
/// alpha, as GEL's DihedralEnergy (angle between the two face normals).
/// @param max_iter  passes of annealing (ignored unless anneal), >= 0
/// @param gamma     finite, > 0
/// @throws hmesh::InvalidArgument on a negative max_iter or a bad gamma
void minimize_dihedral_angle(Manifold& m, int max_iter = 10000, bool anneal = false,
                             bool alpha = false, double gamma = 4.0);

/// Raise the smallest angle of the triangle pairs by flipping edges (Lawson's
/// Delaunay flips on a surface): an edge is flipped if the smaller of the two
/// triangles' minimum angles grows, and only where the two new triangles'
/// normals agree (dot product > dihedral_thresh), so the shape is kept.
/// Difference from GEL: GEL's MinAngleEnergy compares the smallest cosines,
/// i.e. it reduces the largest angle despite its name; this function does what
/// the name and pygel3d's documentation say. The smallest angle of the mesh
/// never decreases.
/// @throws hmesh::InvalidArgument on a NaN dihedral_thresh
void maximize_min_angle(Manifold& m, double dihedral_thresh = 0.95, bool anneal = false);

/// Move valencies towards 6 inside and 4 on the boundary by flipping edges
/// (GEL's ValencyEnergy: sum of squared deviations at the four quad vertices).
void optimize_valency(Manifold& m, bool anneal = false);

/// Random flips (GEL's randomize_mesh: annealing on a random energy at T = 1):
/// each of max_iter passes visits every interior edge once in hash order and
/// flips it with probability exp(-u), u a hash-uniform number in [0, 1).
/// Reproducible: the same input gives the same output on any thread count.
/// @throws hmesh::InvalidArgument on a negative max_iter
void randomize_mesh(Manifold& m, int max_iter = 1);

}  // namespace hmesh

#pragma once
// Internal entry point of quadric_simplify with its phases switchable, for
// tests and measurements (not installed; quadric_simplify() is the public
// function and always uses the defaults below).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh::detail {

/// log2 of the number of consecutive (Morton-ordered) vertex ids in one
/// patch of the patch phase: fixed, so the patches depend on the mesh alone.
inline constexpr std::uint32_t kSimplifyPatchShift = 14;  // 16384 vertices

struct SimplifyOptions {
  /// Run the patch phase before the rounds.
  bool patch_phase = true;
  /// Run the rounds after the patch phase (off only to test the patch phase
  /// alone: then fewer collapses than keep_fraction asks for may be done).
  bool rounds = true;
  /// Vertices per patch: 2^patch_shift ids of the renumbered copy.
  std::uint32_t patch_shift = kSimplifyPatchShift;
  /// The patch passes: after pass i, the patch phase has done
  /// pass_shares[i] x the collapses asked for (each pass at most what it
  /// can); the odd passes cut the patches half a patch further on, so a
  /// pass works across the borders the pass before it had to leave.
  std::vector<double> pass_shares{0.93};
  /// The merge levels after the passes: level i cuts the ids into patches of
  /// 2^(patch_shift + 1 + i) (patches 2k and 2k+1 of the level below become
  /// one, so the border between them is inside) and runs the same staged
  /// greedy loop until level_shares[i] x the collapses asked for are done.
  /// A level that would be a single patch is left to the final pass.
  std::vector<double> level_shares{0.98, 0.98, 0.98, 0.98, 0.98, 0.98, 0.98};
  /// The levels take no collapse above the largest stage limit of the
  /// passes: they only bring the borders to the cost the patches' insides
  /// reached, and the final pass makes the mesh-wide choice beyond it.
  bool level_ceiling = true;
  /// After the passes, one sequential greedy pass over the whole mesh as one
  /// patch does the rest (the rounds then only run if it runs out of
  /// collapses).
  bool final_sequential = true;
  /// The merge levels and the final pass take their edges from a list of
  /// the live edges bucketed by patch (false: from ring walks over every
  /// live vertex, as the passes do; the same results, for tests).
  bool edge_lists = true;
  /// The write-back of the elements already dead when the final pass starts
  /// runs beside it (false: all of it afterwards; the same results, for
  /// tests).
  bool overlap_write_back = true;
};

/// Below this many allocated halfedges quadric_simplify() runs on one thread
/// (detail::one_thread_below; the tests keep their small meshes on the
/// parallel passes with detail::KeepParallel). On
/// the 2-vCPU test machine two oneTBB threads against one took 1.45x the time
/// on the 3.5 k-vertex bunny (20.9 k halfedges: 6.0 vs 4.2 ms), 0.96-1.04x on
/// its loop subdivision (84 k; two threads' times varying by 30 % from run to
/// run), 1.0x on pmp-sphere (96 k) and 0.67x on gel-armadillo (130 k).
inline constexpr std::size_t kSimplifyOneThreadBelow = std::size_t{96} << 10;

struct SimplifyStats {
  std::size_t patches = 0;            // patches with live vertices
  std::size_t patch_collapses = 0;    // collapses done in the patch phase (final pass included)
  std::size_t final_collapses = 0;    // of these, by the final sequential pass
  std::vector<std::size_t> level_collapses;  // of these, by each merge level run
  std::size_t round_collapses = 0;    // collapses done by the rounds
  std::size_t rounds = 0;             // rounds run
  /// Patch phase (final pass included): heap entries popped, of them stale,
  /// with a region reaching out of the patch, and failing the link or
  /// face-turning check.
  std::size_t heap_pops = 0, stale_pops = 0, outside_pops = 0, failed_checks = 0;
  /// Wall seconds of the steps: renumbered copy, quadrics and flags, patch
  /// passes, final sequential pass, rounds, write-back, merge levels.
  double t_copy = 0, t_prepare = 0, t_patches = 0, t_final = 0, t_rounds = 0, t_write_back = 0, t_levels = 0;
  /// Process CPU seconds of the same seven steps, and their sum.
  double cpu_of[7] = {0, 0, 0, 0, 0, 0, 0};
  double cpu_total = 0;
  /// Per vertex id of the input mesh: its patch (kNone for dead vertices);
  /// filled only when `want_patch_of` was set.
  bool want_patch_of = false;
  std::vector<std::uint32_t> patch_of;
};

/// quadric_simplify (same arguments, checks and contract) with the phases
/// chosen by `opt`; fills `stats` if given.
void quadric_simplify_with(Manifold& m, double keep_fraction, double singular_thresh,
                           double error_thresh, const SimplifyOptions& opt, SimplifyStats* stats);

}  // namespace hmesh::detail

// PodVector (the connectivity arrays' vector type) and the growth that moves
// a large array's pages into its new storage instead of copying them.
#include <gtest/gtest.h>

#include <sys/mman.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include <tbb/parallel_for.h>

#include "../parallel/src/huge_pages.h"
#include "hmesh/pod_vector.h"
#include "hmesh/threads.h"

using namespace hmesh;

namespace {

std::uint32_t pattern(std::size_t i) { return static_cast<std::uint32_t>(i * 2654435761u + 12345u); }

PodVector<std::uint32_t> patterned(std::size_t n) {
  PodVector<std::uint32_t> v;
  v.reserve(n);
  for (std::size_t i = 0; i < n; ++i) v.push_back(pattern(i));
  return v;
}

// The old values in order, then the fill; the first mismatch's index or n.
std::size_t first_wrong(const PodVector<std::uint32_t>& v, std::size_t old_n, std::uint32_t fill) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (v[i] != (i < old_n ? pattern(i) : fill)) return i;
  return v.size();
}

constexpr std::size_t kMapped = detail::kPageAllocMin / sizeof(std::uint32_t);

}  // namespace

TEST(PodVector, LargeArraysAreMappedAtTwoMegabyteBoundaries) {
  PodVector<std::uint32_t> big = patterned(kMapped + 5);
  PodVector<std::uint32_t> small = patterned(1000);
  if (!detail::pages_mapped_here()) GTEST_SKIP() << "PageAllocator uses operator new in this build";
  EXPECT_TRUE(detail::PageAllocator<std::uint32_t>::mapped(big.capacity()));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::uintptr_t{2} << 20), 0u);
  EXPECT_FALSE(detail::PageAllocator<std::uint32_t>::mapped(small.capacity()));
}

TEST(PodVector, ValuesGivenAreWrittenAndCopiesAreDeep) {
  PodVector<std::uint32_t> v(kMapped + 3, 7u);
  for (std::uint32_t x : v) ASSERT_EQ(x, 7u);
  PodVector<std::uint32_t> w = v;
  w[0] = 1;
  EXPECT_EQ(v[0], 7u);
  v.resize(10);
  v.resize(20, 9u);
  EXPECT_EQ(v[9], 7u);
  EXPECT_EQ(v[10], 9u);
  EXPECT_EQ(v[19], 9u);
}

// Old sizes on and off the 2 MiB grid (the moved part and the copied rest),
// grown by a little and by a lot, twice in a row, at 1 and 2 threads.
TEST(PodVector, GrowingMovesTheOldValuesAndFillsTheRest) {
  const std::size_t huge = (std::size_t{2} << 20) / sizeof(std::uint32_t);
  for (int threads : {1, 2})
    for (std::size_t old_n : {kMapped, kMapped + 1, kMapped + huge / 2 + 17, 3 * kMapped / 2}) {
      PodVector<std::uint32_t> v = patterned(old_n);
      const std::size_t n1 = old_n + 3 * old_n / 2, n2 = n1 + 1000;
      bool moved = false;
      const std::uint32_t fill = 0xabcdu;
      with_threads(threads, [&] { moved = detail::grow_by_moving_pages(v, n1, &fill); });
      EXPECT_EQ(moved, detail::pages_mapped_here());
      if (!moved) detail::grow_huge(v, n1, 0xabcdu);
      ASSERT_EQ(v.size(), n1);
      EXPECT_EQ(first_wrong(v, old_n, 0xabcdu), n1) << old_n << " threads " << threads;
      // Again, from storage that is itself the result of a move.
      for (std::size_t i = old_n; i < n1; ++i) v[i] = pattern(i);
      with_threads(threads, [&] { detail::grow_huge(v, n2, 5u); });
      ASSERT_EQ(v.size(), n2);
      EXPECT_EQ(first_wrong(v, n1, 5u), n2) << old_n;
    }
}

// Several arrays grown at once, as triangulate grows its four halfedge
// arrays: each thread maps new storage while others move pages out of
// theirs, so an old array's storage must stay mapped until it is freed (with
// a hole there, another thread's new array could be mapped into it and then
// unmapped with the old array).
TEST(PodVector, ArraysGrownSideBySideKeepTheirValues) {
  std::vector<PodVector<std::uint32_t>> v;
  std::vector<std::size_t> sizes;
  for (std::size_t k = 0; k < 3; ++k) {
    sizes.push_back(kMapped + 1000 * k + 3);
    v.push_back(patterned(sizes.back()));
  }
  for (int round = 0; round < 3; ++round) {
    with_threads(2, [&] {
      tbb::parallel_for(std::size_t{0}, v.size(), [&](std::size_t k) {
        const std::size_t n = sizes[k] + sizes[k] / 2 + 4096;
        detail::grow_unset(v[k], n);
        for (std::size_t i = sizes[k]; i < n; ++i) v[k][i] = pattern(i);
        sizes[k] = n;
      });
    });
    for (std::size_t k = 0; k < v.size(); ++k) {
      ASSERT_EQ(v[k].size(), sizes[k]);
      EXPECT_EQ(first_wrong(v[k], sizes[k], 0), sizes[k]) << "round " << round << " array " << k;
    }
  }
}

// The source of a move stays mapped (empty) until its owner unmaps it, so no
// other mapping can be placed there in the meantime.
TEST(PodVector, MovedFromStorageStaysMapped) {
  if (!detail::pages_mapped_here()) GTEST_SKIP() << "PageAllocator uses operator new in this build";
  const std::size_t bytes = std::size_t{8} << 20;
  void* src = detail::map_pages(bytes);
  void* dst = detail::map_pages(bytes);
  std::memset(src, 0x5a, bytes);
  detail::move_pages(dst, src, bytes);
  EXPECT_EQ(static_cast<unsigned char*>(dst)[bytes - 1], 0x5a);
  EXPECT_EQ(::msync(src, bytes, MS_ASYNC), 0) << "the moved-from range was unmapped";
  detail::unmap_pages(src, bytes);
  detail::unmap_pages(dst, bytes);
}

TEST(PodVector, GrowingUnsetKeepsTheOldValues) {
  for (std::size_t old_n : {std::size_t{1000}, kMapped + 77}) {
    PodVector<std::uint32_t> v = patterned(old_n);
    detail::grow_unset(v, 2 * old_n);
    ASSERT_EQ(v.size(), 2 * old_n);
    bool same = true;
    for (std::size_t i = 0; i < old_n; ++i) same &= v[i] == pattern(i);
    EXPECT_TRUE(same) << old_n;
  }
}

TEST(PodVector, SmallAndPlainVectorsGrowByCopying) {
  PodVector<std::uint32_t> v = patterned(5000);
  detail::grow_huge(v, 9000, 3u);
  EXPECT_EQ(first_wrong(v, 5000, 3u), 9000u);
  // From below the mapped size to above it.
  PodVector<std::uint32_t> u = patterned(kMapped / 2);
  detail::grow_huge(u, kMapped + 100, 4u);
  EXPECT_EQ(first_wrong(u, kMapped / 2, 4u), kMapped + 100);
  std::vector<std::uint8_t> b(100000, 1);
  detail::grow_huge(b, 300000, std::uint8_t{2});
  ASSERT_EQ(b.size(), 300000u);
  EXPECT_EQ(b[99999], 1);
  EXPECT_EQ(b[100000], 2);
}

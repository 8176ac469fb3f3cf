// fast_gicp keeps its working buffers across calls (issue 4): prepared frames go back to a pool
// of the refiner, the voxel hash table is a per-thread workspace. Checked here: a registration
// in steady state allocates almost nothing, and reused buffers never change a result (another
// frame size, a frame held while others are recycled, several threads on one refiner).
//
// This file replaces the global operator new/delete of the test executable to count the bytes
// the calling thread allocates between start() and stop(); everything else is passed to malloc.
#include <atomic>
#include <cstdlib>
#include <iostream>
#include <new>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "mapfuse/registration/fast_gicp.hpp"
#include "test_frames.hpp"

namespace {

thread_local bool t_counting = false;
thread_local std::size_t t_bytes = 0, t_calls = 0;

}  // namespace

namespace {

void* countedMalloc(std::size_t n) noexcept {
  if (t_counting) {
    t_bytes += n;
    ++t_calls;
  }
  return std::malloc(n ? n : 1);
}

}  // namespace

// Every non-aligned form, so that new and delete always pair as malloc and free (also under a
// sanitizer, whose own operators would otherwise see a mismatch); aligned forms stay the library's.
void* operator new(std::size_t n) {
  if (void* p = countedMalloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = countedMalloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return countedMalloc(n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return countedMalloc(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}

namespace mapfuse::registration {
namespace {

struct AllocationCount {
  std::size_t bytes = 0, calls = 0;
};

template <class F>
AllocationCount countAllocations(F&& f) {
  t_bytes = t_calls = 0;
  t_counting = true;
  f();
  t_counting = false;
  return {t_bytes, t_calls};
}

Eigen::Isometry3d motion(double s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(s * Eigen::Vector3d(0.01, -0.02, 0.015));
  T.translation() = s * Eigen::Vector3d(0.02, -0.01, 0.03);
  return T;
}

/// Every second pixel of `f` (320 x 240, intrinsics halved): another frame size.
Frame halfSize(const Frame& f) {
  Frame h = f;
  h.depth = DepthImage(f.depth.width() / 2, f.depth.height() / 2);
  for (int v = 0; v < h.depth.height(); ++v)
    for (int u = 0; u < h.depth.width(); ++u) h.depth.at(u, v) = f.depth.at(2 * u, 2 * v);
  h.intrinsics.fx = f.intrinsics.fx / 2;
  h.intrinsics.fy = f.intrinsics.fy / 2;
  h.intrinsics.cx = f.intrinsics.cx / 2;
  h.intrinsics.cy = f.intrinsics.cy / 2;
  h.intrinsics.width = h.depth.width();
  h.intrinsics.height = h.depth.height();
  h.color = ColorImage(h.depth.width(), h.depth.height(), 128);
  return h;
}

/// Bit-identical results (the refiner is deterministic; reuse must not change that).
void expectSameResult(const RegistrationResult& a, const RegistrationResult& b, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.converged, b.converged);
  EXPECT_EQ(a.matches, b.matches);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.inlier_rmse_m, b.inlier_rmse_m);
  EXPECT_EQ(a.fitness, b.fitness);
  EXPECT_TRUE(a.T_target_source.matrix() == b.T_target_source.matrix());
  EXPECT_TRUE(a.information == b.information);
}

RegistrationResult fresh(const FastGicpParams& p, const Frame& target, const Frame& source,
                         const Eigen::Isometry3d& guess) {
  return FastGicpRefiner(p).refine(target, source, guess);
}

class FastGicpWorkspace : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    frames_ = new std::vector<Frame>;
    for (double s : {0.0, 1.0, 2.0}) frames_->push_back(test::renderSyntheticDepth(motion(s)));
  }
  static void TearDownTestSuite() {
    delete frames_;
    frames_ = nullptr;
  }
  static const Frame& frame(int i) { return (*frames_)[static_cast<std::size_t>(i)]; }
  static std::vector<Frame>* frames_;
};
std::vector<Frame>* FastGicpWorkspace::frames_ = nullptr;

TEST_F(FastGicpWorkspace, SteadyStateRegistrationAllocatesAlmostNothing) {
  const FastGicpRefiner refiner{FastGicpParams{}};
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  RegistrationResult warm;
  const AllocationCount first =
      countAllocations([&] { warm = refiner.refine(frame(0), frame(1), guess); });
  ASSERT_TRUE(warm.ok()) << warm.message;
  refiner.refine(frame(0), frame(1), guess);
  RegistrationResult r;
  const AllocationCount steady =
      countAllocations([&] { r = refiner.refine(frame(0), frame(1), guess); });
  expectSameResult(warm, r, "third call");
  // Before the buffers were kept, every call allocated what the first one does: 5.4 MB in 26
  // allocations for the two 640 x 480 frames (grids, hash tables, sums, counts, normals).
  std::cout << "[          ] first call " << first.bytes << " B in " << first.calls
            << " allocations, steady state " << steady.bytes << " B in " << steady.calls << "\n";
  EXPECT_GT(first.bytes, 1000000u);
  EXPECT_LT(steady.bytes, 2048u);  // two shared_ptr control blocks
  EXPECT_LE(steady.calls, 4u);
}

TEST_F(FastGicpWorkspace, ReusedBuffersGiveTheResultsOfAFreshRefiner) {
  FastGicpParams p;
  const FastGicpRefiner refiner(p);
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  const Frame small0 = halfSize(frame(0)), small1 = halfSize(frame(1));
  // Large, small, large again, and a pair with another overlap: the buffers shrink and grow.
  const std::vector<std::pair<const Frame*, const Frame*>> pairs = {{&frame(0), &frame(1)},
                                                                    {&small0, &small1},
                                                                    {&frame(0), &frame(2)},
                                                                    {&small1, &small0},
                                                                    {&frame(0), &frame(1)}};
  for (const auto& [t, s] : pairs) {
    const RegistrationResult reused = refiner.refine(*t, *s, guess);
    ASSERT_TRUE(reused.ok()) << reused.message;
    expectSameResult(reused, fresh(p, *t, *s, guess), "pair in sequence");
  }
}

TEST_F(FastGicpWorkspace, HeldFrameSurvivesTheRecyclingOfOthers) {
  FastGicpParams p;
  p.cloud.voxel_m = 0.03;
  p.cloud.pixel_stride = 3;
  p.depth_noise = 0.0016;  // the SLAM pipeline's settings
  const FastGicpRefiner refiner(p);
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  const RefinerFrame keyframe = refiner.prepare(frame(0));
  const Frame small = halfSize(frame(2));
  for (int k = 0; k < 2 * 4 + 1; ++k) {  // more than the pool keeps, alternating sizes
    const RefinerFrame other = refiner.prepare(k % 2 ? small : frame(1));
    const RegistrationResult r = refiner.refine(keyframe, refiner.prepare(frame(1 + k % 2)), guess);
    expectSameResult(r, fresh(p, frame(0), frame(1 + k % 2), guess), "against the held keyframe");
  }
  // A frame outliving its refiner (and so the pool) stays usable; releasing it then frees it.
  RefinerFrame outliving;
  {
    const FastGicpRefiner temporary(p);
    outliving = temporary.prepare(frame(1));
  }
  expectSameResult(refiner.refine(keyframe, outliving, guess), fresh(p, frame(0), frame(1), guess),
                   "frame of a destroyed refiner");
}

TEST_F(FastGicpWorkspace, ThreadsSharingOneRefinerGetTheSerialResults) {
  FastGicpParams p;
  const FastGicpRefiner refiner(p);
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  const Frame small0 = halfSize(frame(0)), small1 = halfSize(frame(1));
  const RegistrationResult large_ref = fresh(p, frame(0), frame(1), guess);
  const RegistrationResult small_ref = fresh(p, small0, small1, guess);
  const RefinerFrame shared_target = refiner.prepare(frame(0));
  std::vector<std::vector<RegistrationResult>> got(3);
  std::vector<std::thread> pool;
  for (std::size_t k = 0; k < got.size(); ++k)
    pool.emplace_back([&, k] {
      for (int i = 0; i < 4; ++i) {
        if ((i + k) % 2)
          got[k].push_back(refiner.refine(small0, small1, guess));
        else
          got[k].push_back(refiner.refine(shared_target, refiner.prepare(frame(1)), guess));
      }
    });
  for (auto& th : pool) th.join();
  for (std::size_t k = 0; k < got.size(); ++k)
    for (std::size_t i = 0; i < got[k].size(); ++i)
      expectSameResult(got[k][i], (i + k) % 2 ? small_ref : large_ref, "threaded");
}

}  // namespace
}  // namespace mapfuse::registration

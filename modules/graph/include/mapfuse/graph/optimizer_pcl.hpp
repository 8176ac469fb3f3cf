#pragma once
// PCL's graph tooling behind the Optimizer interface, as alternatives to `ceres` (weaker; see
// docs/optimization.md for exactly what they do and where they stop).
//
// `pcl_lum`: pcl::registration::LUM (Lu & Milios 1997, Borrmann et al. 2008) estimates each edge
// from point correspondences between the two vertices' clouds, not from a given transform. We give
// every edge six synthetic point pairs: points ±a along the axes of node j, and the same points
// mapped into node i by the measured T_ij and scaled by (1+ε) about node j's origin. The scaling is
// orthogonal to every rigid motion, so LUM's linearised fit reproduces T_ij exactly, while its
// residual s² = 6 ε²a² sets the weight; a and ε are chosen so LUM's information matches the edge's
// mean translation and rotation information (isotropic: off-diagonal terms are lost). LUM solves a
// dense 6(n−1) system in float with vertex 0 as the reference, so it is limited to small graphs
// (max_nodes) and one fixed node; rotations are Euler angles (degenerate at pitch ±90°).
//
// `pcl_elch`: pcl::registration::ELCH (Sprickerhof et al. 2009) closes one loop at a time: it
// spreads a loop's correction transform over the vertices in proportion to their graph distance
// from the loop's start. We build a spanning tree of the graph (odometry edges first); each edge
// outside the tree is a loop, processed in order of its later node, with the correction that moves
// its end node to where the edge's measurement puts it. The edges' information is not used.
#include "mapfuse/graph/optimizer.hpp"

namespace mapfuse::graph {

struct PclLumParams {
  // auto, as ceres: LUM's small-angle step alone stalls far from the optimum of a drifted graph
  // (docs/optimization.md).
  InitMode init = InitMode::kAuto;
  int max_iterations = 20;
  double convergence_threshold = 1e-4;
  int max_nodes = 200;

  template <class V>
  void visit(V& v) {
    v.choice("init", init, initModeTable(), "Start poses (see the ceres optimizer).");
    v.param("max_iterations", max_iterations, "", "LUM iterations.");
    v.param("convergence_threshold", convergence_threshold, "",
            "LUM stops when the mean pose update norm (m and rad mixed, as PCL does) is below "
            "this.");
    v.param("max_nodes", max_nodes, "",
            "Largest graph accepted: LUM factorises a dense 6(n-1) matrix every iteration.");
  }
  std::string validate() const;
};

class PclLumOptimizer final : public Optimizer {
 public:
  using Params = PclLumParams;
  explicit PclLumOptimizer(Params p) : p_(p) {}

 protected:
  void doOptimize(PoseGraph& graph, OptimizeResult& result) const override;
  std::string name() const override { return "pcl_lum"; }

 private:
  Params p_;
};

struct PclElchParams {
  int passes = 1;
  double min_loop_correction_m = 0.0;

  template <class V>
  void visit(V& v) {
    v.param("passes", passes, "", "Times every loop closure is processed.");
    v.param("min_loop_correction_m", min_loop_correction_m, "m",
            "Loops whose correction moves the end node less than this are skipped.");
  }
  std::string validate() const;
};

class PclElchOptimizer final : public Optimizer {
 public:
  using Params = PclElchParams;
  explicit PclElchOptimizer(Params p) : p_(p) {}

 protected:
  void doOptimize(PoseGraph& graph, OptimizeResult& result) const override;
  std::string name() const override { return "pcl_elch"; }

 private:
  Params p_;
};

}  // namespace mapfuse::graph

#include "mapfuse/graph/chordal.hpp"

#include <chrono>

#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#if MAPFUSE_GRAPH_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/se_sync_objective.hpp"
#include "optimizer_index.hpp"

namespace mapfuse::graph {
namespace {

using detail::IndexedGraph;
using SparseMatrix = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

/// Position of each free node's 3-block in the unknown vector (-1 for anchors).
std::vector<int> freeBlocks(const IndexedGraph& ig, int* count) {
  std::vector<int> col(ig.ids.size(), -1);
  int n = 0;
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (!ig.anchor[k]) col[k] = 3 * n++;
  *count = n;
  return col;
}

void addBlock(Triplets& t, int r, int c, const Eigen::Matrix3d& B) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      if (B(a, b) != 0.0) t.emplace_back(r + a, c + b, B(a, b));
}

Eigen::Matrix3d projectToSO3(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

/// Solves H X = B (H symmetric positive definite, sparse); false when the factorisation fails.
/// CHOLMOD's supernodal Cholesky when available (about 3x faster than Eigen's simplicial LDLT on
/// sphere2500's 7500x7500 rotation system, whose factor fills in heavily).
bool solveSpd(const SparseMatrix& H, const Eigen::MatrixXd& B, Eigen::MatrixXd* X) {
#if MAPFUSE_GRAPH_HAVE_CHOLMOD
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> chol;
#else
  Eigen::SimplicialLDLT<SparseMatrix> chol;
#endif
  chol.compute(H);
  if (chol.info() != Eigen::Success) return false;
  *X = chol.solve(B);
  return chol.info() == Eigen::Success && X->allFinite();
}

/// Step 1. X_i = R_iᵀ: its column k is row k of R_i, the unknown of the k-th sub-problem, whose
/// residual per edge is R_ijᵀ ρ_i − ρ_j.
bool chordalRotations(const IndexedGraph& ig, std::vector<Eigen::Isometry3d>& T) {
  int n = 0;
  const std::vector<int> col = freeBlocks(ig, &n);
  if (n == 0) return true;
  Triplets trip;
  trip.reserve(ig.edges.size() * 24);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * n, 3);
  std::vector<double> diag(static_cast<std::size_t>(n), 0.0);
  for (const auto& e : ig.edges) {
    const double kappa = seSyncWeights(*e.edge).kappa;
    if (kappa <= 0) continue;
    const Eigen::Matrix3d Rij = e.edge->T_from_to.linear();
    const int ci = col[e.i], cj = col[e.j];
    if (ci >= 0) diag[ci / 3] += kappa;
    if (cj >= 0) diag[cj / 3] += kappa;
    if (ci >= 0 && cj >= 0) {
      addBlock(trip, ci, cj, -kappa * Rij);
      addBlock(trip, cj, ci, -kappa * Rij.transpose());
    } else if (ci >= 0) {
      B.middleRows<3>(ci) += kappa * Rij * T[e.j].linear().transpose();
    } else if (cj >= 0) {
      B.middleRows<3>(cj) += kappa * Rij.transpose() * T[e.i].linear().transpose();
    }
  }
  for (int k = 0; k < n; ++k) addBlock(trip, 3 * k, 3 * k, diag[k] * Eigen::Matrix3d::Identity());
  SparseMatrix H(3 * n, 3 * n);
  H.setFromTriplets(trip.begin(), trip.end());
  Eigen::MatrixXd X;
  if (!solveSpd(H, B, &X)) return false;
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (col[k] >= 0) T[k].linear() = projectToSO3(X.middleRows<3>(col[k]).transpose());
  return true;
}

/// Step 2: residual M (t_j − t_i − R_i t_ij) with M = R_ijᵀR_iᵀ, weight W = Mᵀ Ω_t M.
bool chordalTranslations(const IndexedGraph& ig, std::vector<Eigen::Isometry3d>& T) {
  int n = 0;
  const std::vector<int> col = freeBlocks(ig, &n);
  if (n == 0) return true;
  Triplets trip;
  trip.reserve(ig.edges.size() * 36);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * n);
  std::vector<Eigen::Matrix3d> diag(static_cast<std::size_t>(n), Eigen::Matrix3d::Zero());
  for (const auto& e : ig.edges) {
    const Eigen::Matrix3d M = e.edge->T_from_to.linear().transpose() * T[e.i].linear().transpose();
    Eigen::Matrix3d W = M.transpose() * e.edge->information.topLeftCorner<3, 3>() * M;
    W = 0.5 * (W + W.transpose());
    const Eigen::Vector3d d = T[e.i].linear() * e.edge->T_from_to.translation();  // t_j − t_i ≈ d
    const int ci = col[e.i], cj = col[e.j];
    if (ci >= 0) {
      diag[ci / 3] += W;
      b.segment<3>(ci) -= W * d;
    }
    if (cj >= 0) {
      diag[cj / 3] += W;
      b.segment<3>(cj) += W * d;
    }
    if (ci >= 0 && cj >= 0) {
      addBlock(trip, ci, cj, -W);
      addBlock(trip, cj, ci, -W);
    } else if (ci >= 0) {
      b.segment<3>(ci) += W * T[e.j].translation();
    } else if (cj >= 0) {
      b.segment<3>(cj) += W * T[e.i].translation();
    }
  }
  for (int k = 0; k < n; ++k) addBlock(trip, 3 * k, 3 * k, diag[k]);
  SparseMatrix H(3 * n, 3 * n);
  H.setFromTriplets(trip.begin(), trip.end());
  Eigen::MatrixXd x;
  if (!solveSpd(H, b, &x)) return false;
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (col[k] >= 0) T[k].translation() = x.col(0).segment<3>(col[k]);
  return true;
}

}  // namespace

ChordalResult initialiseChordal(PoseGraph& graph) {
  ChordalResult res;
  const IndexedGraph ig = detail::indexGraph(graph);
  std::vector<Eigen::Isometry3d> T = detail::posesOf(graph, ig);
  auto t0 = std::chrono::steady_clock::now();
  if (!chordalRotations(ig, T)) {
    res.message =
        "chordal rotation system could not be factorised (graph without usable "
        "rotation information?)";
    return res;
  }
  res.rotation_ms = msSince(t0);
  t0 = std::chrono::steady_clock::now();
  if (!chordalTranslations(ig, T)) {
    res.message =
        "translation system could not be factorised (edges without usable "
        "translation information?)";
    return res;
  }
  res.translation_ms = msSince(t0);
  detail::setPoses(graph, ig, T);
  res.ok = true;
  return res;
}

ChordalResult initialiseTranslations(PoseGraph& graph) {
  ChordalResult res;
  const IndexedGraph ig = detail::indexGraph(graph);
  std::vector<Eigen::Isometry3d> T = detail::posesOf(graph, ig);
  const auto t0 = std::chrono::steady_clock::now();
  if (!chordalTranslations(ig, T)) {
    res.message = "translation system could not be factorised";
    return res;
  }
  res.translation_ms = msSince(t0);
  detail::setPoses(graph, ig, T);
  res.ok = true;
  return res;
}

}  // namespace mapfuse::graph

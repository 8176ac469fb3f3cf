// Links mapfuse::core from an install prefix and uses the paper's eq. (5).
#include <cstdio>

#include "mapfuse/core/se3.hpp"

int main() {
  const Eigen::Isometry3d T = mapfuse::poseFromPaperCoordinates({1, 2, 3, 0.1, 0.2, 0.3});
  const Eigen::Isometry3d back = mapfuse::transformNodeToGraph1(T, T, T);
  if (!back.isApprox(T, 1e-12)) return 1;
  std::printf("consumer: linked mapfuse::core, eq. 5 OK\n");
  return 0;
}

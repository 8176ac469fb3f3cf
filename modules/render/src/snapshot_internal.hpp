#pragma once
// What snapshot.cpp shares with scene.cpp: the framing, camera and PNG writing of a snapshot,
// around geometry the caller adds.
#include <functional>
#include <string>
#include <vector>

#include <vtkActor.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::render::detail {

vtkSmartPointer<vtkActor> makePointsActor(const PointCloudRGB& points, float point_size_px);

/// Validates the options, opens the display, frames the view on `framing` (all the geometry)
/// and the trajectories, lets `addGeometry` add its actors, renders and writes the PNG.
void renderScene(const PointCloudRGB& framing, const std::function<void(vtkRenderer*)>& addGeometry,
                 const std::vector<TrajectoryOverlay>& trajs, const SnapshotOptions& options,
                 const std::string& png_path);

}  // namespace mapfuse::render::detail

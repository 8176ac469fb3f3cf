#pragma once
// VTK actors for Surfaces (internal to sim).
#include <vtkActor.h>
#include <vtkSmartPointer.h>

#include "mapfuse/sim/geometry.hpp"

namespace mapfuse::sim::detail {

/// A textured, lit actor for a surface (texture generated from its material). Texture
/// coordinates repeat; mipmaps keep distant textures from aliasing.
vtkSmartPointer<vtkActor> makeActor(const Surface& surface);

/// Throws UnavailableError when this process cannot render off-screen.
void requireDisplay(const char* what);

}  // namespace mapfuse::sim::detail

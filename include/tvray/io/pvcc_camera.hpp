#pragma once
// ParaView camera files (.pvcc, "Save Camera" in ParaView's view toolbar):
// an XML file whose RenderView proxy holds CameraPosition, CameraFocalPoint,
// CameraViewUp, CameraViewAngle, CameraParallelScale and
// CameraParallelProjection, in the data's world coordinates.
#include <array>
#include <string>

#include "tvray/render/camera.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// Whether this build reads .pvcc files (it needs pugixml).
bool pvcc_supported();

// The camera of a .pvcc file, moved into tvray's world: the volume placed as
// ParaView places an image without an origin (voxel 0's centre at the origin,
// `spacing` apart), then centred and scaled so its longest side spans [-1, 1].
// Throws tvray::Error naming the file and the missing or malformed property.
Camera read_pvcc_camera(const std::string& path, const Dims& dims, const std::array<double, 3>& spacing);

}  // namespace tvray

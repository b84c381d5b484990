#include "tvray/io/pvcc_camera.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "tvray/base/error.hpp"

#if TVRAY_WITH_PUGIXML
#include <pugixml.hpp>
#endif

namespace tvray {

bool pvcc_supported() { return TVRAY_WITH_PUGIXML != 0; }

#if TVRAY_WITH_PUGIXML
namespace {

// The property's elements, in index order; empty when the file has none.
std::vector<double> property(const pugi::xml_node& view, const char* name, size_t count, const std::string& path) {
  const pugi::xml_node p = view.find_child_by_attribute("Property", "name", name);
  if (!p) return {};
  std::vector<double> values(count, NAN);
  for (const pugi::xml_node& e : p.children("Element")) {
    const int index = e.attribute("index").as_int(-1);
    if (index < 0 || size_t(index) >= count) continue;
    const char* text = e.attribute("value").value();
    char* end = nullptr;
    const double v = std::strtod(text, &end);
    if (end == text || *end != '\0' || !std::isfinite(v))
      throw Error(path + ": " + name + " element " + std::to_string(index) + " is not a number: '" + text + "'");
    values[size_t(index)] = v;
  }
  for (size_t i = 0; i < count; ++i)
    if (std::isnan(values[i])) throw Error(path + ": " + name + " lacks element " + std::to_string(i));
  return values;
}

}  // namespace

Camera read_pvcc_camera(const std::string& path, const Dims& dims, const std::array<double, 3>& spacing) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_file(path.c_str());
  if (!parsed) throw Error(path + ": not a ParaView camera file (" + parsed.description() + ")");
  const pugi::xml_node root = doc.child("PVCameraConfiguration");
  if (!root) throw Error(path + ": not a ParaView camera file (no PVCameraConfiguration element)");
  pugi::xml_node view = root.find_child_by_attribute("Proxy", "group", "views");
  if (!view) view = root.child("Proxy");
  if (!view) throw Error(path + ": no view proxy in the camera file");

  const std::vector<double> position = property(view, "CameraPosition", 3, path);
  const std::vector<double> focal = property(view, "CameraFocalPoint", 3, path);
  const std::vector<double> up = property(view, "CameraViewUp", 3, path);
  if (position.empty() || focal.empty() || up.empty())
    throw Error(path + ": the camera file needs CameraPosition, CameraFocalPoint and CameraViewUp");
  const std::vector<double> angle = property(view, "CameraViewAngle", 1, path);
  const std::vector<double> scale = property(view, "CameraParallelScale", 1, path);
  const std::vector<double> parallel = property(view, "CameraParallelProjection", 1, path);

  // ParaView's world -> tvray's: minus the centre of the voxel centres,
  // over half the box's longest physical side.
  const double n[3] = {double(dims.x), double(dims.y), double(dims.z)};
  double half = 0;
  for (int a = 0; a < 3; ++a) half = std::max(half, n[a] * spacing[size_t(a)] / 2);
  Camera cam;
  for (int a = 0; a < 3; ++a) {
    const double centre = (n[a] - 1) * spacing[size_t(a)] / 2;
    cam.eye[size_t(a)] = (position[size_t(a)] - centre) / half;
    cam.target[size_t(a)] = (focal[size_t(a)] - centre) / half;
    cam.up[size_t(a)] = up[size_t(a)];
  }
  if (!angle.empty()) {
    if (!(angle[0] > 0 && angle[0] < 180))
      throw Error(path + ": CameraViewAngle must lie in (0, 180) degrees, got " + std::to_string(angle[0]));
    cam.fov_deg = angle[0];
  }
  cam.orthographic = !parallel.empty() && parallel[0] != 0;
  if (cam.orthographic && !scale.empty()) cam.parallel_scale = scale[0] / half;
  camera_frame(cam, 16, 16);  // eye == target or up along the view: one line naming the problem
  return cam;
}
#else
Camera read_pvcc_camera(const std::string& path, const Dims&, const std::array<double, 3>&) {
  throw Error(path + ": this build reads no ParaView camera files (built without pugixml)");
}
#endif

}  // namespace tvray

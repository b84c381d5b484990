#pragma once
// Cameras: perspective or orthographic, in orbit form or look-at form.
// The volume's box is centred at the origin with its longest side spanning
// [-1, 1] (thesis 3.2.1); cameras are given in that world space.
#include <array>
#include <string>

namespace tvray {

using Vec3d = std::array<double, 3>;

struct Camera {
  Vec3d eye{3.5, 0, 0};
  Vec3d target{0, 0, 0};
  Vec3d up{0, 0, 1};
  double fov_deg = 30.0;         // vertical field of view (perspective)
  bool orthographic = false;
  double parallel_scale = 0.0;   // half the view height (orthographic); 0: distance*tan(fov/2)

  // Azimuth around +z from +x, elevation above the xy-plane, both in degrees.
  static Camera orbit(double azimuth_deg, double elevation_deg, double distance,
                      double fov_deg = 30.0, bool orthographic = false);
  // JSON object: {"eye","target","up","fov","projection","parallel_scale"} or
  // {"azimuth","elevation","distance","fov","projection"}; unknown keys are errors.
  static Camera from_json_text(const std::string& text, const std::string& context);
  static Camera from_json_file(const std::string& path);
  // The same camera turned about the target around its up axis (orbit path).
  Camera orbited(double degrees) const;
};

// What a kernel needs to generate the ray through a pixel centre: the ray for
// pixel (px, py), row 0 at the top, is
//   perspective:  origin = eye,                       dir = forward + (2(px+0.5)/W - 1) right + (1 - 2(py+0.5)/H) up
//   orthographic: origin = eye + (..)right + (..)up,  dir = forward
// with right/up already scaled by the view's half extents.
struct CameraFrame {
  Vec3d eye, forward, right, up;
  bool orthographic = false;
};
// Throws tvray::Error if eye == target or up is parallel to the view direction.
CameraFrame camera_frame(const Camera& cam, int width, int height);

}  // namespace tvray

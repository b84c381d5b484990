// Cameras: orbit and look-at forms, JSON files, and the frame a kernel uses.
//
// Handedness: right = forward x up in the right-handed world, so a viewer
// sees world `up` pointing up in the image and `right` to the right; with the
// default camera (eye on +x looking at the origin, up +z) world +y is on the
// right. Row 0 of the image is the top (see tvray_camera_ray).
#include "tvray/render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tvray/base/error.hpp"

namespace tvray {
namespace {

using json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegree = kPi / 180.0;
// |forward x up| (both unit) below this counts as parallel: the frame's right
// vector would be noise.
constexpr double kParallelTolerance = 1e-9;

Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d add(const Vec3d& a, const Vec3d& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3d scale(const Vec3d& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
// The length, also where the squares overflow (components past 1e154) or
// underflow (below 1e-154); the usual case is computed as it always was.
double norm(const Vec3d& a) {
  const double n = std::sqrt(dot(a, a));
  if (std::isfinite(n) && n > 1e-150) return n;
  const double m = std::max({std::fabs(a[0]), std::fabs(a[1]), std::fabs(a[2])});
  if (!(m > 0) || !std::isfinite(m)) return m;
  const Vec3d u{a[0] / m, a[1] / m, a[2] / m};
  return m * std::sqrt(dot(u, u));
}

bool finite(const Vec3d& a) { return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]); }

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}
std::string fmt(const Vec3d& v) { return "[" + fmt(v[0]) + ", " + fmt(v[1]) + ", " + fmt(v[2]) + "]"; }

// What makes a camera unusable, and the JSON key to blame; empty if fine.
struct Problem {
  std::string key, what;
};

Problem check(const Camera& cam) {
  if (!finite(cam.eye)) return {"eye", "eye " + fmt(cam.eye) + " is not finite"};
  if (!finite(cam.target)) return {"target", "target " + fmt(cam.target) + " is not finite"};
  if (!finite(cam.up)) return {"up", "up " + fmt(cam.up) + " is not finite"};
  const Vec3d view = sub(cam.target, cam.eye);
  const double dist = norm(view);
  if (!std::isfinite(dist))
    return {"eye", "eye " + fmt(cam.eye) + " is too far from target " + fmt(cam.target) + " for double precision"};
  if (!(dist > 0)) return {"eye", "eye equals target " + fmt(cam.target)};
  const double up_len = norm(cam.up);
  if (!std::isfinite(up_len)) return {"up", "up " + fmt(cam.up) + " is too long for double precision"};
  if (!(up_len > 0)) return {"up", "up is the zero vector"};
  // Lengths near the smallest doubles have no finite reciprocal.
  if (!finite(scale(view, 1 / dist)))
    return {"eye", "eye " + fmt(cam.eye) + " is too close to target " + fmt(cam.target) + " for double precision"};
  if (!finite(scale(cam.up, 1 / up_len))) return {"up", "up " + fmt(cam.up) + " is too short for double precision"};
  if (norm(cross(scale(view, 1 / dist), scale(cam.up, 1 / up_len))) < kParallelTolerance)
    return {"up", "up " + fmt(cam.up) + " is parallel to the view direction " + fmt(view)};
  if (!(cam.parallel_scale >= 0) || !std::isfinite(cam.parallel_scale))
    return {"parallel_scale", "parallel_scale " + fmt(cam.parallel_scale) + " must be >= 0 (0: automatic)"};
  // fov also sets the orthographic view height when parallel_scale is 0.
  if ((!cam.orthographic || cam.parallel_scale == 0) && !(cam.fov_deg > 0 && cam.fov_deg < 180))
    return {"fov", "fov " + fmt(cam.fov_deg) + " must lie in (0, 180) degrees"};
  return {};
}

class Reader {
 public:
  Reader(const json& doc, const std::string& context) : doc_(doc), context_(context) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error("camera '" + context_ + "': key \"" + key + "\": " + what);
  }

  bool has(const char* key) const { return doc_.contains(key); }

  double number(const char* key, double fallback) const {
    if (!has(key)) return fallback;
    const json& j = doc_.at(key);
    if (!j.is_number()) fail(key, "expected a number, got " + shown(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(key, "is not finite");
    return v;
  }

  Vec3d vec3(const char* key, const Vec3d& fallback) const {
    if (!has(key)) return fallback;
    const json& j = doc_.at(key);
    if (!j.is_array() || j.size() != 3)
      fail(key, "expected an array of 3 numbers [x, y, z], got " + shown(j));
    Vec3d v;
    for (size_t i = 0; i < 3; ++i) {
      if (!j[i].is_number()) fail(key, "element " + std::to_string(i) + " is not a number: " + shown(j[i]));
      v[i] = j[i].get<double>();
      if (!std::isfinite(v[i])) fail(key, "element " + std::to_string(i) + " is not finite");
    }
    return v;
  }

  bool orthographic() const {
    if (!has("projection")) return false;
    const json& j = doc_.at("projection");
    if (j.is_string()) {
      if (j.get<std::string>() == "perspective") return false;
      if (j.get<std::string>() == "orthographic") return true;
    }
    fail("projection", "expected \"perspective\" or \"orthographic\", got " + shown(j));
  }

 private:
  static std::string shown(const json& j) {
    std::string s = j.dump();
    return s.size() > 40 ? s.substr(0, 37) + "..." : s;
  }
  const json& doc_;
  const std::string& context_;
};

}  // namespace

Camera Camera::orbit(double azimuth_deg, double elevation_deg, double distance, double fov_deg,
                     bool orthographic) {
  const double az = azimuth_deg * kDegree, el = elevation_deg * kDegree;
  Camera cam;
  cam.eye = {distance * std::cos(el) * std::cos(az), distance * std::cos(el) * std::sin(az),
             distance * std::sin(el)};
  cam.target = {0, 0, 0};
  // Looking straight down or up, +z is parallel to the view: use +y turned by
  // the azimuth instead (azimuth 0, elevation 90 is the usual top view, +x
  // right and +y up). Near the pole the image turns by 90 degrees between
  // elevation 89.99 and 90, which is the price of a fixed rule.
  if (std::abs(std::cos(el)) < 1e-6)
    cam.up = {-std::sin(az), std::cos(az), 0};
  else
    cam.up = {0, 0, 1};
  cam.fov_deg = fov_deg;
  cam.orthographic = orthographic;
  return cam;
}

Camera Camera::from_json_text(const std::string& text, const std::string& context) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error("camera '" + context + "': malformed JSON: " + e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    throw Error("camera '" + context + "': invalid JSON: " + e.what());
  }
  if (!doc.is_object()) throw Error("camera '" + context + "': expected a JSON object");
  const Reader r(doc, context);

  static const std::set<std::string> look_at = {"eye", "target", "up"};
  static const std::set<std::string> orbit_keys = {"azimuth", "elevation", "distance"};
  static const std::set<std::string> common = {"fov", "projection", "parallel_scale"};
  std::string first_look_at, first_orbit;
  for (const auto& item : doc.items()) {
    const std::string& key = item.key();
    if (look_at.count(key)) {
      if (first_look_at.empty()) first_look_at = key;
    } else if (orbit_keys.count(key)) {
      if (first_orbit.empty()) first_orbit = key;
    } else if (!common.count(key)) {
      r.fail(key, "unknown key (known: eye, target, up, azimuth, elevation, distance, fov, projection, "
                  "parallel_scale)");
    }
  }
  if (!first_look_at.empty() && !first_orbit.empty())
    r.fail(first_orbit, "mixes the orbit form (azimuth, elevation, distance) with the look-at form (key \"" +
                            first_look_at + "\"); use one");

  const double fov = r.number("fov", 30.0);
  if (!(fov > 0 && fov < 180)) r.fail("fov", fmt(fov) + " must lie in (0, 180) degrees");
  const bool ortho = r.orthographic();
  const double parallel_scale = r.number("parallel_scale", 0.0);
  if (!(parallel_scale >= 0)) r.fail("parallel_scale", fmt(parallel_scale) + " must be >= 0 (0: automatic)");

  Camera cam;
  if (!first_look_at.empty()) {
    if (!r.has("eye")) r.fail("eye", "the look-at form needs \"eye\" (target and up default to the origin and +z)");
    cam.eye = r.vec3("eye", cam.eye);
    cam.target = r.vec3("target", {0, 0, 0});
    cam.up = r.vec3("up", {0, 0, 1});
    cam.fov_deg = fov;
    cam.orthographic = ortho;
  } else {
    // Orbit form (or neither: the default camera, azimuth 0 at distance 3.5).
    const double elevation = r.number("elevation", 0.0);
    if (!(elevation >= -90 && elevation <= 90))
      r.fail("elevation", fmt(elevation) + " must lie in [-90, 90] degrees (turn the azimuth by 180 instead)");
    const double distance = r.number("distance", 3.5);
    if (!(distance > 0)) r.fail("distance", fmt(distance) + " must be > 0");
    cam = orbit(r.number("azimuth", 0.0), elevation, distance, fov, ortho);
  }
  cam.parallel_scale = parallel_scale;
  const Problem p = check(cam);
  if (!p.key.empty()) r.fail(p.key, p.what);
  return cam;
}

Camera Camera::from_json_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error("camera '" + path + "': file not found");
  if (std::filesystem::is_directory(path, ec)) throw Error("camera '" + path + "': is a directory, not a JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("camera '" + path + "': cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  return from_json_text(text.str(), path);
}

Camera Camera::orbited(double degrees) const {
  const double up_len = norm(up);
  if (!(up_len > 0)) throw Error("camera: cannot orbit about a zero up vector");
  // Rodrigues' rotation of eye - target about the unit up axis.
  const Vec3d k = scale(up, 1 / up_len);
  const Vec3d v = sub(eye, target);
  const double c = std::cos(degrees * kDegree), s = std::sin(degrees * kDegree);
  const Vec3d rotated = add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
  Camera out = *this;
  out.eye = add(target, rotated);
  return out;
}

CameraFrame camera_frame(const Camera& cam, int width, int height) {
  if (width <= 0 || height <= 0)
    throw Error("camera: image size " + std::to_string(width) + "x" + std::to_string(height) + " must be positive");
  const Problem p = check(cam);
  if (!p.key.empty()) throw Error("camera: " + p.what);

  const Vec3d view = sub(cam.target, cam.eye);
  const double dist = norm(view);
  const Vec3d forward = scale(view, 1 / dist);
  Vec3d c = cross(forward, cam.up);
  if (!finite(c)) c = cross(forward, scale(cam.up, 1 / norm(cam.up)));  // up past 1e308 overflows the product
  const Vec3d right = scale(c, 1 / norm(c));
  const Vec3d up = cross(right, forward);  // unit: right and forward are orthonormal

  // Perspective: dir = forward + sx right + sy up with |forward| = 1, so the
  // top edge (sy = 1) is at tan(fov/2). Orthographic: half the view height.
  const double tan_half = std::tan(0.5 * cam.fov_deg * kDegree);
  double half_h = tan_half;
  if (cam.orthographic) half_h = cam.parallel_scale > 0 ? cam.parallel_scale : dist * tan_half;
  double half_w = half_h * double(width) / double(height);
  if (!std::isfinite(half_w)) half_w = half_h * (double(width) / double(height));  // the product overflowed first

  CameraFrame f;
  f.eye = cam.eye;
  f.forward = forward;
  f.right = scale(right, half_w);
  f.up = scale(up, half_h);
  f.orthographic = cam.orthographic;
  // A huge parallel_scale, or an automatic one at a huge distance, times the aspect ratio.
  if (!finite(f.right) || !finite(f.up))
    throw Error("camera: the " + std::string(cam.orthographic ? "orthographic" : "perspective") + " view of " +
                std::to_string(width) + "x" + std::to_string(height) + " pixels is too wide for double precision " +
                "(half width " + fmt(half_w) + ", half height " + fmt(half_h) + ")");
  return f;
}

}  // namespace tvray

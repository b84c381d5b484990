// Cameras: orbit and look-at forms, JSON errors, orbiting, and the frame
// checked through the kernel's own ray generation (tvray_camera_ray).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "host/base/kernel_math.hpp"
#include "tvray/base/error.hpp"
#include "tvray/render/camera.hpp"

using tvray::Camera;
using tvray::CameraFrame;
using tvray::Vec3d;
namespace rm = tvray::f64;

namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d add_scaled(const Vec3d& a, double s, const Vec3d& b) { return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]}; }
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3d& a) { return std::sqrt(dot(a, a)); }
Vec3d normalized(const Vec3d& a) {
  const double n = norm(a);
  return {a[0] / n, a[1] / n, a[2] / n};
}
double dist(const Vec3d& a, const Vec3d& b) { return norm(sub(a, b)); }

rm::tvray_vec3 to_rm(const Vec3d& v) { return rm::tvray_make_vec3(v[0], v[1], v[2]); }
Vec3d from_rm(const rm::tvray_vec3& v) { return {v.x, v.y, v.z}; }

struct Ray {
  Vec3d origin, dir;
};

// The ray the kernel generates for pixel (px, py).
Ray kernel_ray(const CameraFrame& f, int px, int py, int w, int h) {
  rm::tvray_vec3 o, d;
  rm::tvray_camera_ray(to_rm(f.eye), 0, to_rm(f.forward), to_rm(f.right), to_rm(f.up), f.orthographic ? 1 : 0, px, py,
                       w, h, &o, &d);
  return {from_rm(o), from_rm(d)};
}

// Continuous pixel coordinates of world point p (pixel centres at integers),
// inverting tvray_camera_ray: sx = 2(px + 0.5)/W - 1, sy = 1 - 2(py + 0.5)/H.
struct Pixel {
  double x, y;
};
Pixel project(const CameraFrame& f, int w, int h, const Vec3d& p) {
  const Vec3d d = sub(p, f.eye);
  double sx = dot(d, f.right) / dot(f.right, f.right);
  double sy = dot(d, f.up) / dot(f.up, f.up);
  if (!f.orthographic) {
    // p = eye + t (forward + sx right + sy up), forward orthogonal to both.
    const double t = dot(d, f.forward) / dot(f.forward, f.forward);
    sx /= t;
    sy /= t;
  }
  return {(sx + 1) * w / 2 - 0.5, (1 - sy) * h / 2 - 0.5};
}

void require_near(const Vec3d& a, const Vec3d& b, double tol) {
  INFO("(" << a[0] << ", " << a[1] << ", " << a[2] << ") vs (" << b[0] << ", " << b[1] << ", " << b[2] << ")");
  REQUIRE(dist(a, b) <= tol);
}

void require_same_frame(const CameraFrame& a, const CameraFrame& b, double tol) {
  require_near(a.eye, b.eye, tol);
  require_near(a.forward, b.forward, tol);
  require_near(a.right, b.right, tol);
  require_near(a.up, b.up, tol);
  REQUIRE(a.orthographic == b.orthographic);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const tvray::Error& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find('\n') == std::string::npos);
    return msg;
  }
  FAIL("expected tvray::Error");
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string vec(const Vec3d& v) { return "[" + num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]) + "]"; }

std::vector<Camera> sample_cameras() {
  std::vector<Camera> cams;
  cams.push_back(Camera{});
  cams.push_back(Camera::orbit(30, 20, 3.5));
  cams.push_back(Camera::orbit(-130, -45, 2.2, 60.0));
  cams.push_back(Camera::orbit(75, 10, 4.0, 25.0, true));
  Camera tilted;
  tilted.eye = {1.5, -2.0, 0.7};
  tilted.target = {0.1, 0.2, -0.3};
  tilted.up = {0.3, 0.1, 1.0};  // not orthogonal to the view: the frame fixes that
  tilted.fov_deg = 40;
  cams.push_back(tilted);
  tilted.orthographic = true;
  tilted.parallel_scale = 0.8;
  cams.push_back(tilted);
  return cams;
}

}  // namespace

TEST_CASE("orbit places the eye on the sphere around the origin") {
  const Camera a = Camera::orbit(0, 0, 3);
  require_near(a.eye, {3, 0, 0}, 1e-15);
  require_near(a.target, {0, 0, 0}, 0);
  require_near(a.up, {0, 0, 1}, 0);
  require_near(Camera::orbit(90, 0, 2).eye, {0, 2, 0}, 1e-15);
  require_near(Camera::orbit(180, 0, 2).eye, {-2, 0, 0}, 1e-15);
  const double c = std::cos(20 * kPi / 180), s = std::sin(20 * kPi / 180);
  const Camera b = Camera::orbit(30, 20, 3.5, 45.0, true);
  require_near(b.eye, {3.5 * c * std::cos(kPi / 6), 3.5 * c * std::sin(kPi / 6), 3.5 * s}, 1e-14);
  CHECK(b.fov_deg == 45.0);
  CHECK(b.orthographic);
}

TEST_CASE("orbit straight down or up keeps a valid frame") {
  // Up is +y turned by the azimuth: azimuth 0 from above is the usual top
  // view with +x to the right and +y up in the image.
  const CameraFrame top = tvray::camera_frame(Camera::orbit(0, 90, 3), 64, 64);
  require_near(normalized(top.forward), {0, 0, -1}, 1e-12);
  require_near(normalized(top.right), {1, 0, 0}, 1e-12);
  require_near(normalized(top.up), {0, 1, 0}, 1e-12);
  for (double az : {0.0, 37.0, 90.0, -120.0}) {
    for (double el : {90.0, -90.0}) {
      INFO("azimuth " << az << " elevation " << el);
      const Camera cam = Camera::orbit(az, el, 2.5);
      require_near(cam.up, {-std::sin(az * kPi / 180), std::cos(az * kPi / 180), 0}, 1e-15);
      const CameraFrame f = tvray::camera_frame(cam, 32, 32);
      REQUIRE(std::abs(dot(f.forward, f.up)) < 1e-12);
      REQUIRE(norm(f.right) == Approx(std::tan(15 * kPi / 180)).epsilon(1e-12));
    }
  }
}

TEST_CASE("JSON orbit form equals the equivalent look-at form") {
  struct Spec {
    double az, el, d;
    const char* extra;
  };
  for (const Spec& s : {Spec{30, 20, 3.5, ""}, Spec{-75, 40, 2.0, ", \"fov\": 50"},
                        Spec{200, -10, 5.0, ", \"projection\": \"orthographic\""},
                        Spec{10, 5, 3.0, ", \"projection\": \"orthographic\", \"parallel_scale\": 0.7"},
                        Spec{0, 0, 3.5, ", \"projection\": \"perspective\""}}) {
    INFO("azimuth " << s.az << " elevation " << s.el << s.extra);
    const std::string orbit_text = "{\"azimuth\": " + num(s.az) + ", \"elevation\": " + num(s.el) +
                                   ", \"distance\": " + num(s.d) + s.extra + "}";
    const double az = s.az * kPi / 180, el = s.el * kPi / 180;
    const Vec3d eye = {s.d * std::cos(el) * std::cos(az), s.d * std::cos(el) * std::sin(az), s.d * std::sin(el)};
    const std::string look_text = "{\"eye\": " + vec(eye) + ", \"target\": [0, 0, 0], \"up\": [0, 0, 1]" + s.extra + "}";
    const Camera a = Camera::from_json_text(orbit_text, "orbit.json");
    const Camera b = Camera::from_json_text(look_text, "look.json");
    for (auto [w, h] : {std::pair{64, 48}, std::pair{33, 77}})
      require_same_frame(tvray::camera_frame(a, w, h), tvray::camera_frame(b, w, h), 1e-12);
  }
  // target and up default to the origin and +z; fov to 30.
  const Camera d = Camera::from_json_text("{\"eye\": [1, 2, 3]}", "d");
  require_near(d.target, {0, 0, 0}, 0);
  require_near(d.up, {0, 0, 1}, 0);
  CHECK(d.fov_deg == 30.0);
  CHECK_FALSE(d.orthographic);
  // An empty object is the default camera.
  require_same_frame(tvray::camera_frame(Camera::from_json_text("{}", "empty"), 20, 10),
                     tvray::camera_frame(Camera{}, 20, 10), 0);
  // A non-origin target is kept.
  const Camera e = Camera::from_json_text(
      "{\"eye\": [4, 1, 2], \"target\": [0.5, -0.25, 0.1], \"up\": [0, 1, 0], \"fov\": 20}", "e");
  require_near(e.target, {0.5, -0.25, 0.1}, 0);
  require_near(e.up, {0, 1, 0}, 0);
  CHECK(e.fov_deg == 20.0);
}

TEST_CASE("from_json_file reads the same camera as from_json_text") {
  const std::string text = "{\"azimuth\": 45, \"elevation\": 30, \"distance\": 3, \"projection\": \"orthographic\"}";
  const std::string path = std::string(TVRAY_TEST_TMP) + "/camera.json";
  std::ofstream(path) << text;
  require_same_frame(tvray::camera_frame(Camera::from_json_file(path), 40, 30),
                     tvray::camera_frame(Camera::from_json_text(text, "text"), 40, 30), 0);
  const std::string missing = std::string(TVRAY_TEST_TMP) + "/no-camera.json";
  const std::string msg = error_of([&] { Camera::from_json_file(missing); });
  CHECK(contains(msg, missing));
  const std::string bad = std::string(TVRAY_TEST_TMP) + "/bad-camera.json";
  std::ofstream(bad) << "{\"eye\": [3, 0, 0], \"fov\": 0}";
  const std::string msg2 = error_of([&] { Camera::from_json_file(bad); });
  CHECK(contains(msg2, bad));
  CHECK(contains(msg2, "\"fov\""));
}

TEST_CASE("Bad camera JSON gives one-line errors naming the file and key") {
  struct Case {
    const char* text;
    std::vector<const char*> expect;
  };
  const std::vector<Case> cases = {
      {"{\"eye\": [3, 0, 0]", {"malformed JSON"}},
      {"[3, 0, 0]", {"object"}},
      {"{\"eyes\": [3, 0, 0]}", {"\"eyes\"", "unknown key"}},
      {"{\"azimuth\": 30, \"zoom\": 2}", {"\"zoom\""}},
      {"{\"eye\": [3, 0, 0], \"azimuth\": 30}", {"\"azimuth\"", "\"eye\""}},
      {"{\"distance\": 3, \"up\": [0, 0, 1]}", {"\"distance\"", "\"up\""}},
      {"{\"eye\": [3, 0]}", {"\"eye\"", "3 numbers"}},
      {"{\"eye\": [3, 0, 0, 1]}", {"\"eye\""}},
      {"{\"eye\": [3, 0, 0], \"target\": [0, 0]}", {"\"target\""}},
      {"{\"eye\": [3, 0, 0], \"up\": 1}", {"\"up\""}},
      {"{\"eye\": [3, \"0\", 0]}", {"\"eye\"", "not a number"}},
      {"{\"eye\": [3, null, 0]}", {"\"eye\"", "not a number"}},
      {"{\"fov\": \"30\"}", {"\"fov\"", "number"}},
      {"{\"azimuth\": true}", {"\"azimuth\"", "number"}},
      {"{\"distance\": [3]}", {"\"distance\""}},
      {"{\"eye\": [1, 2, 3], \"target\": [1, 2, 3]}", {"\"eye\"", "target"}},
      {"{\"eye\": [0, 0, 3]}", {"\"up\"", "parallel"}},
      {"{\"eye\": [3, 0, 0], \"up\": [-2, 0, 0]}", {"\"up\"", "parallel"}},
      {"{\"eye\": [3, 0, 0], \"up\": [0, 0, 0]}", {"\"up\""}},
      {"{\"eye\": [3, 0, 0], \"fov\": 0}", {"\"fov\""}},
      {"{\"eye\": [3, 0, 0], \"fov\": 180}", {"\"fov\""}},
      {"{\"azimuth\": 10, \"fov\": -5}", {"\"fov\""}},
      {"{\"fov\": 270}", {"\"fov\""}},
      {"{\"projection\": \"fisheye\"}", {"\"projection\"", "fisheye"}},
      {"{\"projection\": 1}", {"\"projection\""}},
      {"{\"distance\": 0}", {"\"distance\""}},
      {"{\"distance\": -2}", {"\"distance\""}},
      {"{\"parallel_scale\": -1, \"projection\": \"orthographic\"}", {"\"parallel_scale\""}},
      {"{\"elevation\": 91}", {"\"elevation\""}},
      {"{\"target\": [0, 0, 0]}", {"\"eye\""}},
      {"{\"distance\": 1e999}", {"1e999"}},
  };
  for (const Case& c : cases) {
    INFO(c.text);
    const std::string msg = error_of([&] { Camera::from_json_text(c.text, "views/cam.json"); });
    INFO(msg);
    CHECK(contains(msg, "views/cam.json"));
    for (const char* e : c.expect) CHECK(contains(msg, e));
  }
}

TEST_CASE("camera_frame rejects unusable cameras") {
  Camera same;
  same.eye = same.target = {1, 1, 1};
  CHECK(contains(error_of([&] { tvray::camera_frame(same, 8, 8); }), "target"));
  Camera parallel;
  parallel.eye = {0, 0, 5};
  CHECK(contains(error_of([&] { tvray::camera_frame(parallel, 8, 8); }), "parallel"));
  Camera zero_up;
  zero_up.up = {0, 0, 0};
  CHECK(contains(error_of([&] { tvray::camera_frame(zero_up, 8, 8); }), "up"));
  Camera bad_fov;
  bad_fov.fov_deg = 180;
  CHECK(contains(error_of([&] { tvray::camera_frame(bad_fov, 8, 8); }), "fov"));
  CHECK(contains(error_of([&] { tvray::camera_frame(Camera{}, 0, 8); }), "0x8"));
  // An orthographic camera with an explicit scale does not need a valid fov.
  Camera ortho;
  ortho.orthographic = true;
  ortho.parallel_scale = 1.0;
  ortho.fov_deg = 0;
  CHECK_NOTHROW(tvray::camera_frame(ortho, 8, 8));
}

TEST_CASE("orbited turns the eye about the target around up") {
  for (const Camera& cam : sample_cameras()) {
    const Camera full = cam.orbited(360);
    require_near(full.eye, cam.eye, 1e-12);
    require_same_frame(tvray::camera_frame(full, 30, 20), tvray::camera_frame(cam, 30, 20), 1e-12);
    for (double deg : {17.0, 90.0, -140.0}) {
      INFO("degrees " << deg);
      const Camera turned = cam.orbited(deg);
      // Distance to the target and height along up are kept; target and up too.
      const Vec3d k = normalized(cam.up);
      REQUIRE(dist(turned.eye, turned.target) == Approx(dist(cam.eye, cam.target)).epsilon(1e-13));
      REQUIRE(dot(sub(turned.eye, cam.target), k) == Approx(dot(sub(cam.eye, cam.target), k)).margin(1e-12));
      require_near(turned.target, cam.target, 0);
      require_near(turned.up, cam.up, 0);
      // Rotations compose.
      require_near(turned.orbited(-deg).eye, cam.eye, 1e-12);
      require_near(turned.orbited(25).eye, cam.orbited(deg + 25).eye, 1e-12);
    }
  }
  // About +z, orbiting by d adds d to the azimuth (counter-clockwise from above).
  require_near(Camera::orbit(30, 20, 3).orbited(15).eye, Camera::orbit(45, 20, 3).eye, 1e-12);
  require_near(Camera::orbit(0, 0, 2).orbited(90).eye, {0, 2, 0}, 1e-12);
}

TEST_CASE("camera_frame: orthonormal directions scaled by the half extents") {
  for (const Camera& cam : sample_cameras()) {
    for (auto [w, h] : {std::pair{64, 48}, std::pair{17, 91}}) {
      const CameraFrame f = tvray::camera_frame(cam, w, h);
      require_near(f.forward, normalized(sub(cam.target, cam.eye)), 1e-15);
      REQUIRE(std::abs(dot(f.forward, f.right)) < 1e-12);
      REQUIRE(std::abs(dot(f.forward, f.up)) < 1e-12);
      REQUIRE(std::abs(dot(f.right, f.up)) < 1e-12);
      // right = forward x up, and world up points up in the image.
      REQUIRE(dot(cross(f.forward, cam.up), f.right) > 0);
      REQUIRE(dot(cam.up, f.up) > 0);
      const double tan_half = std::tan(cam.fov_deg * kPi / 360);
      double half_h = tan_half;
      if (cam.orthographic)
        half_h = cam.parallel_scale > 0 ? cam.parallel_scale : dist(cam.eye, cam.target) * tan_half;
      REQUIRE(norm(f.up) == Approx(half_h).epsilon(1e-12));
      REQUIRE(norm(f.right) == Approx(half_h * w / h).epsilon(1e-12));
      require_near(f.eye, cam.eye, 0);
      REQUIRE(f.orthographic == cam.orthographic);
    }
  }
}

TEST_CASE("Kernel rays: every pixel's ray reprojects onto that pixel") {
  for (const Camera& cam : sample_cameras()) {
    const int w = 40, h = 30;
    const CameraFrame f = tvray::camera_frame(cam, w, h);
    for (int py = 0; py < h; py += 7)
      for (int px = 0; px < w; px += 3) {
        const Ray r = kernel_ray(f, px, py, w, h);
        for (double t : {0.5, 2.0, 6.0}) {
          const Pixel p = project(f, w, h, add_scaled(r.origin, t, r.dir));
          INFO("pixel " << px << "," << py << " t " << t);
          REQUIRE(p.x == Approx(px).margin(1e-9));
          REQUIRE(p.y == Approx(py).margin(1e-9));
        }
      }
  }
}

TEST_CASE("Perspective rays pass through the eye and span the field of view") {
  Camera cam = Camera::orbit(40, 25, 3.0, 36.0);
  const int w = 51, h = 31;
  const CameraFrame f = tvray::camera_frame(cam, w, h);
  for (int py = 0; py < h; py += 5)
    for (int px = 0; px < w; px += 5) {
      const Ray r = kernel_ray(f, px, py, w, h);
      // Every ray starts at the eye and heads into the view.
      require_near(r.origin, cam.eye, 1e-15);
      REQUIRE(norm(r.dir) == Approx(1.0).epsilon(1e-14));
      REQUIRE(dot(r.dir, f.forward) > 0);
    }
  // The centre column of the top row is (1 - 1/H) of the half angle up.
  const Ray top = kernel_ray(f, w / 2, 0, w, h);
  const double angle = std::acos(dot(top.dir, f.forward));
  CHECK(std::tan(angle) == Approx(std::tan(18 * kPi / 180) * (1.0 - 1.0 / h)).epsilon(1e-12));
  // Distinct pixels give distinct directions (not an orthographic frame).
  CHECK(dist(kernel_ray(f, 0, 0, w, h).dir, kernel_ray(f, w - 1, h - 1, w, h).dir) > 0.3);
}

TEST_CASE("Orthographic rays are parallel and start on the eye's image plane") {
  Camera cam = Camera::orbit(-20, 35, 3.0, 30.0, true);
  cam.parallel_scale = 0.9;
  const int w = 48, h = 36;
  const CameraFrame f = tvray::camera_frame(cam, w, h);
  const Vec3d forward = normalized(sub(cam.target, cam.eye));
  for (int py = 0; py < h; py += 5)
    for (int px = 0; px < w; px += 5) {
      const Ray r = kernel_ray(f, px, py, w, h);
      require_near(r.dir, forward, 1e-15);
      REQUIRE(std::abs(dot(sub(r.origin, cam.eye), forward)) < 1e-12);
    }
  // Pixel centres span (1 - 1/W) of the full width 2 * parallel_scale * W/H.
  const Ray left = kernel_ray(f, 0, 10, w, h), right = kernel_ray(f, w - 1, 10, w, h);
  CHECK(dist(left.origin, right.origin) == Approx(2 * 0.9 * w / h * (1.0 - 1.0 / w)).epsilon(1e-12));
  const Ray top = kernel_ray(f, 7, 0, w, h), bottom = kernel_ray(f, 7, h - 1, w, h);
  CHECK(dist(top.origin, bottom.origin) == Approx(2 * 0.9 * (1.0 - 1.0 / h)).epsilon(1e-12));
}

TEST_CASE("The centre pixel's ray points at the target for odd sizes") {
  for (const Camera& cam : sample_cameras()) {
    for (auto [w, h] : {std::pair{1, 1}, std::pair{101, 51}, std::pair{33, 77}}) {
      INFO(w << "x" << h);
      const CameraFrame f = tvray::camera_frame(cam, w, h);
      const Ray r = kernel_ray(f, w / 2, h / 2, w, h);
      require_near(r.dir, normalized(sub(cam.target, cam.eye)), 1e-12);
      require_near(r.origin, cam.eye, 1e-12);
      // The target is on the ray.
      const Vec3d to_target = sub(cam.target, r.origin);
      REQUIRE(norm(cross(to_target, r.dir)) < 1e-12 * norm(to_target));
    }
  }
}

TEST_CASE("Handedness: what is right and up in the view is right and up in the image") {
  const int w = 64, h = 48;
  auto pixel_of = [&](const Camera& cam, const Vec3d& p) { return project(tvray::camera_frame(cam, w, h), w, h, p); };
  for (bool ortho : {false, true}) {
    INFO((ortho ? "orthographic" : "perspective"));
    // Looking down -x with +z up: +y is on the right, +z at the top (row 0).
    Camera side;
    side.eye = {3, 0, 0};
    side.orthographic = ortho;
    CHECK(pixel_of(side, {0, 0.5, 0}).x > w / 2.0);
    CHECK(pixel_of(side, {0, -0.5, 0}).x < w / 2.0);
    CHECK(pixel_of(side, {0, 0, 0.5}).y < h / 2.0);
    CHECK(pixel_of(side, {0, 0, -0.5}).y > h / 2.0);
    // Standing on -y looking along +y (north), +x (east) is on the right.
    Camera south;
    south.eye = {0, -3, 0};
    south.orthographic = ortho;
    CHECK(pixel_of(south, {0.5, 0, 0}).x > w / 2.0);
    // The top view: +x right, +y up.
    Camera above;
    above.eye = {0, 0, 3};
    above.up = {0, 1, 0};
    above.orthographic = ortho;
    CHECK(pixel_of(above, {0.5, 0, 0}).x > w / 2.0);
    CHECK(pixel_of(above, {0, 0.5, 0}).y < h / 2.0);
    // General cameras: a point to the right of the target (forward x up)
    // lands in the right half, a point along up in the top half, and the
    // kernel's ray through that pixel really goes there.
    for (Camera cam : sample_cameras()) {
      cam.orthographic = ortho;
      const Vec3d forward = normalized(sub(cam.target, cam.eye));
      const Vec3d right_dir = normalized(cross(forward, cam.up));
      const Vec3d up_dir = cross(right_dir, forward);
      const Pixel pr = pixel_of(cam, add_scaled(cam.target, 0.3, right_dir));
      const Pixel pu = pixel_of(cam, add_scaled(cam.target, 0.3, up_dir));
      CHECK(pr.x > w / 2.0);
      CHECK(pr.y == Approx((h - 1) / 2.0).margin(1e-9));
      CHECK(pu.y < h / 2.0);
      CHECK(pu.x == Approx((w - 1) / 2.0).margin(1e-9));
    }
  }
}

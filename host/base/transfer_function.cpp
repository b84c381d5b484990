// Transfer functions: ParaView colormap JSON and the built-in presets.
//
// Evaluation follows VTK so that a preset exported from ParaView renders with
// the colours and opacities ParaView shows:
//  - opacity ("Points": x, alpha, midpoint, sharpness) is evaluated exactly as
//    vtkPiecewiseFunction::GetTable does: the segment [x_k, x_k+1] uses node
//    k's midpoint m and sharpness h; s = (x - x_k) / (x_k+1 - x_k) is first
//    remapped piecewise linearly so that s = m becomes 0.5; h > 0.99 gives a
//    step at the midpoint, h < 0.01 linear interpolation, otherwise s is
//    compressed by s' = 0.5 (2s)^(1+10h) (mirrored above 0.5) and blended by a
//    Hermite curve with both end slopes (1-h)(y2-y1), clamped to [y1, y2].
//    Midpoint 0.5 / sharpness 0 is plain linear interpolation.
//  - colour ("RGBPoints": x, r, g, b) is interpolated in the "ColorSpace":
//    RGB, HSV (hue linear; with "HSVWrap" the short way round the circle;
//    ParaView applies a preset without the key as HSVWrap 0), Lab (CIE
//    L*a*b*, D65), Diverging (Moreland's Msh interpolation as in
//    vtkColorTransferFunction, inserting white between distinct saturated
//    hues) and Step (each segment takes its right node's colour).
//    "Lab/CIEDE2000" is approximated by plain Lab interpolation (ParaView
//    walks a CIEDE2000 path; the difference is small for smooth maps).
//    The sRGB <-> XYZ conversion uses the exact sRGB matrices (VTK rounds them
//    to 4 digits), so a node's colour survives the round trip to ~1e-12;
//    tables differ from ParaView's by well under one 8-bit step.
// Both lists are rescaled together from their joint [min, max] to [0, 1], as
// ParaView rescales a preset to the data range, and sampled at u = i/(N-1).
// Where the positions are data values (the default; "PositionUnits":
// "normalized" says otherwise) that [min, max] is kept as
// TransferFunction::positions, so the caller can map the data onto it.
// Positions must increase; one may repeat once, a discontinuity as ParaView
// writes it (see "Repeated positions" below for which side it takes).
#include "tvray/base/transfer_function.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/base/kernel_math.hpp"
#include "tvray/base/error.hpp"
#include "tvray/base/printable_text.hpp"

namespace tvray {
namespace {

using json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;

enum class ColorSpace { rgb, hsv, hsv_wrap, lab, diverging, step };

struct ColorNode {
  double x, r, g, b;
};
struct OpacityNode {
  double x, a, midpoint, sharpness;
};

[[noreturn]] void fail(const std::string& context, const std::string& problem) {
  throw Error("transfer function '" + context + "': " + problem);
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

// A JSON value in an error message, cut short.
std::string shown(const json& j) {
  std::string text = j.dump();
  return text.size() > 40 ? text.substr(0, 37) + "..." : text;
}

// ---------------------------------------------------------------- colour math

using Rgb = std::array<double, 3>;

double srgb_to_linear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double linear_to_srgb(double c) { return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055; }

// sRGB primaries, D65 white (IEC 61966-2-1).
constexpr double kRgbToXyz[3][3] = {{0.4124564, 0.3575761, 0.1804375},
                                    {0.2126729, 0.7151522, 0.0721750},
                                    {0.0193339, 0.1191920, 0.9503041}};

struct XyzInverse {
  double m[3][3];
  XyzInverse() {
    const auto& a = kRgbToXyz;
    const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                       a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                       a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        // Cofactor of a[c][r] (transposed) over the determinant.
        const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
        m[r][c] = (a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]) / det;
      }
  }
};

const XyzInverse& xyz_inverse() {
  static const XyzInverse inv;
  return inv;
}

// The reference white is the image of RGB (1,1,1), so white maps to L=100, a=b=0.
double white(int i) { return kRgbToXyz[i][0] + kRgbToXyz[i][1] + kRgbToXyz[i][2]; }

constexpr double kLabDelta = 6.0 / 29.0;
double lab_f(double t) {
  return t > kLabDelta * kLabDelta * kLabDelta ? std::cbrt(t) : t / (3 * kLabDelta * kLabDelta) + 4.0 / 29.0;
}
double lab_finv(double f) { return f > kLabDelta ? f * f * f : 3 * kLabDelta * kLabDelta * (f - 4.0 / 29.0); }

Rgb rgb_to_lab(const Rgb& rgb) {
  double lin[3], xyz[3];
  for (int i = 0; i < 3; ++i) lin[i] = srgb_to_linear(rgb[i]);
  for (int i = 0; i < 3; ++i)
    xyz[i] = (kRgbToXyz[i][0] * lin[0] + kRgbToXyz[i][1] * lin[1] + kRgbToXyz[i][2] * lin[2]) / white(i);
  const double fx = lab_f(xyz[0]), fy = lab_f(xyz[1]), fz = lab_f(xyz[2]);
  return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

Rgb lab_to_rgb(const Rgb& lab) {
  const double fy = (lab[0] + 16) / 116, fx = fy + lab[1] / 500, fz = fy - lab[2] / 200;
  const double xyz[3] = {lab_finv(fx) * white(0), lab_finv(fy) * white(1), lab_finv(fz) * white(2)};
  const auto& m = xyz_inverse().m;
  Rgb rgb;
  for (int i = 0; i < 3; ++i) rgb[i] = linear_to_srgb(m[i][0] * xyz[0] + m[i][1] * xyz[1] + m[i][2] * xyz[2]);
  // Out-of-gamut colours: scale down and clip, as vtkMath::XYZToRGB does.
  const double mx = std::max({rgb[0], rgb[1], rgb[2]});
  for (double& c : rgb) {
    if (mx > 1.0) c /= mx;
    c = std::min(std::max(c, 0.0), 1.0);
  }
  return rgb;
}

Rgb rgb_to_hsv(const Rgb& c) {
  const double mx = std::max({c[0], c[1], c[2]}), mn = std::min({c[0], c[1], c[2]});
  const double d = mx - mn;
  double h = 0;
  if (d > 0) {
    if (mx == c[0])
      h = (c[1] - c[2]) / d;
    else if (mx == c[1])
      h = 2 + (c[2] - c[0]) / d;
    else
      h = 4 + (c[0] - c[1]) / d;
    h /= 6;
    if (h < 0) h += 1;
  }
  return {h, mx > 0 ? d / mx : 0.0, mx};
}

Rgb hsv_to_rgb(const Rgb& hsv) {
  const double h6 = (hsv[0] - std::floor(hsv[0])) * 6, s = hsv[1], v = hsv[2];
  const int sector = std::min(int(h6), 5);
  const double f = h6 - sector;
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (sector) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

// Polar Lab (Moreland 2009): magnitude, saturation angle, hue angle.
Rgb lab_to_msh(const Rgb& lab) {
  const double m = std::sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
  const double s = m > 0.001 ? std::acos(std::min(std::max(lab[0] / m, -1.0), 1.0)) : 0.0;
  const double h = s > 0.001 ? std::atan2(lab[2], lab[1]) : 0.0;
  return {m, s, h};
}

Rgb msh_to_lab(const Rgb& msh) {
  return {msh[0] * std::cos(msh[1]), msh[0] * std::sin(msh[1]) * std::cos(msh[2]),
          msh[0] * std::sin(msh[1]) * std::sin(msh[2])};
}

double angle_diff(double a, double b) {
  const double two_pi = 2 * kPi;
  double d = std::fmod(std::abs(a - b), two_pi);
  return d > kPi ? two_pi - d : d;
}

// Hue for the unsaturated end so that the perceptual change stays even.
double adjust_hue(const Rgb& msh, double unsat_m) {
  if (msh[0] >= unsat_m - 0.1) return msh[2];
  const double spin = msh[1] * std::sqrt(unsat_m * unsat_m - msh[0] * msh[0]) / (msh[0] * std::sin(msh[1]));
  return msh[2] > -0.3 * kPi ? msh[2] + spin : msh[2] - spin;
}

Rgb interpolate_diverging(double s, const Rgb& c1, const Rgb& c2) {
  Rgb m1 = lab_to_msh(rgb_to_lab(c1)), m2 = lab_to_msh(rgb_to_lab(c2));
  if (m1[1] > 0.05 && m2[1] > 0.05 && angle_diff(m1[2], m2[2]) > 0.33 * kPi) {
    // Two distinct saturated hues: pass through white at the middle.
    const double mid = std::max({m1[0], m2[0], 88.0});
    if (s < 0.5) {
      m2 = {mid, 0, 0};
      s = 2 * s;
    } else {
      m1 = {mid, 0, 0};
      s = 2 * s - 1;
    }
  }
  if (m1[1] < 0.05 && m2[1] > 0.05)
    m1[2] = adjust_hue(m2, m1[0]);
  else if (m2[1] < 0.05 && m1[1] > 0.05)
    m2[2] = adjust_hue(m1, m2[0]);
  Rgb m;
  for (int i = 0; i < 3; ++i) m[i] = (1 - s) * m1[i] + s * m2[i];
  return lab_to_rgb(msh_to_lab(m));
}

Rgb interpolate(ColorSpace space, double s, const Rgb& c1, const Rgb& c2) {
  Rgb out;
  switch (space) {
    case ColorSpace::rgb:
      for (int i = 0; i < 3; ++i) out[i] = (1 - s) * c1[i] + s * c2[i];
      return out;
    case ColorSpace::step:
      return c2;
    case ColorSpace::hsv:
    case ColorSpace::hsv_wrap: {
      Rgb h1 = rgb_to_hsv(c1), h2 = rgb_to_hsv(c2);
      if (space == ColorSpace::hsv_wrap && std::abs(h1[0] - h2[0]) > 0.5) (h1[0] > h2[0] ? h1[0] : h2[0]) -= 1.0;
      for (int i = 0; i < 3; ++i) out[i] = (1 - s) * h1[i] + s * h2[i];
      if (out[0] < 0) out[0] += 1;
      return hsv_to_rgb(out);
    }
    case ColorSpace::lab: {
      const Rgb l1 = rgb_to_lab(c1), l2 = rgb_to_lab(c2);
      for (int i = 0; i < 3; ++i) out[i] = (1 - s) * l1[i] + s * l2[i];
      return lab_to_rgb(out);
    }
    case ColorSpace::diverging:
      return interpolate_diverging(s, c1, c2);
  }
  return c1;
}

// ---------------------------------------------------------------- evaluation

// Repeated positions: one may appear twice, a step (ParaView writes sharp
// edges so; its colour and opacity proxies set AllowDuplicateScalars 1, and
// VTK's stable sort keeps the two nodes in the order given). Both lists
// evaluate to the left segment's end below it and to the right one's start
// above; exactly at it they follow VTK's own evaluation, which differs
// between the two classes:
//  - vtkColorTransferFunction::GetTable advances while x > node.x, so at a
//    repeated x it ends the left segment: the first point's colour;
//  - vtkPiecewiseFunction::GetTable (VTK 9.3 on, commit c33e9df9) looks up
//    std::upper_bound, the first node with node.x > x, so it starts the right
//    segment: the second point's opacity (at the first position too).
// Without repeats both give the same values as plain interpolation.

// Index k with nodes[k].x < u <= nodes[k+1].x, for u strictly inside the range.
template <class Node>
size_t segment_of(const std::vector<Node>& nodes, double u) {
  auto it = std::lower_bound(nodes.begin() + 1, nodes.end(), u, [](const Node& n, double v) { return n.x < v; });
  return size_t(it - nodes.begin()) - 1;
}

// vtkPiecewiseFunction's midpoint/sharpness shaping of one segment.
double shape_opacity(double s, double midpoint, double sharpness, double y1, double y2) {
  midpoint = std::min(std::max(midpoint, 0.00001), 0.99999);
  s = s < midpoint ? 0.5 * s / midpoint : 0.5 + 0.5 * (s - midpoint) / (1.0 - midpoint);
  if (sharpness > 0.99) return s < 0.5 ? y1 : y2;
  if (sharpness < 0.01) return (1 - s) * y1 + s * y2;
  if (s < 0.5)
    s = 0.5 * std::pow(s * 2, 1.0 + 10 * sharpness);
  else if (s > 0.5)
    s = 1.0 - 0.5 * std::pow((1.0 - s) * 2, 1.0 + 10 * sharpness);
  const double ss = s * s, sss = ss * s;
  const double h1 = 2 * sss - 3 * ss + 1, h2 = -2 * sss + 3 * ss, h3 = sss - 2 * ss + s, h4 = sss - ss;
  const double t = (1.0 - sharpness) * (y2 - y1);
  const double v = h1 * y1 + h2 * y2 + h3 * t + h4 * t;
  return std::min(std::max(v, std::min(y1, y2)), std::max(y1, y2));
}

double eval_opacity(const std::vector<OpacityNode>& nodes, double u) {
  if (u < nodes.front().x) return nodes.front().a;
  if (u >= nodes.back().x) return nodes.back().a;
  // Segment k with x_k <= u < x_k+1: the first node right of u ends it.
  auto right = std::upper_bound(nodes.begin(), nodes.end(), u, [](double v, const OpacityNode& n) { return v < n.x; });
  const OpacityNode &n1 = *(right - 1), &n2 = *right;
  return shape_opacity((u - n1.x) / (n2.x - n1.x), n1.midpoint, n1.sharpness, n1.a, n2.a);
}

Rgb eval_color(const std::vector<ColorNode>& nodes, ColorSpace space, double u) {
  auto rgb = [](const ColorNode& n) { return Rgb{n.r, n.g, n.b}; };
  if (u <= nodes.front().x) return rgb(nodes.front());
  if (u > nodes.back().x) return rgb(nodes.back());
  if (u == nodes.back().x) {
    // The end of the left segment, which is the first of a repeated last position.
    const ColorNode& before = nodes[nodes.size() - 2];
    return rgb(before.x == u ? before : nodes.back());
  }
  const size_t k = segment_of(nodes, u);
  const ColorNode &n1 = nodes[k], &n2 = nodes[k + 1];
  return interpolate(space, (u - n1.x) / (n2.x - n1.x), rgb(n1), rgb(n2));
}

// ---------------------------------------------------------------- validation

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

ColorSpace parse_color_space(const std::string& name, const std::string& context) {
  const std::string n = lower(name);
  if (n == "rgb") return ColorSpace::rgb;
  if (n == "hsv") return ColorSpace::hsv;
  if (n == "lab" || n == "cielab" || n == "lab/ciede2000") return ColorSpace::lab;
  if (n == "diverging") return ColorSpace::diverging;
  if (n == "step") return ColorSpace::step;
  fail(context, "unknown ColorSpace \"" + name + "\" (supported: RGB, HSV, Lab, Lab/CIEDE2000, Diverging, Step)");
}

// Shared checks of a flat (x, v1, v2, v3)* list; `what` names the key.
void check_flat_list(const std::vector<double>& v, const char* what, const char* layout,
                     const std::string& context) {
  if (v.size() % 4 != 0)
    fail(context, std::string(what) + " has " + std::to_string(v.size()) + " numbers, not a multiple of 4 (" +
                      layout + " per point)");
  if (v.size() / 4 < 2)
    fail(context, std::string(what) + " has " + std::to_string(v.size() / 4) + " point(s); at least 2 are needed");
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) fail(context, std::string(what) + "[" + std::to_string(i) + "] is not finite");
  for (size_t p = 1; p < v.size() / 4; ++p) {
    const double x = v[4 * p], prev = v[4 * (p - 1)];
    if (x < prev)
      fail(context, std::string(what) + " positions must increase (one may repeat, for a step): point " +
                        std::to_string(p) + " at x=" + fmt(x) + " follows x=" + fmt(prev));
    if (x == prev && p >= 2 && v[4 * (p - 2)] == x)
      fail(context, std::string(what) + " position x=" + fmt(x) +
                        " appears three times; positions must increase, one may repeat once for a step");
  }
}

void check_unit(double value, const char* what, size_t point, const char* quantity, const std::string& context) {
  if (!(value >= 0.0 && value <= 1.0))
    fail(context, std::string(what) + " point " + std::to_string(point) + " has " + quantity + " " + fmt(value) +
                      " outside [0, 1]");
}

// Builds the table from flat ParaView lists; `points` empty means a linear
// opacity ramp over the colour range. `data_units`: the positions are data
// values, recorded as the table's range. `hsv_wrap`: HSV hue takes the short way.
TransferFunction build(const std::string& name, const std::string& color_space, const std::vector<double>& rgb,
                       const std::vector<double>& points, bool has_points, bool data_units, bool hsv_wrap,
                       const std::string& context) {
  ColorSpace space = parse_color_space(color_space, context);
  if (space == ColorSpace::hsv && hsv_wrap) space = ColorSpace::hsv_wrap;
  check_flat_list(rgb, "RGBPoints", "x, r, g, b", context);
  for (size_t p = 0; p < rgb.size() / 4; ++p)
    for (int c = 1; c < 4; ++c) check_unit(rgb[4 * p + c], "RGBPoints", p, "colour component", context);
  if (has_points) {
    check_flat_list(points, "Points", "x, alpha, midpoint, sharpness", context);
    for (size_t p = 0; p < points.size() / 4; ++p) {
      check_unit(points[4 * p + 1], "Points", p, "opacity", context);
      check_unit(points[4 * p + 2], "Points", p, "midpoint", context);
      check_unit(points[4 * p + 3], "Points", p, "sharpness", context);
    }
  }

  double lo = rgb.front(), hi = rgb[rgb.size() - 4];
  if (has_points) {
    lo = std::min(lo, points.front());
    hi = std::max(hi, points[points.size() - 4]);
  }
  // Possible now that a position may repeat: every point at one x.
  if (!(hi > lo)) fail(context, "the positions span no range: all are at x=" + fmt(lo));
  // hi - lo of finite positions can overflow (-1e308 .. 1e308: the last
  // position became inf/inf = NaN and the lookup read past the nodes); then in halves.
  const bool halve = !std::isfinite(hi - lo);
  auto unit = [&](double x) { return halve ? (0.5 * x - 0.5 * lo) / (0.5 * hi - 0.5 * lo) : (x - lo) / (hi - lo); };

  std::vector<ColorNode> colors;
  for (size_t p = 0; p < rgb.size(); p += 4) colors.push_back({unit(rgb[p]), rgb[p + 1], rgb[p + 2], rgb[p + 3]});
  std::vector<OpacityNode> opacity;
  if (has_points)
    for (size_t p = 0; p < points.size(); p += 4)
      opacity.push_back({unit(points[p]), points[p + 1], points[p + 2], points[p + 3]});
  else
    opacity = {{0.0, 0.0, 0.5, 0.0}, {1.0, 1.0, 0.5, 0.0}};

  TransferFunction tf;
  tf.name = name;
  if (data_units) tf.positions = ValueRange{lo, hi};
  tf.table.resize(TransferFunction::kTableSize);
  for (int i = 0; i < TransferFunction::kTableSize; ++i) {
    const double u = double(i) / double(TransferFunction::kTableSize - 1);
    const Rgb c = eval_color(colors, space, u);
    const double a = eval_opacity(opacity, u);
    for (int k = 0; k < 3; ++k) tf.table[i][k] = float(std::min(std::max(c[k], 0.0), 1.0));
    tf.table[i][3] = float(std::min(std::max(a, 0.0), 1.0));
  }
  return tf;
}

std::vector<double> number_list(const json& j, const char* key, const std::string& context) {
  if (!j.is_array()) fail(context, std::string(key) + " is not a list of numbers");
  std::vector<double> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) fail(context, std::string(key) + "[" + std::to_string(i) + "] is not a number: " + shown(j[i]));
    out.push_back(j[i].get<double>());
  }
  return out;
}

// The optional lighting keys, ParaView's volume-property names; anything
// else than a number >= 0 (or a boolean Shade) is an error.
Material parse_material(const json& doc, const std::string& context) {
  Material m;
  if (doc.contains("Shade")) {
    const json& v = doc["Shade"];
    if (v.is_boolean())
      m.shade = v.get<bool>();
    else if (v.is_number_integer() && (v.get<long long>() == 0 || v.get<long long>() == 1))
      m.shade = v.get<long long>() == 1;  // ParaView's vtkVolumeProperty stores an int
    else
      fail(context, "Shade is not a boolean (true, false, 0 or 1): " + shown(v));
  }
  const auto coefficient = [&](const char* key, double* out) {
    if (!doc.contains(key)) return;
    const json& v = doc[key];
    if (!v.is_number()) fail(context, std::string(key) + " is not a number: " + shown(v));
    const double x = v.get<double>();
    if (!(std::isfinite(x) && x >= 0.0)) fail(context, std::string(key) + " must be a finite number >= 0, not " + fmt(x));
    *out = x;
  };
  coefficient("Ambient", &m.ambient);
  coefficient("Diffuse", &m.diffuse);
  coefficient("Specular", &m.specular);
  coefficient("SpecularPower", &m.specular_power);
  return m;
}

// A boolean key, false when missing; ParaView's proxies store an int 0 or 1.
bool parse_flag(const json& doc, const char* key, const std::string& context) {
  if (!doc.contains(key)) return false;
  const json& v = doc[key];
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_number_integer() && (v.get<long long>() == 0 || v.get<long long>() == 1)) return v.get<long long>() == 1;
  fail(context, std::string(key) + " is not a boolean (true, false, 0 or 1): " + shown(v));
}

// "PositionUnits": "data" (the default, ParaView's convention for an
// exported colormap) or "normalized"; true for data.
bool parse_position_units(const json& doc, const std::string& context) {
  if (!doc.contains("PositionUnits")) return true;
  const json& v = doc["PositionUnits"];
  if (v.is_string() && v.get<std::string>() == "data") return true;
  if (v.is_string() && v.get<std::string>() == "normalized") return false;
  fail(context, "PositionUnits must be \"data\" or \"normalized\", not " + shown(v));
}

// "Units": the data unit of the positions, e.g. "HU"; only with data positions.
std::string parse_units(const json& doc, bool data_units, const std::string& context) {
  if (!doc.contains("Units")) return "";
  const json& v = doc["Units"];
  if (!v.is_string()) fail(context, "Units is not a string: " + shown(v));
  if (!data_units)
    fail(context, "Units " + shown(v) + " given with PositionUnits \"normalized\"; units need data positions");
  return v.get<std::string>();
}

// ---------------------------------------------------------------- the document

std::string name_of(const json& colormap, size_t index) {
  if (colormap.is_object() && colormap.contains("Name") && colormap["Name"].is_string())
    return "'" + colormap["Name"].get<std::string>() + "'";
  return "#" + std::to_string(index + 1) + " (unnamed)";
}

std::string names_in(const json& list) {
  std::string s;
  for (size_t i = 0; i < list.size(); ++i) {
    if (i == 20) return s + ", ...";
    s += (i ? ", " : "") + name_of(list[i], i);
  }
  return s;
}

// The colormap object of a document: an object, or an array of them (what
// ParaView exports). Several need `wanted`, the "Name" to pick (the first
// with it, as ParaView's GetFirstPresetWithName); empty takes the only one.
json select_colormap(const json& doc, const std::string& wanted, const std::string& context) {
  if (doc.is_object()) {
    if (!wanted.empty() && (!doc.contains("Name") || doc["Name"] != wanted))
      fail(context, "no colormap named '" + wanted + "' (the file holds one, " + name_of(doc, 0) + ")");
    return doc;
  }
  if (!doc.is_array()) fail(context, "expected a ParaView colormap object (or a list of them)");
  if (doc.empty()) fail(context, "the JSON list is empty; expected a ParaView colormap object");
  if (wanted.empty()) {
    if (doc.size() > 1)
      fail(context, "holds " + std::to_string(doc.size()) + " colormaps (" + names_in(doc) + "); pick one as '" +
                        context + ":NAME'");
    if (!doc[0].is_object()) fail(context, "expected a ParaView colormap object in the list");
    return doc[0];
  }
  for (const json& colormap : doc)
    if (colormap.is_object() && colormap.contains("Name") && colormap["Name"] == wanted) return colormap;
  fail(context, "no colormap named '" + wanted + "' (names: " + names_in(doc) + ")");
}

// Keys that change the picture in ways tvray does not reproduce.
void refuse_unsupported(const json& doc, const std::string& context) {
  // ParaView switches to indexed lookup whenever the key is present.
  if (doc.contains("IndexedColors")) fail(context, "IndexedColors (a categorical colormap) is not supported");
  if (parse_flag(doc, "UseLogScale", context))
    fail(context, "UseLogScale: true (a logarithmic colormap) is not supported");
}

// What tvray leaves out of a colormap object, one warning each; the caller
// decides whether to show them.
std::vector<std::string> key_warnings(const json& doc, const std::string& context) {
  // Keys read above (IndexedColors and UseLogScale: true are refused).
  static const std::set<std::string> used = {
      "Name",  "ColorSpace",  "HSVWrap", "RGBPoints", "Points",   "PositionUnits", "Units",
      "UseLogScale", "Shade", "Ambient", "Diffuse",   "Specular", "SpecularPower"};
  // ParaView's metadata, with no effect on a volume's picture: the preset
  // browser's (Creator, Source, License, Groups, DefaultMap), the colour
  // legend's (Annotations), indexed maps' (ShowIndexedColorActiveValues), and
  // the out-of-range colours, used only while UseAbove/BelowRangeColor is on.
  static const std::set<std::string> metadata = {
      "Creator",     "Source", "License", "Groups", "DefaultMap", "Annotations", "ShowIndexedColorActiveValues",
      "AboveRangeColor", "BelowRangeColor"};
  std::vector<std::string> warnings;
  const std::string head = "transfer function '" + context + "': ";
  for (const auto& [key, value] : doc.items()) {
    if (used.count(key) || metadata.count(key)) continue;
    if (key == "NanColor" || key == "NanOpacity")
      warnings.push_back(head + "NaN voxels are rendered transparent; " + key + " is not used");
    else if (key == "UseAboveRangeColor" || key == "UseBelowRangeColor") {
      if (value == false || value == 0) continue;
      const bool above = key == "UseAboveRangeColor";
      warnings.push_back(head + key + " is ignored: values " + (above ? "above" : "below") +
                         " the range take the " + (above ? "last" : "first") + " colour");
    } else
      warnings.push_back(head + "unknown key \"" + key + "\" ignored");
  }
  // One line each, as errors are (the key is the file's text).
  for (std::string& w : warnings) w = printable_text(w);
  return warnings;
}

// ---------------------------------------------------------------- presets

struct Preset {
  const char* name;
  const char* color_space;
  std::vector<double> rgb;     // ParaView RGBPoints
  std::vector<double> points;  // ParaView Points; empty: opacity ramp
  Material material = {};
  // Set: the positions are data values in these units; null: normalised,
  // stretched over the range the caller picks.
  const char* units = nullptr;
};

// Surfaces in CT read better lit: soft ambient, a moderate white highlight.
constexpr Material kCtMaterial = {true, 0.2, 0.7, 0.3, 30.0};

// The same numbers as data/tf/<name>.json (a test checks they agree). CT
// presets are in Hounsfield units over -1024..3071 (a CT stored as HU+1024
// over 0..4095 maps them with the range 0..4095: the same table).
const std::vector<Preset>& presets() {
  static const std::vector<Preset> list = {
      {"grayscale", "RGB",
       // Linear grey ramp, opacity ramp 0 to 1.
       {0, 0, 0, 0,  //
        1, 1, 1, 1},
       {}},
      {"ct-bone", "RGB",
       // Transparent below HU 100, bone opaque white above HU ~300.
       {-1024, 0.55, 0.25, 0.15,  //
        100, 0.8, 0.55, 0.4,      //
        300, 0.92, 0.85, 0.72,    //
        700, 1, 0.98, 0.94,       //
        3071, 1, 1, 1},
       {-1024, 0, 0.5, 0,   //
        100, 0, 0.5, 0,     //
        300, 0.8, 0.5, 0,   //
        700, 0.95, 0.5, 0,  //
        3071, 1, 0.5, 0},
       kCtMaterial, "HU"},
      {"ct-skin", "RGB",
       // Air transparent, soft tissue orange-pink semi-transparent over HU
       // -500..100, bone opaque white above HU ~300.
       {-1024, 0.9, 0.55, 0.4,  //
        -600, 0.9, 0.55, 0.4,   //
        100, 0.95, 0.62, 0.5,   //
        300, 0.98, 0.92, 0.85,  //
        700, 1, 0.98, 0.95,     //
        3071, 1, 1, 1},
       {-1024, 0, 0.5, 0,   //
        -700, 0, 0.5, 0,    //
        -500, 0.12, 0.5, 0,  //
        100, 0.18, 0.5, 0,  //
        300, 0.85, 0.5, 0,  //
        700, 0.95, 0.5, 0,  //
        3071, 1, 0.5, 0},
       kCtMaterial, "HU"},
      {"cool-warm", "Diverging",
       // ParaView's "Cool to Warm" (Moreland's diverging map), opacity ramp.
       {0, 0.23137254902, 0.298039215686, 0.752941176471,  //
        0.5, 0.865, 0.865, 0.865,                          //
        1, 0.705882352941, 0.0156862745098, 0.149019607843},
       {}},
      {"viridis", "RGB",
       // Five samples of matplotlib's viridis, opacity ramp.
       {0, 0.267004, 0.004874, 0.329415,        //
        0.25, 0.229739, 0.322361, 0.545706,     //
        0.5, 0.127568, 0.566949, 0.550556,      //
        0.75, 0.369214, 0.788888, 0.382914,     //
        1, 0.993248, 0.906157, 0.143936},
       {}},
      {"blobs", "RGB",
       // Analytic soft blobs: transparent below 0.15, then warm colours with
       // rising opacity.
       {0, 0.4, 0.05, 0.05,     //
        0.15, 0.55, 0.08, 0.04,  //
        0.4, 0.9, 0.3, 0.08,     //
        0.7, 1, 0.65, 0.2,       //
        1, 1, 0.95, 0.7},
       {0, 0, 0.5, 0,       //
        0.15, 0, 0.5, 0,    //
        0.5, 0.04, 0.5, 0,  //
        1, 0.25, 0.5, 0}},
      {"ocean", "RGB",
       // Ocean data where 0 is land: transparent at 0, blue to red with
       // moderate opacity above.
       {0, 0, 0.1, 0.5,           //
        0.3, 0.1, 0.45, 0.9,      //
        0.55, 0.55, 0.85, 0.8,    //
        0.75, 0.98, 0.75, 0.3,    //
        1, 0.8, 0.08, 0.05},
       {0, 0, 0.5, 0,        //
        0.01, 0, 0.5, 0,     //
        0.05, 0.25, 0.5, 0,  //
        1, 0.45, 0.5, 0}},
      {"lambda2", "RGB",
       // Vortex strength -lambda2 >= 0 (generated lambda2): transparent at 0, opacity rising steeply from
       // 0.002 so weak vortex regions show, blue to yellow to red.
       {0, 0.12, 0.25, 0.65,  //
        0.004, 0.2, 0.45, 0.9,  //
        0.03, 0.3, 0.8, 0.85,  //
        0.12, 0.95, 0.9, 0.4,  //
        0.4, 1, 0.5, 0.15,  //
        1, 0.85, 0.1, 0.1},
       {0, 0, 0.5, 0,  //
        0.001, 0, 0.5, 0,  //
        0.004, 0.04, 0.5, 0,  //
        0.02, 0.1, 0.5, 0,  //
        0.1, 0.18, 0.5, 0,  //
        0.4, 0.26, 0.5, 0,  //
        1, 0.32, 0.5, 0}},
      {"supernova", "RGB",
       // Generated supernova density: transparent below 0.005, hot colours with opacity rising with density.
       {0, 0.3, 0.05, 0.25,  //
        0.05, 0.55, 0.1, 0.35,  //
        0.3, 0.95, 0.35, 0.15,  //
        0.6, 1, 0.75, 0.3,  //
        1, 1, 1, 0.85},
       {0, 0, 0.5, 0,  //
        0.005, 0, 0.5, 0,  //
        0.05, 0.03, 0.5, 0,  //
        0.3, 0.07, 0.5, 0,  //
        0.6, 0.16, 0.5, 0,  //
        1, 0.3, 0.5, 0}},
      {"rayleigh-taylor", "RGB",
       // Generated Rayleigh-Taylor mixing indicator 4c(1-c): pure fluid (0) transparent, blue thin mixing to
       // orange well mixed.
       {0, 0.1, 0.3, 0.8,  //
        0.3, 0.4, 0.7, 0.95,  //
        0.6, 0.95, 0.9, 0.8,  //
        1, 1, 0.5, 0.1},
       {0, 0, 0.5, 0,  //
        0.005, 0, 0.5, 0,  //
        0.05, 0.03, 0.5, 0,  //
        0.5, 0.1, 0.5, 0,  //
        1, 0.25, 0.5, 0}},
      {"flower", "RGB",
       // Generated micro-CT flower (uint8): air and partial voxels below 0.25 transparent, material brown to
       // ivory with sharp rising opacity.
       {0, 0.35, 0.2, 0.1,  //
        0.25, 0.45, 0.3, 0.15,  //
        0.5, 0.85, 0.55, 0.25,  //
        0.8, 1, 0.85, 0.5,  //
        1, 1, 0.98, 0.9},
       {0, 0, 0.5, 0,  //
        0.25, 0, 0.5, 0,  //
        0.4, 0.12, 0.5, 0,  //
        0.7, 0.25, 0.5, 0,  //
        1, 0.3, 0.5, 0}},
  };
  return list;
}

std::string preset_list() {
  std::string s;
  for (const Preset& p : presets()) s += (s.empty() ? "" : ", ") + std::string(p.name);
  return s;
}

}  // namespace

TransferFunction TransferFunction::from_paraview_json_text(const std::string& text, const std::string& context,
                                                           const std::string& colormap_name) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    fail(context, std::string("malformed JSON: ") + e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    fail(context, std::string("invalid JSON: ") + e.what());
  }
  doc = select_colormap(doc, colormap_name, context);
  refuse_unsupported(doc, context);

  std::string name = context;
  if (doc.contains("Name")) {
    if (!doc["Name"].is_string()) fail(context, "Name is not a string");
    name = doc["Name"].get<std::string>();
  }
  std::string space = "RGB";
  if (doc.contains("ColorSpace")) {
    if (!doc["ColorSpace"].is_string()) fail(context, "ColorSpace is not a string");
    space = doc["ColorSpace"].get<std::string>();
  }
  if (!doc.contains("RGBPoints")) fail(context, "missing RGBPoints (a list x, r, g, b, ...)");
  const std::vector<double> rgb = number_list(doc["RGBPoints"], "RGBPoints", context);
  const bool has_points = doc.contains("Points");
  std::vector<double> points;
  if (has_points) points = number_list(doc["Points"], "Points", context);
  const bool data_units = parse_position_units(doc, context);
  const bool hsv_wrap = parse_flag(doc, "HSVWrap", context);
  TransferFunction tf = build(name, space, rgb, points, has_points, data_units, hsv_wrap, context);
  tf.material = parse_material(doc, context);
  tf.units = parse_units(doc, data_units, context);
  tf.warnings = key_warnings(doc, context);
  return tf;
}

TransferFunction TransferFunction::from_paraview_json(const std::string& path, const std::string& colormap_name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(path, "file not found");
  if (fs::is_directory(path, ec)) fail(path, "is a directory, not a ParaView colormap JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, "cannot read file");
  TransferFunction tf = from_paraview_json_text(text.str(), path, colormap_name);
  // Without a "Name", the file's stem names the map rather than its path.
  if (tf.name == path) tf.name = fs::path(path).stem().string();
  return tf;
}

TransferFunction TransferFunction::preset(const std::string& name) {
  for (const Preset& p : presets())
    if (name == p.name) {
      TransferFunction tf =
          build(p.name, p.color_space, p.rgb, p.points, !p.points.empty(), p.units != nullptr, false,
                "preset " + name);
      tf.material = p.material;
      if (p.units) tf.units = p.units;
      return tf;
    }
  throw Error("unknown transfer function preset '" + name + "' (presets: " + preset_list() + ")");
}

std::vector<std::string> TransferFunction::preset_names() {
  std::vector<std::string> names;
  for (const Preset& p : presets()) names.push_back(p.name);
  return names;
}

TransferFunction TransferFunction::load(const std::string& file_or_preset) {
  for (const Preset& p : presets())
    if (file_or_preset == p.name) return preset(file_or_preset);
  std::error_code ec;
  if (std::filesystem::exists(file_or_preset, ec)) return from_paraview_json(file_or_preset);
  // FILE:NAME, where FILE is the longest prefix before a ':' that is a file
  // (the path itself may hold ':').
  for (size_t colon = file_or_preset.rfind(':'); colon != std::string::npos && colon > 0;
       colon = file_or_preset.rfind(':', colon - 1)) {
    const std::string file = file_or_preset.substr(0, colon), name = file_or_preset.substr(colon + 1);
    if (!std::filesystem::is_regular_file(file, ec)) continue;
    if (name.empty()) fail(file_or_preset, "no colormap name after the ':' (FILE:NAME picks a colormap from FILE)");
    return from_paraview_json(file, name);
  }
  throw Error("transfer function '" + file_or_preset + "' is neither a preset (" + preset_list() +
              "), an existing file nor FILE:NAME of one");
}

float TransferFunction::max_alpha(float u0, float u1) const {
  const int n = int(table.size());
  if (n == 0) return 0.0f;
  // The index rule shared with the device classification (kernels/tvray_classify.h),
  // the same float arithmetic as tvray_tf_lookup, so the indices agree.
  int lo = 0, hi = n - 1;
  f32::tvray_tf_entry_range(u0, u1, n, &lo, &hi);
  float m = 0.0f;
  for (int i = lo; i <= hi; ++i) m = std::max(m, table[size_t(i)][3]);
  return m;
}

}  // namespace tvray

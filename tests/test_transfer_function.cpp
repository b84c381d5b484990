// Transfer functions: ParaView JSON parsing and evaluation, presets, errors,
// and max_alpha against a brute-force scan of the kernel's lookup.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "host/base/kernel_math.hpp"
#include "tvray/base/error.hpp"
#include "tvray/base/transfer_function.hpp"

using tvray::TransferFunction;

namespace {

constexpr int kN = TransferFunction::kTableSize;

double u_of(int i) { return double(i) / double(kN - 1); }

std::string tmp_file(const std::string& name, const std::string& text) {
  const std::string path = std::string(TVRAY_TEST_TMP) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// Reference piecewise-linear interpolation of (x, y) nodes with clamping.
double lerp_nodes(const std::vector<std::pair<double, double>>& nodes, double x) {
  if (x <= nodes.front().first) return nodes.front().second;
  if (x >= nodes.back().first) return nodes.back().second;
  for (size_t k = 0; k + 1 < nodes.size(); ++k) {
    const auto& a = nodes[k];
    const auto& b = nodes[k + 1];
    if (x <= b.first) return a.second + (b.second - a.second) * (x - a.first) / (b.first - a.first);
  }
  return nodes.back().second;
}

// The error message of `f`, which must throw tvray::Error; checks it is one line.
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

double luma(const std::array<float, 4>& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// Index of the table entry nearest to a CT value given in HU (stored as
// HU+1024 over 0..4095).
int entry_for_hu(double hu) { return int(std::lround((hu + 1024.0) / 4095.0 * (kN - 1))); }

std::string colormap(const std::string& rgb, const std::string& points = "", const std::string& extra = "") {
  std::string s = "{\"Name\": \"test\", \"RGBPoints\": [" + rgb + "]";
  if (!points.empty()) s += ", \"Points\": [" + points + "]";
  return s + extra + "}";
}

}  // namespace

TEST_CASE("ParaView JSON round trip: positions rescaled jointly, linear interpolation") {
  // Colours on [-10, 30], opacity on [0, 20]: the joint range is [-10, 30].
  const std::vector<double> rx = {-10, 5, 30};
  const std::vector<std::array<double, 3>> rc = {{0.1, 0.2, 0.3}, {0.9, 0.5, 0.0}, {0.4, 1.0, 0.6}};
  const std::vector<std::pair<double, double>> pa = {{0, 0.0}, {12, 0.75}, {20, 0.25}};
  std::ostringstream text;
  text.precision(17);
  text << "[{\"Name\": \"round-trip\", \"ColorSpace\": \"RGB\", \"RGBPoints\": [";
  for (size_t k = 0; k < rx.size(); ++k)
    text << (k ? ", " : "") << rx[k] << ", " << rc[k][0] << ", " << rc[k][1] << ", " << rc[k][2];
  text << "], \"Points\": [";
  for (size_t k = 0; k < pa.size(); ++k) text << (k ? ", " : "") << pa[k].first << ", " << pa[k].second << ", 0.5, 0";
  text << "]}, {\"Name\": \"second, not picked\", \"RGBPoints\": [0, 1, 1, 1, 1, 1, 1, 1]}]";

  const std::string path = tmp_file("round_trip.json", text.str());
  const TransferFunction tf = TransferFunction::from_paraview_json(path, "round-trip");
  CHECK(tf.name == "round-trip");
  REQUIRE(tf.table.size() == size_t(kN));

  const double lo = -10, hi = 30;
  for (int i = 0; i < kN; ++i) {
    const double x = lo + u_of(i) * (hi - lo);
    for (int c = 0; c < 3; ++c) {
      std::vector<std::pair<double, double>> nodes;
      for (size_t k = 0; k < rx.size(); ++k) nodes.push_back({rx[k], rc[k][c]});
      INFO("entry " << i << " channel " << c);
      REQUIRE(tf.table[i][c] == Approx(lerp_nodes(nodes, x)).margin(1e-6));
    }
    INFO("entry " << i << " alpha");
    REQUIRE(tf.table[i][3] == Approx(lerp_nodes(pa, x)).margin(1e-6));
  }
  // Known positions: x = -10 is entry 0, x = 30 the last; alpha is clamped
  // to the end values outside the opacity nodes' range.
  CHECK(tf.table[0][0] == Approx(0.1).margin(1e-7));
  CHECK(tf.table[kN - 1][1] == Approx(1.0).margin(1e-7));
  CHECK(tf.table[0][3] == 0.0f);
  CHECK(tf.table[kN - 1][3] == Approx(0.25).margin(1e-7));
}

TEST_CASE("The joint range spans both lists, either one may be wider") {
  // Opacity on [-10, 20] widens the colour range [0, 10]: entries outside
  // [0, 10] hold the end colours, and opacity is linear over all of it.
  const TransferFunction tf = TransferFunction::from_paraview_json_text(
      colormap("0, 0, 0, 0, 10, 1, 1, 1", "-10, 0, 0.5, 0, 20, 1, 0.5, 0"), "joint");
  for (int i = 0; i < kN; ++i) {
    const double x = -10 + 30 * u_of(i);
    REQUIRE(tf.table[i][0] == Approx(std::min(std::max(x / 10, 0.0), 1.0)).margin(1e-6));
    REQUIRE(tf.table[i][3] == Approx(u_of(i)).margin(1e-6));
  }
}

TEST_CASE("Without Points, opacity is a linear ramp over the range") {
  const TransferFunction tf =
      TransferFunction::from_paraview_json_text(colormap("100, 0, 0, 0, 300, 1, 0.5, 0.25"), "ramp");
  for (int i = 0; i < kN; ++i) {
    REQUIRE(tf.table[i][3] == Approx(u_of(i)).margin(1e-6));
    REQUIRE(tf.table[i][1] == Approx(0.5 * u_of(i)).margin(1e-6));
  }
  CHECK(tf.name == "test");
}

TEST_CASE("A file without Name is named after its stem") {
  const std::string path = tmp_file("unnamed_map.json", "{\"RGBPoints\": [0, 0, 0, 0, 1, 1, 1, 1]}");
  CHECK(TransferFunction::from_paraview_json(path).name == "unnamed_map");
}

TEST_CASE("Midpoint and sharpness shape opacity as vtkPiecewiseFunction does") {
  // Two opacity nodes 0 -> 1 on [0, 1]; entry i sits at s = i/(N-1).
  auto alpha_table = [](double mid, double sharp) {
    std::ostringstream pts;
    pts << "0, 0, " << mid << ", " << sharp << ", 1, 1, 0.5, 0";
    return TransferFunction::from_paraview_json_text(colormap("0, 1, 1, 1, 1, 1, 1, 1", pts.str()), "shape");
  };

  SECTION("midpoint 0.5, sharpness 0 is linear") {
    const auto tf = alpha_table(0.5, 0.0);
    for (int i = 0; i < kN; ++i) REQUIRE(tf.table[i][3] == Approx(u_of(i)).margin(1e-6));
  }
  SECTION("midpoint moves where the average is reached, piecewise linearly") {
    const auto tf = alpha_table(0.25, 0.0);
    for (int i = 0; i < kN; ++i) {
      const double s = u_of(i);
      const double expected = s < 0.25 ? 0.5 * s / 0.25 : 0.5 + 0.5 * (s - 0.25) / 0.75;
      REQUIRE(tf.table[i][3] == Approx(expected).margin(1e-6));
    }
  }
  SECTION("documented points") {
    // Colours span [0, 1023] and opacity [0, 1000], so entry i sits at x = i
    // and at s = i/1000 in the opacity segment (clamped to 1 beyond x = 1000).
    auto at_points = [](double mid, double sharp) {
      std::ostringstream pts;
      pts << "0, 0, " << mid << ", " << sharp << ", 1000, 1, 0.5, 0";
      return TransferFunction::from_paraview_json_text(colormap("0, 1, 1, 1, 1023, 1, 1, 1", pts.str()), "points");
    };
    const auto linear_mid = at_points(0.25, 0.0);
    CHECK(linear_mid.table[250][3] == Approx(0.5).margin(1e-6));   // the average at the midpoint
    CHECK(linear_mid.table[125][3] == Approx(0.25).margin(1e-6));  // half way below it
    CHECK(linear_mid.table[625][3] == Approx(0.75).margin(1e-6));  // half way above it
    CHECK(linear_mid.table[1010][3] == 1.0f);
    for (double sharp : {0.2, 0.5, 0.9}) {
      INFO("sharpness " << sharp);
      CHECK(at_points(0.25, sharp).table[250][3] == Approx(0.5).margin(1e-6));
    }
    // Sharpness 0.5, midpoint 0.5, at s = 0.25: compressed to
    // 0.5 (2 s)^(1 + 10 h) = 1/128, then the Hermite blend h2 + (h3 + h4)(1 - h).
    const double s = 1.0 / 128.0, ss = s * s, sss = ss * s;
    const double at_quarter = (-2 * sss + 3 * ss) + 0.5 * (2 * sss - 3 * ss + s);
    CHECK(at_quarter == Approx(0.0039973).margin(1e-6));
    const auto hermite = at_points(0.5, 0.5);
    CHECK(hermite.table[250][3] == Approx(at_quarter).margin(1e-6));
    CHECK(hermite.table[500][3] == Approx(0.5).margin(1e-6));
    CHECK(hermite.table[750][3] == Approx(1.0 - at_quarter).margin(1e-6));
    // Sharpness 1: the step sits at the midpoint.
    const auto step = at_points(0.3, 1.0);
    CHECK(step.table[299][3] == 0.0f);
    CHECK(step.table[301][3] == 1.0f);
  }
  SECTION("sharpness 1 is a step at the midpoint") {
    const auto tf = alpha_table(0.3, 1.0);
    for (int i = 0; i < kN; ++i) REQUIRE(tf.table[i][3] == (u_of(i) < 0.3 ? 0.0f : 1.0f));
  }
  SECTION("sharpness 0.5 is symmetric, monotone and flatter than linear near the nodes") {
    const auto tf = alpha_table(0.5, 0.5);
    for (int i = 0; i < kN; ++i) REQUIRE(tf.table[i][3] + tf.table[kN - 1 - i][3] == Approx(1.0).margin(1e-6));
    for (int i = 1; i < kN; ++i) REQUIRE(tf.table[i][3] >= tf.table[i - 1][3]);
    CHECK(tf.table[100][3] < 0.5 * u_of(100));
  }
  SECTION("each segment uses its left node's midpoint") {
    const auto tf = TransferFunction::from_paraview_json_text(
        colormap("0, 1, 1, 1, 2, 1, 1, 1", "0, 0, 0.5, 0, 1, 1, 0.2, 1, 2, 0, 0.9, 1"), "segments");
    // Segment [0, 1] (u in [0, 0.5]) is linear; segment [1, 2] steps from
    // 1 to 0 at s = 0.2, i.e. u = 0.6.
    for (int i = 0; i < kN; ++i) {
      const double u = u_of(i);
      const double expected = u <= 0.5 ? 2 * u : (u < 0.6 ? 1.0 : 0.0);
      INFO("entry " << i);
      REQUIRE(tf.table[i][3] == Approx(expected).margin(1e-6));
    }
  }
}

TEST_CASE("Colour spaces") {
  SECTION("HSV with HSVWrap takes the short way round the hue circle: red to blue via magenta") {
    for (const char* wrap : {"1", "true"}) {
      INFO(wrap);
      const auto tf = TransferFunction::from_paraview_json_text(
          colormap("0, 1, 0, 0, 1, 0, 0, 1", "", std::string(", \"ColorSpace\": \"HSV\", \"HSVWrap\": ") + wrap),
          "hsv");
      CHECK(tf.warnings.empty());
      for (int i = 0; i < kN; ++i) {
        REQUIRE(tf.table[i][1] == Approx(0.0).margin(1e-6));
        REQUIRE(std::max(tf.table[i][0], tf.table[i][2]) == Approx(1.0).margin(1e-6));
      }
    }
  }
  SECTION("HSV without HSVWrap (ParaView applies it as 0) interpolates hue linearly") {
    // ParaView's "Blue to Red Rainbow": blue, cyan, green, yellow, red.
    for (const char* extra : {"", ", \"HSVWrap\": 0", ", \"HSVWrap\": false"}) {
      INFO(extra);
      const auto tf = TransferFunction::from_paraview_json_text(
          colormap("0, 0, 0, 1, 1, 1, 0, 0", "", std::string(", \"ColorSpace\": \"HSV\"") + extra), "rainbow");
      for (int i = 0; i < kN; ++i) {
        REQUIRE(std::min(tf.table[i][0], tf.table[i][2]) == Approx(0.0).margin(1e-6));
        REQUIRE(std::max({tf.table[i][0], tf.table[i][1], tf.table[i][2]}) == Approx(1.0).margin(1e-6));
      }
      CHECK(tf.table[kN / 2][1] == Approx(1.0).margin(1e-6));  // green half way
      CHECK(tf.table[kN / 2][0] < 0.01f);
    }
    const std::string bad_wrap = colormap("0, 0, 0, 1, 1, 1, 0, 0", "", ", \"HSVWrap\": 2");
    CHECK(contains(error_of([&] { TransferFunction::from_paraview_json_text(bad_wrap, "wrap.json"); }),
                   "HSVWrap is not a boolean"));
  }
  SECTION("Lab interpolates lightness linearly: black to white") {
    const auto tf = TransferFunction::from_paraview_json_text(
        colormap("0, 0, 0, 0, 1, 1, 1, 1", "", ", \"ColorSpace\": \"Lab\""), "lab");
    for (int i = 0; i < kN; ++i) {
      // L* = 100 u; relative luminance from L*, then the sRGB transfer curve.
      const double L = 100 * u_of(i);
      const double fy = (L + 16) / 116;
      const double Y = fy > 6.0 / 29 ? fy * fy * fy : (L / (24389.0 / 27));
      const double srgb = Y <= 0.0031308 ? 12.92 * Y : 1.055 * std::pow(Y, 1 / 2.4) - 0.055;
      INFO("entry " << i);
      REQUIRE(tf.table[i][0] == Approx(srgb).margin(1e-5));
      REQUIRE(tf.table[i][0] == Approx(tf.table[i][1]).margin(1e-5));
      REQUIRE(tf.table[i][2] == Approx(tf.table[i][1]).margin(1e-5));
    }
    CHECK(tf.table[kN / 2][0] == Approx(0.4663).margin(2e-3));  // L* = 50 is sRGB 119/255
  }
  SECTION("Diverging passes through a neutral grey between saturated hues") {
    const auto tf = TransferFunction::from_paraview_json_text(
        colormap("0, 0.23, 0.30, 0.75, 1, 0.71, 0.016, 0.15", "", ", \"ColorSpace\": \"Diverging\""), "div");
    const auto& a = tf.table[kN / 2 - 1];
    const auto& b = tf.table[kN / 2];
    for (const auto* c : {&a, &b}) {
      CHECK((*c)[0] == Approx((*c)[1]).margin(0.02));
      CHECK((*c)[1] == Approx((*c)[2]).margin(0.02));
      CHECK((*c)[0] > 0.8f);
    }
    // Moreland (2009), table 1: the cool-warm map from (59, 76, 192) to
    // (180, 4, 38) passes (141, 176, 254), (221, 221, 221), (244, 154, 123).
    const auto moreland = TransferFunction::from_paraview_json_text(
        colormap("0, 0.231372549, 0.298039216, 0.752941176, 1023, 0.705882353, 0.015686275, 0.149019608", "",
                 ", \"ColorSpace\": \"Diverging\""),
        "moreland");
    const std::vector<std::pair<int, std::array<double, 3>>> published = {
        {256, {141, 176, 254}}, {511, {221, 221, 221}}, {767, {244, 154, 123}}};
    for (const auto& [entry, rgb] : published)
      for (int c = 0; c < 3; ++c) {
        INFO("entry " << entry << " channel " << c);
        CHECK(moreland.table[entry][c] * 255.0 == Approx(rgb[c]).margin(1.0));
      }
    // The end nodes keep their colours exactly (exact sRGB/Lab round trip).
    CHECK(tf.table[0][0] == Approx(0.23).margin(1e-6));
    CHECK(tf.table[0][2] == Approx(0.75).margin(1e-6));
    CHECK(tf.table[kN - 1][1] == Approx(0.016).margin(1e-6));
  }
  SECTION("Step takes the right node's colour") {
    const auto tf = TransferFunction::from_paraview_json_text(
        colormap("0, 1, 0, 0, 0.5, 0, 1, 0, 1, 0, 0, 1", "", ", \"ColorSpace\": \"Step\""), "step");
    for (int i = 1; i < kN; ++i) {
      const float expected_g = u_of(i) <= 0.5 ? 1.0f : 0.0f;
      REQUIRE(tf.table[i][1] == expected_g);
    }
    CHECK(tf.table[0][0] == 1.0f);
  }
}

TEST_CASE("A repeated position is a step, each side evaluated as VTK does") {
  // Positions 0..1023, so entry i sits at x = i exactly; the step is at 511.
  const auto tf = TransferFunction::from_paraview_json_text(
      colormap("0, 0, 0, 0, 511, 1, 0, 0, 511, 0, 0, 1, 1023, 1, 1, 1",
               "0, 0.1, 0.5, 0, 511, 0.2, 0.5, 0, 511, 0.9, 0.5, 0, 1023, 1, 0.5, 0"),
      "step.json");
  REQUIRE(tf.positions.has_value());
  CHECK(tf.positions->lo == 0.0);
  CHECK(tf.positions->hi == 1023.0);
  for (int i = 0; i < kN; ++i) {
    INFO("entry " << i);
    if (i < 511) {  // black to red, opacity 0.1 to 0.2
      REQUIRE(tf.table[i][0] == Approx(i / 511.0).margin(1e-6));
      REQUIRE(tf.table[i][2] == 0.0f);
      REQUIRE(tf.table[i][3] == Approx(0.1 + 0.1 * i / 511.0).margin(1e-6));
    } else if (i > 511) {  // blue to white, opacity 0.9 to 1
      const double s = (i - 511) / 512.0;
      REQUIRE(tf.table[i][0] == Approx(s).margin(1e-6));
      REQUIRE(tf.table[i][2] == Approx(1.0).margin(1e-6));
      REQUIRE(tf.table[i][3] == Approx(0.9 + 0.1 * s).margin(1e-6));
    }
  }
  // Exactly at the step: the first point's colour (vtkColorTransferFunction)
  // and the second point's opacity (vtkPiecewiseFunction since VTK 9.3).
  CHECK(tf.table[511][0] == 1.0f);
  CHECK(tf.table[511][1] == 0.0f);
  CHECK(tf.table[511][2] == 0.0f);
  CHECK(tf.table[511][3] == Approx(0.9).margin(1e-7));
  CHECK(tf.table[510][3] == Approx(0.1 + 0.1 * 510 / 511.0).margin(1e-6));

  SECTION("a repeat at the first position: its colour is the first, its opacity the second") {
    const auto first = TransferFunction::from_paraview_json_text(
        colormap("0, 1, 0, 0, 0, 0, 1, 0, 1023, 0, 0, 1", "0, 0.3, 0.5, 0, 0, 0.6, 0.5, 0, 1023, 1, 0.5, 0"),
        "first.json");
    CHECK(first.table[0][0] == 1.0f);
    CHECK(first.table[0][1] == 0.0f);
    CHECK(first.table[0][3] == Approx(0.6).margin(1e-7));
    CHECK(first.table[1][1] == Approx(1.0 - 1 / 1023.0).margin(1e-6));  // just above: the green segment
    CHECK(first.table[1][3] == Approx(0.6 + 0.4 / 1023.0).margin(1e-6));
  }
  SECTION("a repeat at the last position: the last point's values from there on") {
    const auto last = TransferFunction::from_paraview_json_text(
        colormap("0, 0, 0, 0, 1023, 1, 0, 0, 1023, 0, 0, 1", "0, 0, 0.5, 0, 1023, 0.4, 0.5, 0, 1023, 0.7, 0.5, 0"),
        "last.json");
    // Colour: x = 1023 ends the first segment (red); opacity takes the second (0.7).
    CHECK(last.table[kN - 1][0] == Approx(1.0).margin(1e-6));
    CHECK(last.table[kN - 1][3] == Approx(0.7).margin(1e-7));
    CHECK(last.table[kN - 2][3] == Approx(0.4 * 1022 / 1023.0).margin(1e-6));
  }
}

TEST_CASE("Bad transfer functions give one-line errors naming the file") {
  const std::string ctx = "my-map.json";
  auto text_error = [&](const std::string& text) {
    return error_of([&] { TransferFunction::from_paraview_json_text(text, ctx); });
  };
  struct Case {
    const char* label;
    std::string text;
    const char* expect;
  };
  const std::string ok_rgb = "0, 0, 0, 0, 1, 1, 1, 1";
  const std::vector<Case> cases = {
      {"malformed JSON", "{\"RGBPoints\": [0, 0, 0, 0,", "malformed JSON"},
      {"not an object", "42", "object"},
      {"empty list", "[]", "empty"},
      {"two unnamed colormaps", "[{\"RGBPoints\": [0, 0, 0, 0, 1, 1, 1, 1]}, 3]",
       "holds 2 colormaps (#1 (unnamed), #2 (unnamed))"},
      {"missing RGBPoints", "{\"Name\": \"x\", \"Points\": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}", "missing RGBPoints"},
      {"RGBPoints not a list", "{\"RGBPoints\": 3}", "RGBPoints"},
      {"RGBPoints arity", colormap("0, 0, 0, 0, 1, 1, 1"), "multiple of 4"},
      {"Points arity", colormap(ok_rgb, "0, 0, 0.5, 0, 1, 1, 0.5"), "Points has 7 numbers"},
      {"one RGB point", colormap("0, 0, 0, 0"), "at least 2"},
      {"one opacity point", colormap(ok_rgb, "0, 0, 0.5, 0"), "at least 2"},
      {"no RGB points", colormap(""), "at least 2"},
      {"decreasing RGB positions", colormap("0, 0, 0, 0, 1, 1, 1, 1, 0.5, 1, 1, 1"), "increase"},
      {"repeated RGB position spanning nothing", colormap("0, 0, 0, 0, 0, 1, 1, 1"), "span no range"},
      {"RGB position three times", colormap("0, 0, 0, 0, 0.5, 1, 1, 1, 0.5, 0, 0, 0, 0.5, 1, 1, 1, 1, 0, 0, 0"),
       "x=0.5 appears three times"},
      {"opacity position three times", colormap(ok_rgb, "0, 0, 0.5, 0, 1, 1, 0.5, 0, 1, 0, 0.5, 0, 1, 1, 0.5, 0"),
       "Points position x=1 appears three times"},
      {"decreasing after a repeat", colormap("0, 0, 0, 0, 0.5, 1, 1, 1, 0.5, 0, 0, 0, 0.4, 1, 1, 1"), "increase"},
      {"decreasing opacity positions", colormap(ok_rgb, "1, 0, 0.5, 0, 0, 1, 0.5, 0"), "increase"},
      {"colour above 1", colormap("0, 0, 0, 0, 1, 1, 1.5, 1"), "colour component 1.5"},
      {"colour below 0", colormap("0, -0.1, 0, 0, 1, 1, 1, 1"), "colour component -0.1"},
      {"alpha above 1", colormap(ok_rgb, "0, 0, 0.5, 0, 1, 1.2, 0.5, 0"), "opacity 1.2"},
      {"alpha below 0", colormap(ok_rgb, "0, -0.5, 0.5, 0, 1, 1, 0.5, 0"), "opacity -0.5"},
      {"midpoint out of range", colormap(ok_rgb, "0, 0, 1.5, 0, 1, 1, 0.5, 0"), "midpoint"},
      {"sharpness out of range", colormap(ok_rgb, "0, 0, 0.5, -1, 1, 1, 0.5, 0"), "sharpness"},
      {"string entry", colormap("0, 0, \"0\", 0, 1, 1, 1, 1"), "RGBPoints[2] is not a number"},
      {"null entry", colormap(ok_rgb, "0, 0, 0.5, 0, 1, null, 0.5, 0"), "Points[5] is not a number"},
      {"bool entry", colormap("0, 0, 0, 0, true, 1, 1, 1"), "RGBPoints[4] is not a number"},
      {"overflowing number", colormap("0, 0, 0, 0, 1e999, 1, 1, 1"), "1e999"},
      {"unknown colour space", colormap(ok_rgb, "", ", \"ColorSpace\": \"XYZ\""), "ColorSpace \"XYZ\""},
  };
  SECTION("bad JSON text") {
    for (const Case& c : cases) {
      INFO(c.label);
      const std::string msg = text_error(c.text);
      INFO(msg);
      CHECK(contains(msg, ctx));
      CHECK(contains(msg, c.expect));
    }
  }

  SECTION("file missing") {
    const std::string path = std::string(TVRAY_TEST_TMP) + "/does-not-exist.json";
    const std::string msg = error_of([&] { TransferFunction::from_paraview_json(path); });
    CHECK(contains(msg, path));
    CHECK(contains(msg, "not found"));
  }
  SECTION("malformed file names the path") {
    const std::string path = tmp_file("broken.json", "{\"RGBPoints\": [0, 0, 0, 0, 1, 1, 1, 1]");
    const std::string msg = error_of([&] { TransferFunction::from_paraview_json(path); });
    CHECK(contains(msg, path));
    CHECK(contains(msg, "malformed JSON"));
  }
  SECTION("unknown preset that is not a file lists the presets") {
    const std::string msg = error_of([] { TransferFunction::load("no-such-map"); });
    CHECK(contains(msg, "no-such-map"));
    for (const std::string& name : TransferFunction::preset_names()) CHECK(contains(msg, name));
    const std::string msg2 = error_of([] { TransferFunction::preset("ct-BONE"); });
    CHECK(contains(msg2, "ct-bone"));
  }
}

TEST_CASE("Categorical and logarithmic colormaps are refused") {
  const std::string rgb = "0, 0, 0, 0, 1, 1, 1, 1";
  SECTION("IndexedColors") {
    const std::string msg = error_of([&] {
      TransferFunction::from_paraview_json_text(
          R"({"Name": "labels", "IndexedColors": [1, 0, 0, 0, 1, 0], "Annotations": ["0", "a", "1", "b"]})",
          "labels.json");
    });
    CHECK(contains(msg, "'labels.json': IndexedColors (a categorical colormap) is not supported"));
    // With RGBPoints too: ParaView uses the indexed lookup whenever the key is there.
    CHECK(contains(error_of([&] {
                     TransferFunction::from_paraview_json_text(colormap(rgb, "", R"(, "IndexedColors": [1, 0, 0])"),
                                                               "both.json");
                   }),
                   "IndexedColors"));
  }
  SECTION("UseLogScale") {
    for (const char* on : {"true", "1"}) {
      INFO(on);
      const std::string msg = error_of([&] {
        TransferFunction::from_paraview_json_text(colormap(rgb, "", std::string(", \"UseLogScale\": ") + on),
                                                  "log.json");
      });
      CHECK(contains(msg, "'log.json': UseLogScale: true (a logarithmic colormap) is not supported"));
    }
    CHECK(contains(error_of([&] {
                     TransferFunction::from_paraview_json_text(colormap(rgb, "", R"(, "UseLogScale": "no")"), "s.json");
                   }),
                   "UseLogScale is not a boolean"));
    for (const char* off : {"false", "0"}) {
      INFO(off);
      const auto tf =
          TransferFunction::from_paraview_json_text(colormap(rgb, "", std::string(", \"UseLogScale\": ") + off), "l");
      CHECK(tf.table == TransferFunction::from_paraview_json_text(colormap(rgb), "plain").table);
    }
  }
}

TEST_CASE("A file of several colormaps needs FILE:NAME") {
  const std::string two = R"([{"Name": "red", "RGBPoints": [0, 1, 0, 0, 1, 1, 0, 0]},
                              {"Name": "blue", "RGBPoints": [0, 0, 0, 1, 1, 0, 0, 1]}])";
  const std::string path = tmp_file("two_maps.json", two);
  SECTION("refused without a name, listing the names") {
    const std::string msg = error_of([&] { TransferFunction::load(path); });
    CHECK(contains(msg, path));
    CHECK(contains(msg, "holds 2 colormaps ('red', 'blue')"));
    CHECK(contains(msg, path + ":NAME"));
  }
  SECTION("FILE:NAME picks by Name") {
    const TransferFunction blue = TransferFunction::load(path + ":blue");
    CHECK(blue.name == "blue");
    CHECK(blue.table[0][2] == 1.0f);
    CHECK(blue.table[0][0] == 0.0f);
    CHECK(TransferFunction::load(path + ":red").table[0][0] == 1.0f);
    CHECK(TransferFunction::from_paraview_json(path, "blue").table == blue.table);
  }
  SECTION("an unknown name lists the names") {
    const std::string msg = error_of([&] { TransferFunction::load(path + ":green"); });
    CHECK(contains(msg, path));
    CHECK(contains(msg, "no colormap named 'green' (names: 'red', 'blue')"));
    CHECK(contains(error_of([&] { TransferFunction::load(path + ":"); }), "no colormap name after the ':'"));
  }
  SECTION("one colormap, in a list or not, needs no name; a wrong one is an error") {
    const std::string one = tmp_file("one_map.json", R"([{"Name": "red", "RGBPoints": [0, 1, 0, 0, 1, 1, 0, 0]}])");
    CHECK(TransferFunction::load(one).name == "red");
    CHECK(TransferFunction::load(one + ":red").name == "red");
    const std::string object = tmp_file("object_map.json", R"({"Name": "red", "RGBPoints": [0, 1, 0, 0, 1, 1, 0, 0]})");
    CHECK(TransferFunction::load(object + ":red").name == "red");
    CHECK(contains(error_of([&] { TransferFunction::load(object + ":blue"); }), "no colormap named 'blue'"));
  }
  SECTION("a path with ':' is taken as given when it exists, else split at the last ':' that leaves a file") {
    const std::string colon_one = tmp_file("a:b.json", R"({"Name": "ab", "RGBPoints": [0, 0, 1, 0, 1, 0, 1, 0]})");
    CHECK(TransferFunction::load(colon_one).name == "ab");
    const std::string colon_two = tmp_file("c:d.json", two);
    CHECK(TransferFunction::load(colon_two + ":blue").name == "blue");
    const std::string msg = error_of([&] { TransferFunction::load(colon_two + ":x:y"); });
    CHECK(contains(msg, "no colormap named 'x:y'"));
  }
}

TEST_CASE("Keys tvray does not use are warnings, not errors") {
  const std::string rgb = "0, 0, 0, 0, 1, 1, 1, 1";
  const auto plain = TransferFunction::from_paraview_json_text(colormap(rgb), "plain");
  CHECK(plain.warnings.empty());
  auto warnings_of = [&](const std::string& extra) {
    const auto tf = TransferFunction::from_paraview_json_text(colormap(rgb, "", extra), "keys.json");
    CHECK(tf.table == plain.table);  // never a change to the picture
    return tf.warnings;
  };
  SECTION("an unknown key, named") {
    const auto w = warnings_of(R"(, "Discretize": 1, "Opacity": 0.5)");
    REQUIRE(w.size() == 2);
    CHECK(w[0] == "transfer function 'keys.json': unknown key \"Discretize\" ignored");
    CHECK(contains(w[1], "\"Opacity\""));
    // The key is the file's text: quoted on one line, as errors are.
    const auto odd = warnings_of(R"(, "bad\nkey": 1)");
    REQUIRE(odd.size() == 1);
    CHECK(odd[0].find('\n') == std::string::npos);
    CHECK(contains(odd[0], "\"bad\\nkey\""));
  }
  SECTION("NanColor and NanOpacity: NaN voxels are transparent") {
    const auto w = warnings_of(R"(, "NanColor": [1, 1, 0], "NanOpacity": 1)");
    REQUIRE(w.size() == 2);
    CHECK(w[0] == "transfer function 'keys.json': NaN voxels are rendered transparent; NanColor is not used");
    CHECK(contains(w[1], "NanOpacity is not used"));
  }
  SECTION("out-of-range colours: a warning only while ParaView would use them") {
    CHECK(warnings_of(R"(, "AboveRangeColor": [1, 0, 0], "UseAboveRangeColor": false, "UseBelowRangeColor": 0)")
              .empty());
    const auto w = warnings_of(R"(, "AboveRangeColor": [1, 0, 0], "UseAboveRangeColor": true)");
    REQUIRE(w.size() == 1);
    CHECK(contains(w[0], "UseAboveRangeColor is ignored: values above the range take the last colour"));
  }
  SECTION("ParaView's metadata and tvray's own keys are silent") {
    CHECK(warnings_of(R"(, "Creator": "me", "Source": "x", "License": "CC0", "Groups": ["Default"],)"
                      R"( "DefaultMap": true, "Annotations": [], "ShowIndexedColorActiveValues": 0,)"
                      R"( "ColorSpace": "RGB", "UseLogScale": false, "PositionUnits": "data", "Units": "HU",)"
                      R"( "Shade": false, "Ambient": 0, "Diffuse": 1, "Specular": 0, "SpecularPower": 10)")
              .empty());
  }
  SECTION("a ParaView export warns of NanColor alone") {
    // As ParaView 5.x exports "Cool to Warm" (shortened).
    const std::string exported =
        R"([{"ColorSpace": "Diverging", "Creator": "Pure Matplotlib", "Name": "Cool to Warm", "NanColor": [1, 1, 0],)"
        R"( "RGBPoints": [1200, 0.23, 0.299, 0.754, 1600, 0.706, 0.016, 0.15],)"
        R"( "Points": [1200, 0, 0.5, 0, 1600, 1, 0.5, 0]}])";
    const auto tf = TransferFunction::from_paraview_json_text(exported, "export.json");
    REQUIRE(tf.warnings.size() == 1);
    CHECK(contains(tf.warnings[0], "NanColor"));
    REQUIRE(tf.positions.has_value());
    CHECK(tf.positions->lo == 1200.0);
  }
}

TEST_CASE("Presets: sane tables") {
  const auto names = TransferFunction::preset_names();
  const std::set<std::string> expected = {"grayscale", "ct-bone", "ct-skin",   "cool-warm",       "viridis",
                                          "blobs",     "ocean",   "lambda2",   "supernova",       "rayleigh-taylor",
                                          "flower"};
  CHECK(std::set<std::string>(names.begin(), names.end()) == expected);
  CHECK(names.size() == expected.size());

  for (const std::string& name : names) {
    INFO(name);
    const TransferFunction tf = TransferFunction::preset(name);
    CHECK(tf.name == name);
    REQUIRE(tf.table.size() == size_t(kN));
    for (const auto& e : tf.table)
      for (float v : e) REQUIRE((std::isfinite(v) && v >= 0.0f && v <= 1.0f));
    // Every preset, grayscale included (its opacity ramp starts at 0), is
    // transparent at the bottom of the range so empty space stays empty.
    CHECK(tf.table[0][3] == 0.0f);
    CHECK(tf.max_alpha(0.0f, 1.0f) > 0.2f);
    // load() finds presets by name.
    CHECK(TransferFunction::load(name).table == tf.table);
  }
}

TEST_CASE("Presets: monotone where they should be") {
  auto nondecreasing = [](const TransferFunction& tf, int channel, int from = 0) {
    for (int i = from + 1; i < kN; ++i)
      if (tf.table[i][channel] < tf.table[i - 1][channel]) return false;
    return true;
  };
  const auto gray = TransferFunction::preset("grayscale");
  for (int c = 0; c < 4; ++c) CHECK(nondecreasing(gray, c));
  for (int i = 0; i < kN; ++i) {
    REQUIRE(gray.table[i][0] == Approx(u_of(i)).margin(1e-6));
    REQUIRE(gray.table[i][3] == Approx(u_of(i)).margin(1e-6));
  }
  // Opacity rises with density for the CT, blob and ocean presets, and the
  // bone preset also brightens monotonically.
  for (const char* name : {"ct-bone", "ct-skin", "blobs", "ocean"}) {
    INFO(name);
    CHECK(nondecreasing(TransferFunction::preset(name), 3));
  }
  const auto bone = TransferFunction::preset("ct-bone");
  for (int c = 0; c < 3; ++c) CHECK(nondecreasing(bone, c));
  // Viridis and the ramp-opacity maps.
  const auto viridis = TransferFunction::preset("viridis");
  for (int i = 1; i < kN; ++i) REQUIRE(luma(viridis.table[i]) >= luma(viridis.table[i - 1]));
  for (const char* name : {"viridis", "cool-warm"}) {
    INFO(name);
    const auto tf = TransferFunction::preset(name);
    for (int i = 0; i < kN; ++i) REQUIRE(tf.table[i][3] == Approx(u_of(i)).margin(1e-6));
  }
}

TEST_CASE("Presets: the intended looks") {
  SECTION("ct-bone") {
    const auto tf = TransferFunction::preset("ct-bone");
    CHECK(tf.table[entry_for_hu(-1000)][3] == 0.0f);  // air
    CHECK(tf.table[entry_for_hu(0)][3] == 0.0f);      // soft tissue hidden
    CHECK(tf.max_alpha(0.0f, float((1024 + 100) / 4095.0) - 1e-3f) == 0.0f);
    const auto& bone = tf.table[entry_for_hu(1000)];
    CHECK(bone[3] > 0.9f);
    for (int c = 0; c < 3; ++c) CHECK(bone[c] > 0.9f);
    CHECK(tf.table[entry_for_hu(300)][3] > 0.7f);
  }
  SECTION("ct-skin") {
    const auto tf = TransferFunction::preset("ct-skin");
    CHECK(tf.table[entry_for_hu(-1000)][3] == 0.0f);
    for (double hu : {-500.0, -200.0, 0.0, 100.0}) {
      INFO("HU " << hu);
      const auto& skin = tf.table[entry_for_hu(hu)];
      CHECK(skin[3] > 0.05f);
      CHECK(skin[3] < 0.5f);
      CHECK(skin[0] > skin[1]);  // orange-pink: red > green > blue
      CHECK(skin[1] > skin[2]);
    }
    const auto& bone = tf.table[entry_for_hu(1000)];
    CHECK(bone[3] > 0.9f);
    for (int c = 0; c < 3; ++c) CHECK(bone[c] > 0.9f);
  }
  SECTION("cool-warm matches ParaView's end and middle colours") {
    const auto tf = TransferFunction::preset("cool-warm");
    CHECK(tf.table[0][0] == Approx(0.23137254902).margin(1e-6));
    CHECK(tf.table[0][1] == Approx(0.298039215686).margin(1e-6));
    CHECK(tf.table[0][2] == Approx(0.752941176471).margin(1e-6));
    CHECK(tf.table[kN - 1][0] == Approx(0.705882352941).margin(1e-6));
    CHECK(tf.table[kN - 1][2] == Approx(0.149019607843).margin(1e-6));
    for (int c = 0; c < 3; ++c) CHECK(tf.table[kN / 2][c] == Approx(0.865).margin(0.01));
    // Blue side is blue, red side red.
    CHECK(tf.table[kN / 4][2] > tf.table[kN / 4][0]);
    CHECK(tf.table[3 * kN / 4][0] > tf.table[3 * kN / 4][2]);
  }
  SECTION("blobs") {
    const auto tf = TransferFunction::preset("blobs");
    for (int i = 0; i < kN; ++i) {
      if (u_of(i) <= 0.15)
        REQUIRE(tf.table[i][3] == 0.0f);
      else
        REQUIRE(tf.table[i][3] > 0.0f);
      REQUIRE(tf.table[i][0] >= tf.table[i][1]);  // warm
      REQUIRE(tf.table[i][1] >= tf.table[i][2]);
    }
    CHECK(tf.max_alpha(0.0f, 0.14f) == 0.0f);
  }
  SECTION("ocean") {
    const auto tf = TransferFunction::preset("ocean");
    CHECK(tf.table[0][3] == 0.0f);
    CHECK(tf.table[1][3] == 0.0f);
    const float mid = tf.table[kN / 2][3];
    CHECK(mid > 0.1f);
    CHECK(mid < 0.7f);
    CHECK(tf.table[kN / 10][2] > tf.table[kN / 10][0]);          // blue low
    CHECK(tf.table[kN - 1][0] > tf.table[kN - 1][2]);            // red high
  }
}

TEST_CASE("data/tf files load and equal the built-in presets") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(TVRAY_SOURCE_KERNEL_DIR "/../data/tf");
  REQUIRE(fs::is_directory(dir));
  for (const std::string& name : TransferFunction::preset_names()) {
    INFO(name);
    const fs::path file = dir / (name + ".json");
    REQUIRE(fs::exists(file));
    const TransferFunction from_file = TransferFunction::load(file.string());
    const TransferFunction built_in = TransferFunction::preset(name);
    CHECK(from_file.name == name);
    CHECK(from_file.positions.has_value() == built_in.positions.has_value());
    if (from_file.positions && built_in.positions) {
      CHECK(from_file.positions->lo == built_in.positions->lo);
      CHECK(from_file.positions->hi == built_in.positions->hi);
    }
    CHECK(from_file.units == built_in.units);
    CHECK(from_file.warnings.empty());
    REQUIRE(from_file.table.size() == built_in.table.size());
    for (size_t i = 0; i < built_in.table.size(); ++i)
      for (int c = 0; c < 4; ++c) REQUIRE(from_file.table[i][c] == Approx(built_in.table[i][c]).margin(1e-6));
  }
  // And no stray files: every data/tf file is a preset.
  const auto names = TransferFunction::preset_names();
  for (const auto& entry : fs::directory_iterator(dir)) {
    INFO(entry.path().string());
    CHECK(entry.path().extension() == ".json");
    CHECK(std::find(names.begin(), names.end(), entry.path().stem().string()) != names.end());
  }
}

TEST_CASE("Positions in data units are kept; normalized ones are not") {
  // A ParaView export over a narrow data span: 1200..1600.
  const std::string rgb = "1200, 0, 0, 0, 1400, 1, 0, 0, 1600, 1, 1, 1";
  const std::string pts = "1250, 0, 0.5, 0, 1600, 0.8, 0.5, 0";
  SECTION("data units by default: the span is recorded exactly, the table is over it") {
    const TransferFunction tf = TransferFunction::from_paraview_json_text(colormap(rgb, pts), "narrow.json");
    REQUIRE(tf.positions.has_value());
    CHECK(tf.positions->lo == 1200.0);
    CHECK(tf.positions->hi == 1600.0);
    CHECK(tf.units.empty());
    // Entry i is the data value 1200 + 400 u: opacity 0 up to 1250, then linear.
    for (int i = 0; i < kN; ++i) {
      const double x = 1200 + 400 * u_of(i);
      INFO("entry " << i);
      REQUIRE(tf.table[i][3] == Approx(lerp_nodes({{1250, 0.0}, {1600, 0.8}}, x)).margin(1e-6));
      REQUIRE(tf.table[i][0] == Approx(lerp_nodes({{1200, 0.0}, {1400, 1.0}}, x)).margin(1e-6));
    }
  }
  SECTION("\"PositionUnits\": \"data\" says the same, \"Units\" names the unit") {
    const TransferFunction tf = TransferFunction::from_paraview_json_text(
        colormap(rgb, pts, R"(, "PositionUnits": "data", "Units": "HU")"), "hu.json");
    REQUIRE(tf.positions.has_value());
    CHECK(tf.positions->lo == 1200.0);
    CHECK(tf.positions->hi == 1600.0);
    CHECK(tf.units == "HU");
    CHECK(tf.table == TransferFunction::from_paraview_json_text(colormap(rgb, pts), "plain").table);
  }
  SECTION("\"PositionUnits\": \"normalized\": no positions, the same table") {
    const TransferFunction tf = TransferFunction::from_paraview_json_text(
        colormap(rgb, pts, R"(, "PositionUnits": "normalized")"), "normalized.json");
    CHECK_FALSE(tf.positions.has_value());
    CHECK(tf.units.empty());
    CHECK(tf.table == TransferFunction::from_paraview_json_text(colormap(rgb, pts), "plain").table);
  }
  SECTION("bad PositionUnits or Units: one-line errors naming the file and key") {
    for (const std::string& extra :
         {std::string(R"(, "PositionUnits": "normalised")"), std::string(R"(, "PositionUnits": 1)"),
          std::string(R"(, "Units": 3)"), std::string(R"(, "PositionUnits": "normalized", "Units": "HU")")}) {
      INFO(extra);
      const std::string msg =
          error_of([&] { TransferFunction::from_paraview_json_text(colormap(rgb, pts, extra), "units.json"); });
      CHECK(contains(msg, "units.json"));
      CHECK(contains(msg, extra.find("\"Units\"") != std::string::npos ? "Units" : "PositionUnits"));
    }
  }
}

TEST_CASE("The CT presets are in Hounsfield units with the table they had over 0..4095") {
  // The former definitions: stored values HU+1024 over 0..4095.
  const std::string old_bone = colormap(
      "0, 0.55, 0.25, 0.15, 1124, 0.8, 0.55, 0.4, 1324, 0.92, 0.85, 0.72, 1724, 1, 0.98, 0.94, 4095, 1, 1, 1",
      "0, 0, 0.5, 0, 1124, 0, 0.5, 0, 1324, 0.8, 0.5, 0, 1724, 0.95, 0.5, 0, 4095, 1, 0.5, 0");
  const std::string old_skin = colormap(
      "0, 0.9, 0.55, 0.4, 424, 0.9, 0.55, 0.4, 1124, 0.95, 0.62, 0.5, 1324, 0.98, 0.92, 0.85, "
      "1724, 1, 0.98, 0.95, 4095, 1, 1, 1",
      "0, 0, 0.5, 0, 324, 0, 0.5, 0, 524, 0.12, 0.5, 0, 1124, 0.18, 0.5, 0, 1324, 0.85, 0.5, 0, "
      "1724, 0.95, 0.5, 0, 4095, 1, 0.5, 0");
  const std::vector<std::pair<std::string, std::string>> old_definitions = {{"ct-bone", old_bone},
                                                                            {"ct-skin", old_skin}};
  for (const auto& [name, old_text] : old_definitions) {
    INFO(name);
    const TransferFunction tf = TransferFunction::preset(name);
    REQUIRE(tf.positions.has_value());
    CHECK(tf.positions->lo == -1024.0);
    CHECK(tf.positions->hi == 3071.0);
    CHECK(tf.units == "HU");
    const TransferFunction old = TransferFunction::from_paraview_json_text(old_text, name + " (0..4095)");
    REQUIRE(old.table.size() == tf.table.size());
    for (size_t i = 0; i < tf.table.size(); ++i)
      for (int c = 0; c < 4; ++c) REQUIRE(tf.table[i][c] == old.table[i][c]);
  }
  // The generic presets stay normalised.
  for (const std::string& name : TransferFunction::preset_names()) {
    if (name.rfind("ct-", 0) == 0) continue;
    INFO(name);
    CHECK_FALSE(TransferFunction::preset(name).positions.has_value());
    CHECK(TransferFunction::preset(name).units.empty());
  }
}

TEST_CASE("max_alpha is the largest alpha among the entries a linear lookup weights") {
  // A random table makes any missed entry visible.
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  TransferFunction tf;
  tf.name = "random";
  tf.table.resize(kN);
  for (auto& e : tf.table) e = {unit(rng), unit(rng), unit(rng), unit(rng) < 0.7f ? 0.0f : unit(rng)};
  const float* table = tf.table.front().data();

  // Brute force: scan u densely (step far below one table cell) and record
  // every entry the kernel's lookup gives a non-zero weight (the upper entry
  // has weight x - floor(x)), plus the value it returns.
  auto brute = [&](float u0, float u1, float* max_lookup) {
    float best = 0.0f;
    *max_lookup = 0.0f;
    auto visit = [&](float u) {
      const float x = std::fmin(std::fmax(u, 0.0f), 1.0f) * float(kN - 1);
      const int i0 = int(std::floor(x));
      const int i1 = i0 + 1 < kN ? i0 + 1 : kN - 1;
      best = std::max({best, tf.table[i0][3], x > float(i0) ? tf.table[i1][3] : 0.0f});
      *max_lookup = std::max(*max_lookup, float(tvray::f32::tvray_tf_lookup(table, kN, u).a));
    };
    const int steps = 20 * kN;
    for (int k = 0; k <= steps; ++k) visit(std::min(u0 + (u1 - u0) * float(k) / float(steps), u1));
    visit(u0);
    visit(u1);
    return best;
  };

  std::uniform_real_distribution<float> wide(-0.2f, 1.2f);
  for (int trial = 0; trial < 300; ++trial) {
    float u0 = wide(rng), u1 = wide(rng);
    if (trial % 3 == 0) u1 = u0 + 0.003f * unit(rng);  // short intervals, the common case
    if (trial % 10 == 1) u1 = u0;                      // a single value
    if (u0 > u1) std::swap(u0, u1);
    float max_lookup = 0;
    const float expected = brute(u0, u1, &max_lookup);
    INFO("u0 " << u0 << " u1 " << u1);
    REQUIRE(tf.max_alpha(u0, u1) == expected);
    REQUIRE(tf.max_alpha(u0, u1) >= max_lookup);
    REQUIRE(tf.max_alpha(u1, u0) == expected);  // order does not matter
  }
  // Exactly on table entries: u = i/(N-1) weights entry i alone where the
  // float position is exactly i.
  for (int i : {0, 1, 511, kN - 2, kN - 1}) {
    const float u = float(i) / float(kN - 1);
    float max_lookup = 0;
    REQUIRE(tf.max_alpha(u, u) == brute(u, u, &max_lookup));
  }
  // Out of range clamps; NaN is conservative.
  CHECK(tf.max_alpha(-5.0f, -1.0f) == tf.table[0][3]);
  CHECK(tf.max_alpha(2.0f, 3.0f) == tf.table[kN - 1][3]);
  float all = 0;
  for (const auto& e : tf.table) all = std::max(all, e[3]);
  CHECK(tf.max_alpha(std::nanf(""), 0.5f) == all);
}

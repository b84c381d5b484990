// The value histogram (--range P%:Q%, tvray info): device counts against the
// host's for every voxel type, percentiles against sorted values (exact
// integer bins) and the bin-edge rule (float and wide integer bins), a
// multi-step series, and the command line.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "device_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/volume/histogram_bins.hpp"
#include "tvray/volume/value_histogram.hpp"
#include "tvray/volume/volume.hpp"

using namespace tvray;
namespace fs = std::filesystem;

namespace {

const double kPercentiles[] = {0, 0.5, 1, 5, 25, 50, 75, 95, 99, 99.5, 100};

// An odd size, so no work-group divides it evenly.
const Dims kDims{37, 29, 17};

// A volume of `type` with values drawn from [lo, hi], about a third of its
// voxels at `background` (below lo) and, for float, some NaN and -Inf.
Volume make_volume(VoxelType type, double background, double lo, double hi, uint32_t seed, Dims dims = kDims) {
  Volume v;
  v.dims = dims;
  v.type = type;
  v.source = "test volume";
  v.bytes.resize(dims.count() * voxel_size(type));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  for (uint64_t i = 0; i < dims.count(); ++i) {
    const double u = unit(rng);
    // Skewed towards lo, as CT and microscopy data are.
    double value = u < 0.33 ? background : lo + (hi - lo) * std::pow(unit(rng), 2.0);
    if (type == VoxelType::Float32) {
      float f = float(value);
      if (u > 0.97) f = std::numeric_limits<float>::quiet_NaN(), ++v.nonfinite_count;
      if (u > 0.995) f = -std::numeric_limits<float>::infinity();  // as a generator might leave it
      std::memcpy(&v.bytes[i * 4], &f, 4);
    } else if (type == VoxelType::UInt8) {
      v.bytes[i] = uint8_t(std::lround(value));
    } else if (type == VoxelType::UInt16) {
      const uint16_t s = uint16_t(std::lround(value));
      std::memcpy(&v.bytes[i * 2], &s, 2);
    } else {
      const int16_t s = int16_t(std::lround(value));
      std::memcpy(&v.bytes[i * 2], &s, 2);
    }
  }
  return v;
}

// The non-background values, sorted: finite and above the minimum.
std::vector<double> sorted_values(const std::vector<Volume>& steps, double background) {
  std::vector<double> values;
  for (const Volume& s : steps)
    for (uint64_t i = 0; i < s.dims.count(); ++i) {
      const double v = s.value(i);
      if (std::isfinite(v) && v != background) values.push_back(v);
    }
  std::sort(values.begin(), values.end());
  return values;
}

// The nearest-rank percentile the histogram documents.
double nearest_rank(const std::vector<double>& sorted, double p) {
  const uint64_t rank = std::max<uint64_t>(1, uint64_t(std::ceil(p * double(sorted.size()) / 100.0)));
  return sorted.at(size_t(rank - 1));
}

struct TypeCase {
  VoxelType type;
  double background, lo, hi;
  bool exact;
};
const TypeCase kCases[] = {
    {VoxelType::UInt8, 0, 1, 255, true},
    {VoxelType::UInt16, 0, 100, 4095, true},      // 12-bit CT: one bin per value
    {VoxelType::UInt16, 3, 10, 60000, false},     // wider than the bins: bins of 15 values
    {VoxelType::Int16, -1024, -1000, 3000, true}, // CT in Hounsfield units, air as padding
    {VoxelType::Int16, -32768, -30000, 32767, false},
    {VoxelType::Float32, -1.5, -1.0, 7.25, false},
};

}  // namespace

TEST_CASE("the device histogram counts every voxel in the host's slot", "[histogram][device]") {
  for (const TypeCase& c : kCases) {
    INFO(voxel_type_name(c.type) << " " << c.lo << ".." << c.hi);
    const Volume vol = make_volume(c.type, c.background, c.lo, c.hi, 7);
    const ValueRange range = vol.finite_range();
    CHECK(range.lo == c.background);
    const HistogramBins bins = HistogramBins::for_range(c.type, range);
    CHECK(bins.exact() == c.exact);
    CHECK(bins.count <= kDefaultHistogramBins);
    ValueHistogram on_device(bins), on_host(bins);
    on_device.add_on_device(device(), vol);
    on_host.add_on_host(vol);
    CHECK(on_device.counts() == on_host.counts());
    CHECK(on_device.background_count() == on_host.background_count());
    CHECK(on_device.nonfinite_count() == on_host.nonfinite_count());
    // And the host's slots are the plain counts.
    uint64_t background = 0, nonfinite = 0;
    for (uint64_t i = 0; i < vol.dims.count(); ++i) {
      const double v = vol.value(i);
      background += v == c.background;
      nonfinite += !std::isfinite(v);
    }
    CHECK(on_host.background_count() == background);
    CHECK(on_host.nonfinite_count() == nonfinite);
    CHECK(on_host.nonfinite_count() == vol.nonfinite_count);
    CHECK(on_host.voxel_count() == vol.dims.count());
    CHECK(on_host.value_count() == sorted_values({vol}, c.background).size());
  }
}

TEST_CASE("percentiles of exact integer bins are the sorted values' order statistics", "[histogram]") {
  for (const TypeCase& c : kCases) {
    if (!c.exact) continue;
    INFO(voxel_type_name(c.type) << " " << c.lo << ".." << c.hi);
    const Volume vol = make_volume(c.type, c.background, c.lo, c.hi, 11);
    ValueHistogram h(HistogramBins::for_range(c.type, vol.finite_range()));
    h.add_on_device(device(), vol);
    const std::vector<double> sorted = sorted_values({vol}, c.background);
    for (double p : kPercentiles) {
      INFO("p " << p);
      const ValueRange r = h.percentile(p);
      CHECK(r.lo == nearest_rank(sorted, p));
      CHECK(r.hi == r.lo);
    }
    const ValueRange r = h.percentile_range(1, 99);
    CHECK(r.lo == nearest_rank(sorted, 1));
    CHECK(r.hi == nearest_rank(sorted, 99));
  }
}

TEST_CASE("percentiles of wider bins are their bin's edges and hold the true value", "[histogram]") {
  for (const TypeCase& c : kCases) {
    if (c.exact) continue;
    INFO(voxel_type_name(c.type) << " " << c.lo << ".." << c.hi);
    const Volume vol = make_volume(c.type, c.background, c.lo, c.hi, 13);
    const HistogramBins bins = HistogramBins::for_range(c.type, vol.finite_range());
    ValueHistogram h(bins);
    h.add_on_device(device(), vol);
    const std::vector<double> sorted = sorted_values({vol}, c.background);
    // Float bins hold their value to within float rounding of an edge.
    const double slack = c.type == VoxelType::Float32 ? 1e-6 * (bins.range.hi - bins.range.lo) : 0;
    for (double p : kPercentiles) {
      INFO("p " << p);
      const double truth = nearest_rank(sorted, p);
      const ValueRange r = h.percentile(p);
      const ValueRange expected = bins.interval(bins.slot(truth));
      CHECK(r.lo == expected.lo);
      CHECK(r.hi == expected.hi);
      CHECK(r.lo <= r.hi);
      CHECK(r.lo <= truth + slack);
      CHECK(truth <= r.hi + slack);
    }
    // The conservative range: the low percentile's lower edge, the high one's upper edge.
    const ValueRange r = h.percentile_range(1, 99);
    CHECK(r.lo == h.percentile(1).lo);
    CHECK(r.hi == h.percentile(99).hi);
    CHECK(r.lo >= bins.range.lo);
    CHECK(r.hi <= bins.range.hi);
  }
}

TEST_CASE("a series' histogram counts every step over the series' bins", "[histogram][device]") {
  for (VoxelType type : {VoxelType::UInt8, VoxelType::Float32}) {
    INFO(voxel_type_name(type));
    // The series' minimum is the last step's background; the first step's
    // lowest value (20) is data there.
    std::vector<Volume> steps = {make_volume(type, 20, 30, 200, 1), make_volume(type, 25, 40, 250, 2),
                                 make_volume(type, 10, 35, 220, 3)};
    const std::string path = tvray::test::tmp(std::string("series_") + voxel_type_name(type) + ".raw");
    write_raw_with_sidecar(steps, path);
    SeriesSpec spec;
    spec.path = path;
    const VolumeSeries series = VolumeSeries::open(spec);
    REQUIRE(series.step_count() == 3);
    const ValueRange range = series.scan_range();
    CHECK(range.lo == 10);
    const ValueHistogram h = series_histogram(device(), series, range);
    ValueHistogram expected(HistogramBins::for_range(type, range));
    for (const Volume& s : steps) expected.add_on_host(s);
    CHECK(h.counts() == expected.counts());
    CHECK(h.background_count() == expected.background_count());
    CHECK(h.nonfinite_count() == expected.nonfinite_count());
    CHECK(h.background() == 10);
    const std::vector<double> sorted = sorted_values(steps, 10);
    CHECK(h.value_count() == sorted.size());
    CHECK(sorted.front() == 20);  // the first step's background counts as a value
    if (type == VoxelType::UInt8) {
      CHECK(h.percentile(0).lo == 20);
      CHECK(h.percentile(50).lo == nearest_rank(sorted, 50));
      CHECK(h.percentile(99.5).hi == nearest_rank(sorted, 99.5));
    }
  }
}

TEST_CASE("a volume of background alone has the background as every percentile", "[histogram]") {
  Volume v = make_volume(VoxelType::Float32, 5, 5, 5, 3);  // 5 and NaN only
  ValueHistogram h(HistogramBins::for_range(v.type, v.finite_range()));
  h.add_on_host(v);
  CHECK(h.value_count() == 0);
  CHECK(h.percentile(1).lo == 5);
  CHECK(h.percentile(99).hi == 5);

  Volume nan = make_volume(VoxelType::Float32, 0, 0, 0, 4);
  const float q = std::numeric_limits<float>::quiet_NaN();
  for (uint64_t i = 0; i < nan.dims.count(); ++i) std::memcpy(&nan.bytes[i * 4], &q, 4);
  ValueHistogram none(HistogramBins::for_range(nan.type, ValueRange{0, 0}));
  none.add_on_device(device(), nan);
  CHECK(none.nonfinite_count() == nan.dims.count());
  CHECK_THROWS_AS(none.percentile(50), Error);
}

namespace {

// A uint8 and a float32 volume with a background, on disk for the CLI.
std::string cli_volume(VoxelType type) {
  const std::string path = tvray::test::tmp(std::string("cli_") + voxel_type_name(type) + ".raw");
  write_raw_with_sidecar({make_volume(type, 0, 10, 240, 5, Dims{24, 20, 16})}, path);
  return path;
}

nlohmann::json first_record(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  INFO(path);
  REQUIRE(std::getline(in, line));
  return nlohmann::json::parse(line);
}

}  // namespace

TEST_CASE("render --range P%:Q% takes the percentiles tvray info reports", "[histogram][cli]") {
  using tvray::test::run_tvray;
  for (VoxelType type : {VoxelType::UInt8, VoxelType::Float32}) {
    INFO(voxel_type_name(type));
    const std::string vol = cli_volume(type);
    const tvray::test::Run info = run_tvray("info " + vol + " --json");
    INFO(info.err);
    REQUIRE(info.status == 0);
    const nlohmann::json summary = nlohmann::json::parse(info.out)["value_histogram"];
    CHECK(summary["background"]["value"] == 0);
    CHECK(summary["background"]["fraction"].get<double>() > 0.2);
    // At most 32 bars of whole bins, counting every non-background value.
    CHECK(summary["histogram"].size() <= 32);
    CHECK(summary["histogram"].size() >= 16);
    uint64_t counted = 0;
    for (const auto& bar : summary["histogram"]) counted += bar["count"].get<uint64_t>();
    CHECK(counted == summary["values"].get<uint64_t>());
    CHECK(summary["exact_bins"] == (type == VoxelType::UInt8));
    double p1 = 0, p99 = 0;
    for (const auto& p : summary["percentiles"]) {
      if (p["p"] == 1) p1 = p["lo"].get<double>();
      if (p["p"] == 99) p99 = p["hi"].get<double>();
    }
    REQUIRE(p99 > p1);

    const std::string dir = tvray::test::tmp(std::string("range_") + voxel_type_name(type));
    fs::remove_all(dir);
    const tvray::test::Run r =
        run_tvray("render " + vol + " --range 1%:99% --size 16x16 --out " + dir + "/frame.raw --no-progress");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const nlohmann::json rec = first_record(dir + "/stats.jsonl");
    CHECK(rec["range"][0].get<double>() == p1);
    CHECK(rec["range"][1].get<double>() == p99);

    // The plain output has the summary on one line.
    const tvray::test::Run text = run_tvray("info " + vol);
    REQUIRE(text.status == 0);
    CHECK_THAT(text.out, Catch::Contains("non-background values") && Catch::Contains(" p99.5 "));
  }
}

TEST_CASE("bad --range percentiles get one line naming --range", "[histogram][cli][bad-input]") {
  const std::string vol = cli_volume(VoxelType::UInt8);
  for (const char* bad : {"5%:1%", "101%", "1%:", "a%:b%", "1%:101%", "-1%:5%", "1%:99", "nan%:5%"}) {
    INFO(bad);
    const std::string dir = tvray::test::tmp("bad_range");
    fs::remove_all(dir);
    tvray::test::require_one_line_error(
        tvray::test::run_tvray("render " + vol + " --range '" + std::string(bad) + "' --size 8x8 --out " + dir +
                               "/f.raw --no-progress"),
        "--range");
  }
  tvray::test::require_one_line_error(tvray::test::run_tvray("quality " + vol + " --range 5%:1%"), "--range");
}

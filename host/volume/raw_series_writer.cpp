// The raw + JSON sidecar writer (tvray/volume/raw_series_writer.hpp) and
// write_raw_with_sidecar (tvray/volume/volume.hpp), which writes through it, so the
// two can never write different files.
#include "tvray/volume/raw_series_writer.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "host/volume/format.hpp"
#include "tvray/base/error.hpp"

namespace tvray {
namespace {

// "" if step `index` has the dims and type of step 0, else why not.
std::string layout_mismatch(const std::string& raw_path, size_t index, const Volume& v, const Dims& dims,
                            VoxelType type) {
  if (v.dims == dims && v.type == type) return "";
  return raw_path + ": step " + std::to_string(index) + " is " + to_string(v.dims) + " " + voxel_type_name(v.type) +
         " but step 0 is " + to_string(dims) + " " + voxel_type_name(type);
}

void check_extra_keys(const std::string& raw_path, const nlohmann::json& extra) {
  if (!extra.is_null() && !extra.is_object()) throw Error(raw_path + ": extra sidecar keys must be a JSON object");
}

}  // namespace

struct RawSeriesWriter::Impl {
  std::string raw_path, json_path, raw_tmp, json_tmp;
  int steps = 0, written = 0;
  nlohmann::json extra;
  std::FILE* file = nullptr;
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  detail::RangeAcc range;
  bool finished = false;

  void cleanup() {
    if (file) std::fclose(file);
    file = nullptr;
    std::remove(raw_tmp.c_str());
    std::remove(json_tmp.c_str());
  }
  [[noreturn]] void fail(const std::string& msg) {
    cleanup();
    throw Error(msg);
  }
};

RawSeriesWriter::RawSeriesWriter(const std::string& raw_path, int steps, const nlohmann::json& extra)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.raw_path = raw_path;
  m.json_path = detail::sidecar_path_for(raw_path);
  if (m.json_path == raw_path) throw Error(raw_path + ": the raw file must not end in .json");
  if (steps < 1) throw Error(raw_path + ": no volumes to write");
  check_extra_keys(raw_path, extra);
  m.raw_tmp = raw_path + ".tmp";
  m.json_tmp = m.json_path + ".tmp";
  m.steps = steps;
  m.extra = extra;
  m.file = std::fopen(m.raw_tmp.c_str(), "wb");
  if (!m.file) throw Error(m.raw_tmp + ": cannot create (" + std::strerror(errno) + ")");
}

RawSeriesWriter::~RawSeriesWriter() {
  if (!impl_->finished) impl_->cleanup();
}

void RawSeriesWriter::append(const Volume& v) {
  Impl& m = *impl_;
  if (m.finished || !m.file) throw Error(m.raw_path + ": append after finish");
  if (m.written >= m.steps) m.fail(m.raw_path + ": more than the " + std::to_string(m.steps) + " announced steps");
  if (m.written == 0) {
    if (v.dims.x == 0 || v.dims.y == 0 || v.dims.z == 0) m.fail(m.raw_path + ": empty dims " + to_string(v.dims));
    m.dims = v.dims;
    m.type = v.type;
    m.spacing = v.spacing;
  } else if (std::string why = layout_mismatch(m.raw_path, size_t(m.written), v, m.dims, m.type); !why.empty()) {
    m.fail(why);
  }
  const uint64_t step_bytes = m.dims.count() * voxel_size(m.type);
  if (v.bytes.size() != step_bytes)
    m.fail(m.raw_path + ": step " + std::to_string(m.written) + " holds " + std::to_string(v.bytes.size()) +
           " bytes, its dims need " + std::to_string(step_bytes));
  m.range.add(v.bytes.data(), v.dims.count(), v.type);
  const uint8_t* data = v.bytes.data();
  std::vector<uint8_t> swapped;
  const size_t vs = voxel_size(v.type);
  if (detail::kHostBigEndian && vs > 1) {  // files are little endian
    swapped = v.bytes;
    detail::byte_swap(swapped.data(), v.dims.count(), vs);
    data = swapped.data();
  }
  if (std::fwrite(data, 1, v.bytes.size(), m.file) != v.bytes.size())
    m.fail(m.raw_tmp + ": write failed (" + std::strerror(errno) + ")");
  ++m.written;
}

void RawSeriesWriter::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  if (m.written != m.steps)
    m.fail(m.raw_path + ": " + std::to_string(m.written) + " of " + std::to_string(m.steps) + " steps written");
  const int rc = std::fclose(m.file);
  m.file = nullptr;
  if (rc != 0) m.fail(m.raw_tmp + ": write failed (" + std::strerror(errno) + ")");
  const uint64_t step_bytes = m.dims.count() * voxel_size(m.type);
  const size_t steps = size_t(m.steps);
  const ValueRange r = m.range.result();  // {0,0}: nothing finite
  nlohmann::json j = {
      {"file", std::filesystem::path(m.raw_path).filename().string()},
      {"dims", {m.dims.x, m.dims.y, m.dims.z}},
      {"dtype", voxel_type_name(m.type)},
      {"endianness", "little"},
      {"layout", steps > 1 ? "x fastest, then y, then z, then t (volumes back to back)" : "x fastest, then y, then z"},
      {"spacing", {m.spacing[0], m.spacing[1], m.spacing[2]}},
      {"time_steps", steps},
      {"bytes", step_bytes * steps},
      {"value_range", {r.lo, r.hi}},
  };
  if (m.extra.is_object())
    for (const auto& item : m.extra.items()) {
      if (j.contains(item.key())) m.fail(m.raw_path + ": extra sidecar key '" + item.key() + "' would replace the writer's own");
      j[item.key()] = item.value();
    }
  {
    std::ofstream out(m.json_tmp, std::ios::binary | std::ios::trunc);
    out << j.dump(2) << "\n";
    out.close();
    if (!out) m.fail(m.json_tmp + ": cannot write the sidecar");
  }
  std::error_code ec;
  std::filesystem::rename(m.raw_tmp, m.raw_path, ec);
  if (ec) m.fail(m.raw_path + ": cannot rename " + m.raw_tmp + " (" + ec.message() + ")");
  std::filesystem::rename(m.json_tmp, m.json_path, ec);
  if (ec) m.fail(m.json_path + ": cannot rename " + m.json_tmp + " (" + ec.message() + ")");
  m.finished = true;
}

void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path) {
  write_raw_with_sidecar(steps, raw_path, nlohmann::json::object());
}

void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path,
                            const nlohmann::json& extra) {
  // Every step is checked before anything is created, with this function's
  // own messages (its dims limit included); the writer's checks then pass.
  check_extra_keys(raw_path, extra);
  if (steps.empty()) throw Error(raw_path + ": no volumes to write");
  const Volume& first = steps[0];
  detail::check_dims(first.dims, raw_path);
  const uint64_t step_bytes = first.dims.count() * voxel_size(first.type);
  for (size_t i = 0; i < steps.size(); ++i) {
    const Volume& v = steps[i];
    if (std::string why = layout_mismatch(raw_path, i, v, first.dims, first.type); !why.empty()) throw Error(why);
    if (v.bytes.size() != step_bytes)
      throw Error(raw_path + ": step " + std::to_string(i) + " holds " + std::to_string(v.bytes.size()) +
                  " bytes but " + detail::describe(v.dims, v.type, 1) + " needs " + std::to_string(step_bytes));
  }
  RawSeriesWriter writer(raw_path, int(steps.size()), extra);
  for (const Volume& v : steps) writer.append(v);
  writer.finish();
}

}  // namespace tvray

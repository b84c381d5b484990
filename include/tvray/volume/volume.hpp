#pragma once
// Volumes and time series of volumes: the data model and its file formats
// (raw with --dims/--type or Open SciVis names, NRRD, JSON sidecar).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "tvray/base/value_range.hpp"

namespace tvray {

enum class VoxelType { UInt8, UInt16, Int16, Float32 };

size_t voxel_size(VoxelType type);
// The OpenCL C type that holds voxels of `type` in a buffer: "uchar", "ushort", "short", "float".
const char* cl_voxel_type(VoxelType type);
// The kernels' define of that type: "-DTVRAY_VOXEL_T=uchar", ...
std::string voxel_type_define(VoxelType type);
const char* voxel_type_name(VoxelType type);  // "uint8", "uint16", "int16", "float32"
// Accepts the names above (and NRRD's spellings: uchar, ushort, short, float, ...);
// throws tvray::Error naming `context` (a file or option) for anything else.
VoxelType parse_voxel_type(const std::string& name, const std::string& context);

struct Dims {
  uint32_t x = 0, y = 0, z = 0;
  uint64_t count() const { return uint64_t(x) * y * z; }
  bool operator==(const Dims& o) const { return x == o.x && y == o.y && z == o.z; }
  bool operator!=(const Dims& o) const { return !(*this == o); }
};
std::string to_string(const Dims& d);  // "256x256x108"
// Parses "X,Y,Z" or "XxYxZ"; rejects zeros and products above 2^40 voxels.
Dims parse_dims(const std::string& text, const std::string& context);

// One time step in memory. Voxels are x fastest, then y, then z, in `type`.
// Non-finite float voxels are stored as quiet NaN (Inf included) and counted.
struct Volume {
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1.0, 1.0, 1.0};
  std::vector<uint8_t> bytes;
  std::string source;         // the file it came from, for messages
  uint64_t nonfinite_count = 0;

  double value(uint64_t index) const;  // voxel as double (NaN for non-finite)
  double value(uint32_t x, uint32_t y, uint32_t z) const {
    return value((uint64_t(z) * dims.y + y) * dims.x + x);
  }
  // Min/max over finite voxels; {0,0} if there are none.
  ValueRange finite_range() const;
};

// A step's voxels wherever they lie in host memory: a Volume's bytes, or the
// reusable staging memory the step pipeline reads each step into. Borrows
// `data`; the owner keeps it alive and unchanged while the view is used.
struct VolumeView {
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1.0, 1.0, 1.0};
  const uint8_t* data = nullptr;  // dims.count() voxels, as Volume::bytes
  std::string source;
  uint64_t nonfinite_count = 0;

  VolumeView() = default;
  VolumeView(const Volume& volume);  // NOLINT: a Volume is a view of itself
  uint64_t bytes() const { return dims.count() * voxel_size(type); }
  double value(uint64_t index) const;
  ValueRange finite_range() const;
};

// How VolumeSeries::read_into reads a step. Raw voxels are read in pieces of
// `piece_bytes` by `threads` threads at once (pread), each fixing its piece's
// byte order and non-finite floats as it lands; a gzip stream is inflated on
// the calling thread (a worker of the step pipeline, never the render thread).
struct ReadOptions {
  int threads = 0;                     // 0: one per hardware thread, at most 16
  uint64_t piece_bytes = uint64_t(4) << 20;
};
// What one read_into did.
struct StepRead {
  uint64_t nonfinite_count = 0;
  bool inflated = false;  // the step came from a gzip stream
  int threads = 1;        // the reads that were in flight at once
};
int default_read_threads();

// Which way a series' voxels run as delivered. Array axis a (0 x, 1 y, 2 z) of
// every step read is the file's axis file_axis[a], mirrored where flipped[a]:
// a header orientation (NIfTI sform/qform, NRRD space directions) is applied
// so that x, y, z run along world +x, +y, +z (RAS+: Right, Anterior, Superior;
// z is up in tvray's world), then the series' flip mirrors array axes.
struct Orientation {
  std::array<int, 3> file_axis{0, 1, 2};
  std::array<bool, 3> flipped{false, false, false};  // the header's mirrors and flip together
  std::array<bool, 3> flip{false, false, false};     // SeriesSpec::flip alone
  bool from_header = false;  // the file gave its orientation; else voxels keep file order
  bool anatomical = false;   // the header's world is anatomical (RAS, LPS, ...): axes named R/A/S
  // Set when the header's axes are oblique and the nearest axes are used:
  // "FILE: orientation is oblique (9.3° from the axes); rendered along the nearest axes".
  std::string note;

  bool identity() const;  // file order: reading costs no reordering
  // With a header orientation, where the array axes run: "x+R y+A z+S"
  // (anatomical), "x+R y+A z+I" after a flip of z, "x+X y+Y z+Z" (another
  // world); without one "file order" or "file order, flipped z".
  std::string text() const;
};
// Parses --flip's "x", "z", "x,z", "x,y,z" (axes once each); errors name `what`.
std::array<bool, 3> parse_flip(const std::string& text, const std::string& what = "flip");

// How to open a series. Any field left empty comes from the file's header,
// sidecar or Open SciVis name.
struct SeriesSpec {
  std::string path;                         // a file, or a printf pattern such as step_%03d.raw
  std::optional<Dims> dims;
  std::optional<VoxelType> type;
  std::optional<std::array<double, 3>> spacing;  // with dims: in the file's axis order
  // Array axes (x, y, z) to mirror after the header's orientation, any format.
  std::array<bool, 3> flip{false, false, false};
  // FIRST:LAST[:STRIDE]; with a pattern the numbers fill the pattern, with a
  // single multi-step file they index its steps.
  std::optional<std::array<int, 3>> time;
  bool strict = false;                      // reject non-finite voxels instead of making them transparent
  // What the caller calls the fields above, for messages ("give dims X,Y,Z"):
  // the library's words by default; the CLI passes its flags.
  struct Names {
    std::string dims = "dims", type = "voxel type", spacing = "spacing", time = "time range";
  } names;
};
// Parses "FIRST:LAST[:STRIDE]" (LAST inclusive); errors name `what`.
std::array<int, 3> parse_time_range(const std::string& text, const std::string& what = "time range");

// A time series of volumes with identical dims and type. Opening checks every
// step's header and size without reading voxel data; load() reads one step.
class VolumeSeries {
 public:
  static VolumeSeries open(const SeriesSpec& spec);

  int step_count() const { return int(steps_.size()); }
  int time_index(int i) const { return steps_.at(i).time_index; }  // the step's number in its series
  const std::string& step_file(int i) const { return steps_.at(i).file; }
  const Dims& dims() const { return dims_; }
  VoxelType type() const { return type_; }
  const std::array<double, 3>& spacing() const { return spacing_; }
  // How the delivered voxels relate to the file's (dims and spacing above are
  // the delivered ones); anything but file order reads through a reordering.
  const Orientation& orientation() const { return orientation_; }

  Volume load(int i) const;
  // Bytes of one step as delivered (dims x voxel size).
  uint64_t step_bytes() const { return dims_.count() * voxel_size(type_); }
  // Reads step i straight into `dst` (step_bytes() of caller memory, e.g.
  // pinned staging): in file order no allocation, no copy beyond the read
  // itself; any other orientation reads into a scratch step and reorders it
  // into `dst`. Same checks and errors as load(); what load() uses.
  StepRead read_into(int i, uint8_t* dst, const ReadOptions& options = {}) const;
  // Where step i's bytes lie on disk: its file, offset and stored size (a
  // gzip step: the whole compressed file). For read-speed references.
  struct Extent {
    std::string file;
    uint64_t offset = 0, bytes = 0;
    bool gzip = false;
  };
  Extent step_extent(int i) const;
  // Value range over all steps (finite voxels only); what --range auto uses.
  ValueRange scan_range(const ReadOptions& options = {}) const;

  // Internal description of where a step's voxels are; public for the loaders.
  struct Step {
    std::string file;      // the file holding the voxels
    uint64_t offset = 0;   // byte offset of this step's voxels (or of the gzip stream)
    bool gzip = false;     // NRRD gzip encoding: the whole stream is inflated, then offset applies
    uint64_t gzip_skip = 0;  // bytes to skip inside the inflated stream
    bool big_endian = false;
    int time_index = 0;
  };

 private:
  Dims dims_;
  VoxelType type_ = VoxelType::UInt8;
  std::array<double, 3> spacing_{1, 1, 1};
  Dims file_dims_;  // dims_ before the orientation's permutation
  Orientation orientation_;
  bool strict_ = false;
  std::vector<Step> steps_;
  friend class SeriesBuilder;
};

// The transfer-function preset a series' JSON sidecar suggests (key
// "transfer_function", written by `tvray generate`), or "" if none.
std::string suggested_transfer_function(const VolumeSeries& series);

// Writes the steps (same dims and type) back to back as one raw file plus a
// NAME.json sidecar beside it (dims, dtype, spacing, time_steps). The files
// are written under temporary names and renamed, through RawSeriesWriter
// (tvray/volume/raw_series_writer.hpp). Used by the generator and tests.
void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path);
// Same, adding the keys of the JSON object `extra` (e.g. "transfer_function",
// "generator") to the sidecar; a key the writer sets itself is an error.
void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path,
                            const nlohmann::json& extra);

}  // namespace tvray

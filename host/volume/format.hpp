#pragma once
// What the volume formats (volume_raw.cpp, volume_sidecar.cpp, volume_nrrd.cpp,
// volume_nifti.cpp), the series in volume.cpp and the raw writer share: text
// parsing, checked sizes, file access, voxel fixing, range scans, and the
// FileLayout every format's describe_* returns. Private to host/core; every
// failure is a one-line tvray::Error that names the file and the problem.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "tvray/volume/volume.hpp"

namespace tvray::detail {

constexpr uint64_t kMaxVoxels = uint64_t(1) << 40;

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr bool kHostBigEndian = true;
#else
constexpr bool kHostBigEndian = false;
#endif

[[noreturn]] void fail(const std::string& message);

// ---- text ---------------------------------------------------------------------

// Quoted text (header fields, zlib and JSON messages, file names) needs no
// escaping here: tvray::Error passes the whole message through printable_text.
std::string lower(std::string s);
std::string trim(const std::string& s);
std::vector<std::string> split_ws(const std::string& s);
std::vector<std::string> split_any(const std::string& s, const std::string& seps);
// Digits only: no sign, no spaces, no overflow.
bool parse_u64(const std::string& s, uint64_t& out);
bool parse_i64(const std::string& s, int64_t& out);
bool parse_double(const std::string& s, double& out);

// ---- sizes ----------------------------------------------------------------------

uint64_t checked_mul(uint64_t a, uint64_t b, const std::string& context);
// Rejects zero dimensions and more than 2^40 voxels.
void check_dims(const Dims& d, const std::string& context);
// "XxYxZ TYPE", plus " x N steps" unless N is 1, for messages.
std::string describe(const Dims& d, VoxelType t, uint64_t steps);

// ---- files ----------------------------------------------------------------------

bool is_regular_file(const std::string& path);
// Fails unless `path` is an existing regular file.
uint64_t file_size_of(const std::string& path);

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

FilePtr open_read(const std::string& path);
void seek(std::FILE* f, uint64_t offset, const std::string& path);

// ---- voxel processing -------------------------------------------------------------

void byte_swap(uint8_t* p, uint64_t count, size_t size);
// Swaps to host order and turns every non-finite float into a quiet NaN, so
// the renderer needs a single test; returns how many were non-finite.
uint64_t fix_voxels(uint8_t* p, uint64_t count, VoxelType type, bool swap);
// step_read.cpp: `n` raw bytes of `file` from `offset` into `dst`, read in
// pieces by several threads, each piece fixed as fix_voxels does, then
// handed to `visit` if given (from any of the threads at once; with a null
// `dst` each thread reads into a piece buffer of its own); returns the
// non-finite count. An early end names the file and the sizes.
using PieceVisitor = std::function<void(const uint8_t* voxels, uint64_t count)>;
uint64_t read_raw_pieces(const std::string& file, uint64_t offset, uint8_t* dst, uint64_t n, VoxelType stored,
                         bool swap, const ReadOptions& options, int* threads_used, const PieceVisitor& visit = {});

// Min/max over finite voxels. Each add() keeps its extremes in the voxel type
// and merges them once, so the loops stay tight: a step can hold 10^9 voxels
// (scans and the raw writer run over every one).
struct RangeAcc {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();

  template <class T>
  void add_typed(const uint8_t* p, uint64_t count) {
    if (count == 0) return;
    if constexpr (std::is_floating_point_v<T>) {
      T mn = std::numeric_limits<T>::infinity(), mx = -mn;
      for (uint64_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, p + i * sizeof(T), sizeof(T));
        if (v - v == T(0)) {  // finite (NaN and Inf give NaN)
          mn = v < mn ? v : mn;
          mx = v > mx ? v : mx;
        }
      }
      if (mn > mx) return;  // nothing finite
      lo = std::min(lo, double(mn));
      hi = std::max(hi, double(mx));
    } else {
      T mn = std::numeric_limits<T>::max(), mx = std::numeric_limits<T>::lowest();
      for (uint64_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, p + i * sizeof(T), sizeof(T));
        mn = std::min(mn, v);
        mx = std::max(mx, v);
      }
      lo = std::min(lo, double(mn));
      hi = std::max(hi, double(mx));
    }
  }
  void add(const uint8_t* p, uint64_t count, VoxelType type) {
    switch (type) {
      case VoxelType::UInt8: add_typed<uint8_t>(p, count); break;
      case VoxelType::UInt16: add_typed<uint16_t>(p, count); break;
      case VoxelType::Int16: add_typed<int16_t>(p, count); break;
      case VoxelType::Float32: add_typed<float>(p, count); break;
    }
  }
  ValueRange result() const {
    if (lo > hi) return {0, 0};  // no finite voxel at all
    return {lo, hi};
  }
};

// ---- orientation (orientation.cpp) ---------------------------------------------------

// A file's own orientation, as its header gives it: file axis i runs along
// world axis world_axis[i] (RAS+ for anatomical worlds), toward minus where
// negative[i].
struct HeaderOrientation {
  std::array<int, 3> world_axis{0, 1, 2};
  std::array<bool, 3> negative{false, false, false};
  bool from_header = false;
  bool anatomical = false;
  std::string note;  // the oblique note, see Orientation::note
};
// A 3x3 direction matrix, m[world][file axis]: its columns are the voxel axes.
using DirectionMatrix = std::array<std::array<double, 3>, 3>;
// The nearest signed axis permutation: the one whose columns' components
// along their axes sum largest (each column's largest |component| wherever
// that is a permutation). Oblique beyond a small tolerance sets the note; a
// zero, non-finite or dependent column is an error naming `file` and `what`
// (e.g. "NIfTI sform").
HeaderOrientation nearest_axes(const DirectionMatrix& m, bool anatomical, const std::string& file, const std::string& what);
// The header's orientation, then `flip` over the array axes.
Orientation orient(const HeaderOrientation& header, const std::array<bool, 3>& flip);
// Dims and spacing of file axes as the array axes deliver them.
Dims oriented_dims(const Dims& file_dims, const Orientation& o);
std::array<double, 3> oriented_spacing(const std::array<double, 3>& file_spacing, const Orientation& o);
// Copies one step from file order (`src`, `file_dims`) into array order
// (`dst`), by `threads` threads over the slices of `dst`.
void reorient(const uint8_t* src, uint8_t* dst, const Dims& file_dims, const Orientation& o, size_t voxel_bytes,
              int threads);

// ---- file descriptions --------------------------------------------------------------

// Where one file's voxels are and what they are; a series is built from these.
struct FileLayout {
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  uint64_t steps = 1;
  std::string data_file;
  uint64_t offset = 0;
  bool gzip = false;
  uint64_t gzip_skip = 0;
  bool big_endian = false;
  // Set when the file's voxels are not `type` (NIfTI with scl_slope/scl_inter:
  // stored as this, delivered as float32); steps are this far apart.
  std::optional<VoxelType> stored;
  HeaderOrientation orientation;  // dims and spacing above are in file axes
};

// Each format's reader, chosen by describe_file in volume.cpp.

// volume_raw.cpp: NAME_XxYxZ_TYPE or NAME_XxYxZxT_TYPE (the Open SciVis naming)
// in the stem of `path`; fails on a matching name whose numbers are out of range.
struct NameInfo {
  bool matched = false;
  uint64_t x = 0, y = 0, z = 0, t = 1;
  std::string type;
};
NameInfo parse_scivis_name(const std::string& path);
// --dims/--type, then the sidecar (`sidecar_path`, or NAME.json
// if empty), then the Open SciVis file name.
FileLayout describe_raw(const std::string& path, const SeriesSpec& spec, std::string sidecar_path);

// volume_sidecar.cpp
std::string sidecar_path_for(const std::string& raw_path);  // NAME.raw -> NAME.json
struct Sidecar {
  std::string path;
  std::optional<Dims> dims;
  std::optional<VoxelType> type;
  std::optional<std::array<double, 3>> spacing;
  std::optional<uint64_t> steps;
  std::optional<uint64_t> bytes;
  bool big_endian = false;
  std::string file;  // the "file" key: the raw file it describes
  std::array<bool, 3> flip{false, false, false};  // the "flip" key: axes stored mirrored
};
Sidecar read_sidecar(const std::string& path);
// A .json given as the volume: the raw file is its "file" key, else NAME.raw.
FileLayout describe_sidecar_file(const std::string& json_path, const SeriesSpec& spec);

// volume_nrrd.cpp: attached or detached, raw or gzip.
FileLayout describe_nrrd(const std::string& path, const SeriesSpec& spec);

// volume_nifti.cpp: .nii, .nii.gz and .hdr/.img pairs.
// Sniffs a whole NIfTI-1 header, so raw data is never mistaken for it.
bool looks_like_nifti(const std::string& path);
FileLayout describe_nifti(const std::string& path, const SeriesSpec& spec);
// How a scaled NIfTI step's stored voxels become float32 physical values.
struct NiftiScaling {
  VoxelType stored = VoxelType::UInt8;
  double slope = 1, inter = 0;
};
// The scaling of a step, if its values must be scaled on load.
std::optional<NiftiScaling> nifti_scaling(const VolumeSeries::Step& st, const Dims& dims, VoxelType type);
// In place: `count` stored voxels (host order) at the start of `p` become
// float32 physical values; returns how many are non-finite (made quiet NaN).
uint64_t scale_to_float(uint8_t* p, uint64_t count, VoxelType stored, double slope, double inter);

}  // namespace tvray::detail

// Volumes and their time series: voxel types, dims, value ranges, opening a
// series (choosing the format reader, file name patterns, --time), loading a
// step and scanning its range. The formats themselves are volume_raw.cpp,
// volume_sidecar.cpp, volume_nrrd.cpp and volume_nifti.cpp; shared helpers are
// in volume_format.hpp. Every user-facing failure is a one-line tvray::Error
// that names the file and the problem.
#include "tvray/volume/volume.hpp"
#include "tvray/volume/sidecar_hints.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <utility>
#include <nlohmann/json.hpp>

#include "host/volume/format.hpp"

namespace tvray {

const char* cl_voxel_type(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return "uchar";
    case VoxelType::UInt16:
      return "ushort";
    case VoxelType::Int16:
      return "short";
    default:
      return "float";
  }
}

std::string voxel_type_define(VoxelType type) { return std::string("-DTVRAY_VOXEL_T=") + cl_voxel_type(type); }
namespace fs = std::filesystem;
using namespace detail;

namespace {

std::string time_text(const std::array<int, 3>& t) {
  std::string s = std::to_string(t[0]) + ":" + std::to_string(t[1]);
  if (t[2] != 1) s += ":" + std::to_string(t[2]);
  return s;
}

void check_time(const std::array<int, 3>& t, const std::string& what) {
  if (t[0] < 0 || t[1] < t[0] || t[2] < 1)
    fail(what + " " + time_text(t) + ": need 0 <= FIRST <= LAST and STRIDE >= 1");
}

// Delivers one step's voxel bytes in order, from a raw file or an inflated
// gzip stream, so load() and scan_range() share the reading and its errors.
class StepReader {
 public:
  StepReader(const VolumeSeries::Step& step, uint64_t step_bytes)
      : step_(step), total_(step_bytes), file_(open_read(step.file)) {
    seek(file_.get(), step.offset, step.file);
    if (step.gzip) {
      if (inflateInit2(&zs_, 15 + 32) != Z_OK) fail(step.file + ": cannot initialise zlib");
      inflate_.ready = true;
      in_.resize(1 << 18);
      std::vector<uint8_t> junk(1 << 16);
      for (uint64_t left = step.gzip_skip; left > 0;) {
        size_t n = size_t(std::min<uint64_t>(left, junk.size()));
        inflate_into(junk.data(), n);
        left -= n;
      }
    }
  }
  StepReader(const StepReader&) = delete;
  StepReader& operator=(const StepReader&) = delete;

  void read(uint8_t* dst, size_t n) {
    if (step_.gzip) {
      inflate_into(dst, n);
    } else {
      size_t got = std::fread(dst, 1, n, file_.get());
      if (got < n)
        fail(step_.file + ": ends early: a step of " + std::to_string(total_) + " bytes at byte " +
             std::to_string(step_.offset) + " has only " + std::to_string(done_ + got) +
             " (was the file changed after opening?)");
    }
    done_ += n;
  }

  // After the last wanted byte: if the gzip stream ends here, let zlib check its
  // trailer, so a corrupt or cut stream is not silently accepted.
  void finish() {
    if (!step_.gzip) return;
    uint8_t extra[256];
    for (;;) {
      if (stream_end_) return;
      if (zs_.avail_in == 0 && !eof_) {
        size_t got = std::fread(in_.data(), 1, in_.size(), file_.get());
        if (got == 0) eof_ = true;
        zs_.next_in = in_.data();
        zs_.avail_in = uInt(got);
      }
      zs_.next_out = extra;
      zs_.avail_out = sizeof extra;
      int rc = inflate(&zs_, Z_NO_FLUSH);
      if (rc == Z_STREAM_END || zs_.avail_out < sizeof extra) return;  // checked, or more data follows (later steps)
      if (rc == Z_BUF_ERROR || rc == Z_OK) {
        if (eof_ && zs_.avail_in == 0)
          fail(step_.file + ": truncated gzip stream: its end and checksum are missing");
        continue;
      }
      fail(step_.file + ": corrupt gzip stream (" + (zs_.msg ? std::string(zs_.msg) : "zlib error " + std::to_string(rc)) + ")");
    }
  }

 private:
  void inflate_into(uint8_t* dst, size_t n) {
    size_t produced = 0;
    while (produced < n) {
      if (zs_.avail_in == 0 && !eof_) {
        size_t got = std::fread(in_.data(), 1, in_.size(), file_.get());
        if (got == 0) {
          if (std::ferror(file_.get())) fail(step_.file + ": read error (" + std::strerror(errno) + ")");
          eof_ = true;
        }
        zs_.next_in = in_.data();
        zs_.avail_in = uInt(got);
      }
      if (stream_end_) {
        // Concatenated gzip members are legal; anything else after the end is short data.
        if (zs_.avail_in == 0) {
          if (eof_) truncated();
          continue;
        }
        inflateReset(&zs_);
        stream_end_ = false;
      }
      size_t want = std::min<size_t>(n - produced, size_t(1) << 30);
      zs_.next_out = dst + produced;
      zs_.avail_out = uInt(want);
      int rc = inflate(&zs_, Z_NO_FLUSH);
      size_t made = want - zs_.avail_out;
      produced += made;
      inflated_ += made;
      if (rc == Z_STREAM_END) {
        stream_end_ = true;
      } else if (rc == Z_BUF_ERROR || (rc == Z_OK && made == 0 && zs_.avail_in == 0)) {
        if (eof_ && zs_.avail_in == 0) truncated();
      } else if (rc != Z_OK) {
        fail(step_.file + ": corrupt gzip stream (" + (zs_.msg ? std::string(zs_.msg) : "zlib error " + std::to_string(rc)) +
             ")");
      }
    }
  }
  [[noreturn]] void truncated() {
    fail(step_.file + ": truncated gzip stream: it inflates to only " + std::to_string(inflated_) + " bytes but " +
         std::to_string(step_.gzip_skip + total_) + " are needed");
  }

  const VolumeSeries::Step& step_;
  uint64_t total_ = 0, done_ = 0, inflated_ = 0;
  FilePtr file_;
  // Owns zlib's state apart from the reader, so that it is freed also when the
  // constructor throws: a corrupt stream within gzip_skip leaked it (fuzz_nifti).
  struct InflateState {
    z_stream zs{};
    bool ready = false;
    ~InflateState() {
      if (ready) inflateEnd(&zs);
    }
  } inflate_;
  z_stream& zs_ = inflate_.zs;
  bool eof_ = false, stream_end_ = false;
  std::vector<uint8_t> in_;
};

bool has_suffix(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && lower(s.substr(s.size() - suffix.size())) == suffix;
}

// Formats users bring that tvray does not read yet, by name (a raw file's
// own extension is anything else): so they are not mistaken for raw data
// with unknown dims.
const char* unsupported_format(const std::string& path) {
  static const std::pair<const char*, const char*> known[] = {
      {".mhd", "MetaImage (.mhd)"},        {".mha", "MetaImage (.mha)"},      {".tif", "TIFF (.tif)"},
      {".tiff", "TIFF (.tiff)"},           {".vti", "VTK image data (.vti)"}, {".vtk", "legacy VTK (.vtk)"},
      {".h5", "HDF5 (.h5)"},               {".hdf5", "HDF5 (.hdf5)"},         {".hdf", "HDF (.hdf)"},
      {".nc", "NetCDF (.nc)"},             {".dcm", "DICOM (.dcm)"},          {".vdb", "OpenVDB (.vdb)"},
      {".nvdb", "NanoVDB (.nvdb)"},        {".zarr", "Zarr (.zarr)"},         {".mrc", "MRC (.mrc)"},
      {".png", "a PNG image"},             {".jpg", "a JPEG image"},          {".exr", "an OpenEXR image"},
      {".mnc", "MINC (.mnc)"},             {".mgz", "FreeSurfer MGH (.mgz)"}, {".mgh", "FreeSurfer MGH (.mgh)"},
      {".series", "a ParaView .series file"}};
  const std::string ext = lower(fs::path(path).extension().string());
  for (const auto& [e, name] : known)
    if (ext == e) return name;
  // DICOM files often have no extension: "DICM" at byte 128.
  FilePtr f = open_read(path);
  char magic[132] = {};
  if (std::fread(magic, 1, sizeof magic, f.get()) == sizeof magic && std::memcmp(magic + 128, "DICM", 4) == 0)
    return "DICOM";
  return nullptr;
}

FileLayout describe_file(const std::string& path, const SeriesSpec& spec) {
  file_size_of(path);  // missing or not a file: one clear message first
  std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".nrrd" || ext == ".nhdr") return describe_nrrd(path, spec);
  if (ext == ".json") return describe_sidecar_file(path, spec);
  if (ext == ".nii" || has_suffix(path, ".nii.gz")) return describe_nifti(path, spec);
  // .hdr/.img: NIfTI only if the header says so (other formats use these names too).
  if (ext == ".hdr" && looks_like_nifti(path)) return describe_nifti(path, spec);
  if (ext == ".img") {
    fs::path hdr = fs::path(path).replace_extension(fs::path(path).extension() == ".IMG" ? ".HDR" : ".hdr");
    if (looks_like_nifti(hdr.string())) return describe_nifti(hdr.string(), spec);
  }
  // NRRD and NIfTI files under other names are still NRRD and NIfTI.
  {
    FilePtr f = open_read(path);
    char magic[8] = {};
    if (std::fread(magic, 1, 8, f.get()) == 8 && std::memcmp(magic, "NRRD000", 7) == 0) return describe_nrrd(path, spec);
  }
  if (looks_like_nifti(path)) return describe_nifti(path, spec);
  if (const char* format = unsupported_format(path))
    fail(path + ": " + format + " is not supported yet (tvray reads raw with a sidecar or --dims, NRRD and NIfTI-1)");
  return describe_raw(path, spec, "");
}

// Counts printf integer conversions (%d, %03d, %i, %u); '%%' is a literal.
int count_int_conversions(const std::string& p, bool& other) {
  int count = 0;
  other = false;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i] != '%') continue;
    if (i + 1 < p.size() && p[i + 1] == '%') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < p.size() && std::strchr("-+ #0", p[j])) ++j;
    while (j < p.size() && std::isdigit(static_cast<unsigned char>(p[j]))) ++j;
    if (j < p.size() && (p[j] == 'd' || p[j] == 'i' || p[j] == 'u'))
      ++count;
    else
      other = true;
    i = j;
  }
  return count;
}

std::string format_pattern(const std::string& pattern, int t) {
  std::vector<char> buf(pattern.size() + 64);
  int n = std::snprintf(buf.data(), buf.size(), pattern.c_str(), t);
  if (n < 0 || size_t(n) >= buf.size()) fail(pattern + ": cannot format the file pattern with " + std::to_string(t));
  return std::string(buf.data(), size_t(n));
}

void check_spacing(const std::array<double, 3>& s, const std::string& what) {
  for (double v : s)
    if (!std::isfinite(v) || v <= 0) fail(what + ": values must be positive numbers");
}

}  // namespace

// ---- public functions ----------------------------------------------------------

size_t voxel_size(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return 1;
    case VoxelType::UInt16: return 2;
    case VoxelType::Int16: return 2;
    case VoxelType::Float32: return 4;
  }
  return 1;
}

const char* voxel_type_name(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Int16: return "int16";
    case VoxelType::Float32: return "float32";
  }
  return "?";
}

VoxelType parse_voxel_type(const std::string& name, const std::string& context) {
  // NRRD allows several spellings; collapse spaces so "unsigned  short" matches too.
  std::string key;
  for (const std::string& w : split_ws(lower(name))) key += (key.empty() ? "" : " ") + w;
  static const std::pair<const char*, VoxelType> names[] = {
      {"uint8", VoxelType::UInt8},          {"uchar", VoxelType::UInt8},
      {"unsigned char", VoxelType::UInt8},  {"uint8_t", VoxelType::UInt8},
      {"uint16", VoxelType::UInt16},        {"ushort", VoxelType::UInt16},
      {"unsigned short", VoxelType::UInt16}, {"unsigned short int", VoxelType::UInt16},
      {"uint16_t", VoxelType::UInt16},      {"int16", VoxelType::Int16},
      {"short", VoxelType::Int16},          {"short int", VoxelType::Int16},
      {"signed short", VoxelType::Int16},   {"signed short int", VoxelType::Int16},
      {"int16_t", VoxelType::Int16},        {"float32", VoxelType::Float32},
      {"float", VoxelType::Float32},
  };
  for (const auto& [n, t] : names)
    if (key == n) return t;
  if (key.empty()) fail(context + ": missing voxel type (supported: uint8, uint16, int16, float32)");
  fail(context + ": unsupported voxel type '" + name + "' (supported: uint8, uint16, int16, float32)");
}

std::string to_string(const Dims& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

Dims parse_dims(const std::string& text, const std::string& context) {
  std::vector<std::string> parts = split_any(trim(text), text.find(',') != std::string::npos ? "," : "xX");
  uint64_t v[3] = {0, 0, 0};
  bool ok = parts.size() == 3;
  for (size_t i = 0; ok && i < 3; ++i) ok = parse_u64(trim(parts[i]), v[i]);
  if (!ok) fail(context + ": dims '" + text + "' must be three integers X,Y,Z or XxYxZ");
  if (v[0] > UINT32_MAX || v[1] > UINT32_MAX || v[2] > UINT32_MAX)
    fail(context + ": dims '" + text + "' exceed the limit of 2^40 voxels");
  Dims d{uint32_t(v[0]), uint32_t(v[1]), uint32_t(v[2])};
  check_dims(d, context);
  return d;
}

std::array<int, 3> parse_time_range(const std::string& text, const std::string& what) {
  std::vector<std::string> parts = split_any(trim(text), ":");
  std::array<int, 3> t{0, 0, 1};
  bool ok = parts.size() == 2 || parts.size() == 3;
  for (size_t i = 0; ok && i < parts.size(); ++i) {
    int64_t v;
    ok = parse_i64(parts[i], v) && v >= INT_MIN && v <= INT_MAX;
    if (ok) t[i] = int(v);
  }
  if (!ok) fail(what + " '" + text + "': expected FIRST:LAST[:STRIDE] with integers");
  if (t[0] < 0 || t[1] < t[0] || t[2] < 1)
    fail(what + " '" + text + "': need 0 <= FIRST <= LAST and STRIDE >= 1");
  return t;
}

namespace {

double voxel_value(const uint8_t* p, VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return *p;
    case VoxelType::UInt16: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case VoxelType::Int16: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case VoxelType::Float32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

}  // namespace

double Volume::value(uint64_t index) const { return voxel_value(bytes.data() + index * voxel_size(type), type); }

ValueRange Volume::finite_range() const {
  RangeAcc acc;
  acc.add(bytes.data(), std::min<uint64_t>(dims.count(), bytes.size() / voxel_size(type)), type);
  return acc.result();
}

VolumeView::VolumeView(const Volume& v)
    : dims(v.dims), type(v.type), spacing(v.spacing), data(v.bytes.empty() ? nullptr : v.bytes.data()),
      source(v.source), nonfinite_count(v.nonfinite_count) {
  // A Volume short of its dims (a caller's mistake) is no view of them.
  if (v.bytes.size() != bytes()) data = nullptr;
}

double VolumeView::value(uint64_t index) const { return voxel_value(data + index * voxel_size(type), type); }

ValueRange VolumeView::finite_range() const {
  if (!data) return {0, 0};
  RangeAcc acc;
  acc.add(data, dims.count(), type);
  return acc.result();
}

// Builds series; the friend of VolumeSeries that fills its private fields.
class SeriesBuilder {
 public:
  static VolumeSeries open(const SeriesSpec& spec) {
    if (spec.path.empty()) fail("no volume file given");
    if (spec.dims) check_dims(*spec.dims, spec.names.dims);
    if (spec.spacing) check_spacing(*spec.spacing, spec.names.spacing);
    if (spec.time) check_time(*spec.time, spec.names.time);
    bool other = false;
    int conversions = count_int_conversions(spec.path, other);
    if (conversions > 0 && (other || conversions > 1))
      fail(spec.path + ": a file pattern must hold exactly one integer conversion such as %03d");
    return conversions == 1 ? open_pattern(spec) : open_single(spec);
  }

 private:
  static VolumeSeries open_pattern(const SeriesSpec& spec) {
    if (!spec.time)
      fail(spec.path + ": a file name pattern needs " + spec.names.time + " FIRST:LAST[:STRIDE] to say which steps to read");
    VolumeSeries s;
    s.strict_ = spec.strict;
    std::string first_file;
    const auto& t = *spec.time;
    for (int64_t i = t[0]; i <= t[1]; i += t[2]) {
      std::string file = format_pattern(spec.path, int(i));
      std::error_code ec;
      if (!fs::exists(file, ec))
        fail(file + ": file not found (step " + std::to_string(i) + " of pattern " + spec.path + ", " + spec.names.time + " " +
             time_text(t) + ")");
      FileLayout L = describe_file(file, spec);
      if (L.steps != 1)
        fail(file + ": holds " + std::to_string(L.steps) + " time steps, but each file of a pattern series must hold one");
      if (first_file.empty()) {
        first_file = file;
        set_shape(s, L, spec);
      } else {
        check_same(s, L, spec, file, first_file);
      }
      s.steps_.push_back(step_of(L, 0, int(i)));
    }
    return s;
  }

  static VolumeSeries open_single(const SeriesSpec& spec) {
    FileLayout L = describe_file(spec.path, spec);
    VolumeSeries s;
    s.strict_ = spec.strict;
    set_shape(s, L, spec);
    if (spec.time) {
      const auto& t = *spec.time;
      if (uint64_t(t[1]) >= L.steps)
        fail(spec.path + ": " + spec.names.time + " " + time_text(t) + " is outside the series' " + std::to_string(L.steps) +
             (L.steps == 1 ? " step" : " steps") + " (valid indices 0.." + std::to_string(L.steps - 1) + ")");
      for (int64_t i = t[0]; i <= t[1]; i += t[2]) s.steps_.push_back(step_of(L, uint64_t(i), int(i)));
    } else {
      for (uint64_t i = 0; i < L.steps; ++i) s.steps_.push_back(step_of(L, i, int(i)));
    }
    return s;
  }

  // Dims, type, spacing and orientation from the first file; dims and spacing
  // as the array axes deliver them.
  static void set_shape(VolumeSeries& s, const FileLayout& L, const SeriesSpec& spec) {
    s.orientation_ = orient(L.orientation, spec.flip);
    s.file_dims_ = L.dims;
    s.dims_ = oriented_dims(L.dims, s.orientation_);
    s.type_ = L.type;
    s.spacing_ = oriented_spacing(L.spacing, s.orientation_);
  }

  static VolumeSeries::Step step_of(const FileLayout& L, uint64_t index, int time_index) {
    uint64_t step_bytes = L.dims.count() * voxel_size(L.stored.value_or(L.type));
    VolumeSeries::Step st;
    st.file = L.data_file;
    st.gzip = L.gzip;
    st.big_endian = L.big_endian;
    st.time_index = time_index;
    // A gzip stream can only be read from its start, so later steps skip inside it.
    if (L.gzip) {
      st.offset = L.offset;
      st.gzip_skip = L.gzip_skip + index * step_bytes;
    } else {
      st.offset = L.offset + index * step_bytes;
    }
    return st;
  }

  static void check_same(const VolumeSeries& s, const FileLayout& L, const SeriesSpec& spec, const std::string& file,
                         const std::string& first_file) {
    if (L.dims != s.file_dims_)
      fail(file + ": dims " + to_string(L.dims) + " differ from " + to_string(s.file_dims_) + " of " + first_file +
           " (all steps of a series must have the same dims and type)");
    if (L.type != s.type_)
      fail(file + ": type " + voxel_type_name(L.type) + " differs from " + voxel_type_name(s.type_) + " of " +
           first_file + " (all steps of a series must have the same dims and type)");
    const Orientation o = orient(L.orientation, spec.flip);
    const Orientation& first = s.orientation_;
    if (o.file_axis != first.file_axis || o.flipped != first.flipped || o.from_header != first.from_header)
      fail(file + ": orientation " + o.text() + " differs from " + first.text() + " of " + first_file +
           " (all steps of a series must have the same orientation)");
  }
};

VolumeSeries VolumeSeries::open(const SeriesSpec& spec) { return SeriesBuilder::open(spec); }

Volume VolumeSeries::load(int i) const {
  if (i < 0 || i >= step_count())
    fail("volume series: step " + std::to_string(i) + " is out of range (the series has " +
         std::to_string(step_count()) + " steps)");
  const Step& st = steps_[size_t(i)];
  Volume v;
  v.dims = dims_;
  v.type = type_;
  v.spacing = spacing_;
  v.source = st.file;
  const uint64_t nbytes = step_bytes();
  try {
    v.bytes.resize(size_t(nbytes));
  } catch (const std::bad_alloc&) {
    fail(st.file + ": cannot allocate " + std::to_string(nbytes) + " bytes for a " + to_string(dims_) + " " +
         voxel_type_name(type_) + " volume");
  }
  v.nonfinite_count = read_into(i, v.bytes.data()).nonfinite_count;
  return v;
}

StepRead VolumeSeries::read_into(int i, uint8_t* dst, const ReadOptions& options) const {
  if (i < 0 || i >= step_count())
    fail("volume series: step " + std::to_string(i) + " is out of range (the series has " +
         std::to_string(step_count()) + " steps)");
  const Step& st = steps_[size_t(i)];
  const uint64_t count = dims_.count();
  // Scaled NIfTI: read the stored voxels into the front, widen to float32 in place.
  std::optional<NiftiScaling> scaling = nifti_scaling(st, dims_, type_);
  VoxelType stored = scaling ? scaling->stored : type_;
  uint64_t stored_bytes = count * voxel_size(stored);
  const bool swap = st.big_endian != kHostBigEndian;
  // File order lands in `dst` itself; any other orientation in a scratch step
  // first, reordered into `dst` at the end.
  const bool reorder = !orientation_.identity();
  std::unique_ptr<uint8_t[]> scratch;
  if (reorder) {
    scratch.reset(new (std::nothrow) uint8_t[size_t(step_bytes())]);
    if (!scratch)
      fail(st.file + ": cannot allocate " + std::to_string(step_bytes()) + " bytes to reorder a " +
           to_string(dims_) + " " + voxel_type_name(type_) + " step");
  }
  uint8_t* const into = reorder ? scratch.get() : dst;
  StepRead r;
  r.inflated = st.gzip;
  if (st.gzip) {
    StepReader reader(st, stored_bytes);
    reader.read(into, size_t(stored_bytes));
    reader.finish();
    r.nonfinite_count = fix_voxels(into, count, stored, swap);
  } else {
    r.nonfinite_count = read_raw_pieces(st.file, st.offset, into, stored_bytes, stored, swap, options, &r.threads);
  }
  if (scaling) r.nonfinite_count = scale_to_float(into, count, stored, scaling->slope, scaling->inter);
  if (strict_ && r.nonfinite_count > 0)
    fail(st.file + ": " + std::to_string(r.nonfinite_count) + " non-finite voxels (NaN or Inf) in time step " +
         std::to_string(st.time_index) + "; strict mode rejects them");
  if (reorder)
    reorient(into, dst, file_dims_, orientation_, voxel_size(type_),
             options.threads > 0 ? options.threads : default_read_threads());
  return r;
}

VolumeSeries::Extent VolumeSeries::step_extent(int i) const {
  const Step& st = steps_.at(size_t(i));
  Extent e;
  e.file = st.file;
  e.gzip = st.gzip;
  if (st.gzip) {
    e.bytes = file_size_of(st.file);
  } else {
    std::optional<NiftiScaling> scaling = nifti_scaling(st, dims_, type_);
    e.offset = st.offset;
    e.bytes = dims_.count() * voxel_size(scaling ? scaling->stored : type_);
  }
  return e;
}

ValueRange VolumeSeries::scan_range(const ReadOptions& options) const {
  // Streams each step in pieces, so a long series never sits in memory at
  // once; raw steps are read and scanned by several threads at once.
  RangeAcc acc;
  std::mutex acc_mutex;
  const size_t vsize = voxel_size(type_);
  const uint64_t count = dims_.count();
  std::vector<uint8_t> buf;
  for (const Step& st : steps_) {
    std::optional<NiftiScaling> scaling = nifti_scaling(st, dims_, type_);
    VoxelType stored = scaling ? scaling->stored : type_;
    const size_t ssize = voxel_size(stored);  // <= vsize: scaled data widen to float32
    const bool swap = st.big_endian != kHostBigEndian;
    uint64_t bad = 0;
    if (!st.gzip && !scaling) {
      int threads = 1;
      bad = read_raw_pieces(st.file, st.offset, nullptr, count * ssize, stored, swap, options, &threads,
                            [&](const uint8_t* voxels, uint64_t n) {
                              RangeAcc piece;
                              piece.add(voxels, n, type_);
                              std::lock_guard<std::mutex> lock(acc_mutex);
                              acc.lo = std::min(acc.lo, piece.lo);
                              acc.hi = std::max(acc.hi, piece.hi);
                            });
    } else {
      if (buf.empty()) buf.resize(size_t(std::min<uint64_t>(count, uint64_t(1) << 20)) * vsize);
      StepReader reader(st, count * ssize);
      for (uint64_t done = 0; done < count;) {
        uint64_t n = std::min<uint64_t>(count - done, buf.size() / vsize);
        reader.read(buf.data(), size_t(n * ssize));
        uint64_t nonfinite = fix_voxels(buf.data(), n, stored, swap);
        if (scaling) nonfinite = scale_to_float(buf.data(), n, stored, scaling->slope, scaling->inter);
        bad += nonfinite;
        acc.add(buf.data(), n, type_);
        done += n;
      }
      reader.finish();
    }
    if (strict_ && bad > 0)
      fail(st.file + ": " + std::to_string(bad) + " non-finite voxels (NaN or Inf) in time step " +
           std::to_string(st.time_index) + "; strict mode rejects them");
  }
  return acc.result();
}

std::string suggested_transfer_function(const VolumeSeries& series) { return sidecar_hints(series).transfer_function; }

}  // namespace tvray

// NIfTI-1: single files (.nii, magic "n+1"), gzip-compressed ones (.nii.gz, inflated as a
// stream) and .hdr/.img pairs (magic "ni1"). Rules:
//  - byte order from sizeof_hdr (348 as read, or byte-swapped: big endian);
//  - dim[0] 3 (one volume) or 4 (dim[4] time steps); dim[5..7] are ignored;
//  - datatypes 2 uint8, 4 int16, 16 float32, 512 uint16, anything else is an error;
//  - spacing |pixdim[1..3]|; a zero or non-finite pixdim counts as 1 (as NRRD's unknown spacings);
//  - scl_slope 0 or non-finite means unscaled (the NIfTI rule); any other slope
//    with (slope, inter) != (1, 0) gives physical values: stored * slope + inter,
//    computed in double and delivered as float32 (a non-finite inter counts as 0);
//  - orientation: the sform if sform_code > 0, else the qform if qform_code > 0
//    (quaternion b, c, d; qfac from pixdim[0]), else none (file order); its
//    nearest signed axis permutation of RAS+ is applied (orientation.cpp).
#include "host/volume/format.hpp"

#include <zlib.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace tvray::detail {
namespace fs = std::filesystem;

namespace {

constexpr size_t kNiftiHeaderSize = 348;

struct NiftiHeader {
  std::string header_file, data_file;
  bool gzip = false;  // header and data are one gzip stream
  bool big_endian = false;
  Dims dims;
  uint64_t steps = 1;
  VoxelType stored = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  uint64_t vox_offset = 0;
  bool scaled = false;
  double slope = 1, inter = 0;
  HeaderOrientation orientation;
};

bool starts_with_gzip_magic(const std::string& path) {
  FilePtr f = open_read(path);
  unsigned char m[2] = {0, 0};
  return std::fread(m, 1, 2, f.get()) == 2 && m[0] == 0x1f && m[1] == 0x8b;
}

// The first `n` bytes of a file, inflated if it is gzip (zlib's gzread reads
// plain files as they are). Sets `error` if zlib reports one.
std::vector<uint8_t> read_head(const std::string& path, size_t n, std::string& error) {
  std::vector<uint8_t> buf(n);
  gzFile g = gzopen(path.c_str(), "rb");
  if (!g) fail(path + ": cannot open (" + std::strerror(errno) + ")");
  int got = gzread(g, buf.data(), unsigned(n));
  if (got < int(n)) {
    int code = Z_OK;
    const char* msg = gzerror(g, &code);
    if (code != Z_OK && msg) {
      error = msg;
      if (error.rfind(path + ": ", 0) == 0) error.erase(0, path.size() + 2);  // zlib prefixes the path
    }
  }
  gzclose(g);
  buf.resize(got > 0 ? size_t(got) : 0);
  return buf;
}

uint32_t bswap32(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

// Header fields in the file's byte order.
struct HeaderView {
  const uint8_t* p;
  bool swap;
  uint32_t u32(size_t off) const {
    uint32_t v;
    std::memcpy(&v, p + off, 4);
    return swap ? bswap32(v) : v;
  }
  int32_t i32(size_t off) const { return int32_t(u32(off)); }
  int16_t i16(size_t off) const {
    uint16_t v;
    std::memcpy(&v, p + off, 2);
    if (swap) v = uint16_t((v >> 8) | (v << 8));
    return int16_t(v);
  }
  double f32(size_t off) const {
    uint32_t bits = u32(off);
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
  }
};

// 0: not NIfTI-1 sized; 1: native order; 2: swapped.
int nifti_order(const std::vector<uint8_t>& h) {
  if (h.size() < 4) return 0;
  uint32_t v;
  std::memcpy(&v, h.data(), 4);
  if (v == kNiftiHeaderSize) return 1;
  if (bswap32(v) == kNiftiHeaderSize) return 2;
  return 0;
}

const char* nifti_datatype_name(int code) {
  switch (code) {
    case 0: return "unknown";
    case 1: return "binary";
    case 2: return "uint8";
    case 4: return "int16";
    case 8: return "int32";
    case 16: return "float32";
    case 32: return "complex64";
    case 64: return "float64";
    case 128: return "RGB24";
    case 256: return "int8";
    case 512: return "uint16";
    case 768: return "uint32";
    case 1024: return "int64";
    case 1280: return "uint64";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "RGBA32";
  }
  return "not a NIfTI datatype";
}

// The voxel axes' directions in RAS+ world (columns), from the sform or the
// qform (the NIfTI-1 rules: sform_code first, then qform_code).
HeaderOrientation nifti_orientation(const HeaderView& hv, const std::string& path) {
  const int qform_code = hv.i16(252), sform_code = hv.i16(254);
  DirectionMatrix m{};
  if (sform_code > 0) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m[size_t(r)][size_t(c)] = hv.f32(size_t(280 + 16 * r + 4 * c));
    return nearest_axes(m, true, path, "NIfTI sform");
  }
  if (qform_code > 0) {
    double b = hv.f32(256), c = hv.f32(260), d = hv.f32(264);
    if (!std::isfinite(b) || !std::isfinite(c) || !std::isfinite(d))
      fail(path + ": NIfTI qform quaternion has a non-finite entry");
    double a = 1 - (b * b + c * c + d * d);
    if (a < 1e-7) {  // a 180 degree turn: normalise (b, c, d), as nifti1_io does
      const double n = std::sqrt(b * b + c * c + d * d);
      if (n == 0) fail(path + ": NIfTI qform quaternion is degenerate");
      b /= n, c /= n, d /= n;
      a = 0;
    } else {
      a = std::sqrt(a);
    }
    const double qfac = hv.f32(76) < 0 ? -1 : 1;
    m = {{{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c) * qfac},
          {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b) * qfac},
          {2 * (b * d - a * c), 2 * (c * d + a * b), (a * a + d * d - c * c - b * b) * qfac}}};
    return nearest_axes(m, true, path, "NIfTI qform");
  }
  return {};
}

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Reads and checks a NIfTI-1 header; `path` is the .nii, .nii.gz or .hdr.
NiftiHeader read_nifti_header(const std::string& path) {
  NiftiHeader H;
  H.header_file = path;
  H.gzip = starts_with_gzip_magic(path);
  std::string zerr;
  std::vector<uint8_t> h = read_head(path, kNiftiHeaderSize, zerr);
  if (h.size() < kNiftiHeaderSize) {
    if (H.gzip && !zerr.empty())
      fail(path + ": truncated gzip stream: the NIfTI header inflates to only " + std::to_string(h.size()) + " of " +
           std::to_string(kNiftiHeaderSize) + " bytes (" + zerr + ")");
    fail(path + ": truncated NIfTI header: the " + (H.gzip ? "inflated " : "") + "file has " +
         std::to_string(h.size()) + " bytes, the header needs " + std::to_string(kNiftiHeaderSize));
  }
  int order = nifti_order(h);
  if (order == 0) {
    uint32_t v;
    std::memcpy(&v, h.data(), 4);
    if (v == 540 || bswap32(v) == 540) fail(path + ": NIfTI-2 files are not supported (sizeof_hdr 540; convert to NIfTI-1)");
    fail(path + ": not a NIfTI-1 file: sizeof_hdr is " + std::to_string(v) + " in either byte order, not 348");
  }
  const HeaderView hv{h.data(), order == 2};
  H.big_endian = kHostBigEndian != (order == 2);

  bool pair = std::memcmp(h.data() + 344, "ni1\0", 4) == 0;
  if (!pair && std::memcmp(h.data() + 344, "n+1\0", 4) != 0)
    fail(path + ": bad NIfTI magic '" + std::string(reinterpret_cast<const char*>(h.data() + 344), 4) +
         "' at byte 344 (expected \"n+1\" for a .nii file or \"ni1\" for a .hdr/.img pair; Analyze 7.5 is not supported)");

  int dim0 = hv.i16(40);
  if (dim0 < 3 || dim0 > 4)
    fail(path + ": NIfTI dim[0] = " + std::to_string(dim0) +
         " is not supported (need 3 for a volume or 4 for a time series of volumes)");
  int64_t dim[5] = {dim0, 0, 0, 0, 1};
  for (int i = 1; i <= dim0; ++i) {
    dim[i] = hv.i16(size_t(40 + 2 * i));
    if (dim[i] <= 0)
      fail(path + ": NIfTI dim[" + std::to_string(i) + "] = " + std::to_string(dim[i]) + " (every dimension must be positive)");
  }
  H.dims = Dims{uint32_t(dim[1]), uint32_t(dim[2]), uint32_t(dim[3])};
  check_dims(H.dims, path);
  H.steps = uint64_t(dim[4]);

  int datatype = hv.i16(70);
  switch (datatype) {
    case 2: H.stored = VoxelType::UInt8; break;
    case 4: H.stored = VoxelType::Int16; break;
    case 16: H.stored = VoxelType::Float32; break;
    case 512: H.stored = VoxelType::UInt16; break;
    default:
      fail(path + ": NIfTI datatype " + std::to_string(datatype) + " (" + nifti_datatype_name(datatype) +
           ") is not supported (supported: 2 uint8, 4 int16, 16 float32, 512 uint16)");
  }

  for (int i = 0; i < 3; ++i) {
    double v = std::fabs(hv.f32(size_t(76 + 4 * (i + 1))));
    H.spacing[size_t(i)] = std::isfinite(v) && v > 0 ? v : 1.0;
  }

  H.orientation = nifti_orientation(hv, path);

  double off = hv.f32(108);
  double min_off = pair ? 0 : 352;  // a single file holds the header and the 4-byte extension flag first
  if (!std::isfinite(off) || off < min_off || off != std::floor(off) || off > 9e15)
    fail(path + ": NIfTI vox_offset " + number_text(off) + " is invalid (need a whole number >= " +
         number_text(min_off) + ")");
  H.vox_offset = uint64_t(off);

  double slope = hv.f32(112), inter = hv.f32(116);
  if (!std::isfinite(inter)) inter = 0;
  if (std::isfinite(slope) && slope != 0 && !(slope == 1 && inter == 0)) {
    H.scaled = true;
    H.slope = slope;
    H.inter = inter;
  }

  if (pair) {
    if (H.gzip) fail(path + ": gzip-compressed .hdr/.img pairs are not supported (gunzip both files)");
    std::string ext = fs::path(path).extension().string();
    fs::path img = fs::path(path).replace_extension(ext == ".HDR" ? ".IMG" : ".img");
    if (img.string() == path) fail(path + ": has the \"ni1\" magic of a .hdr/.img pair but is itself named .img");
    H.data_file = img.string();
    if (!is_regular_file(H.data_file))
      fail(H.data_file + ": file not found (the data file of the NIfTI header " + path + ")");
  } else {
    H.data_file = path;
  }
  return H;
}

template <class T>
void scale_to_float_typed(uint8_t* p, uint64_t count, double slope, double inter) {
  // Backwards, so the float32 results (at least as wide) never overwrite unread input.
  for (uint64_t i = count; i-- > 0;) {
    T raw;
    std::memcpy(&raw, p + i * sizeof(T), sizeof(T));
    float f = float(double(raw) * slope + inter);
    std::memcpy(p + 4 * i, &f, 4);
  }
}

}  // namespace

// sizeof_hdr 348 and a NIfTI magic at byte 344.
bool looks_like_nifti(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec) || fs::file_size(path, ec) < 32) return false;
  std::string error;
  std::vector<uint8_t> h = read_head(path, kNiftiHeaderSize, error);
  if (h.size() < kNiftiHeaderSize || nifti_order(h) == 0) return false;
  return std::memcmp(h.data() + 344, "n+1\0", 4) == 0 || std::memcmp(h.data() + 344, "ni1\0", 4) == 0;
}

FileLayout describe_nifti(const std::string& path, const SeriesSpec& spec) {
  NiftiHeader H = read_nifti_header(path);
  FileLayout L;
  L.dims = H.dims;
  L.steps = H.steps;
  L.type = H.scaled ? VoxelType::Float32 : H.stored;
  if (H.scaled) L.stored = H.stored;
  L.spacing = H.spacing;
  L.data_file = H.data_file;
  L.big_endian = H.big_endian;
  L.orientation = H.orientation;
  if (spec.dims && *spec.dims != L.dims)
    fail(path + ": " + spec.names.dims + " " + to_string(*spec.dims) + " differ from the NIfTI header's " + to_string(L.dims));
  if (spec.type && *spec.type != L.type)
    fail(path + ": " + spec.names.type + " " + voxel_type_name(*spec.type) + " differs from the NIfTI data's " + voxel_type_name(L.type) +
         (H.scaled ? " (scaled by scl_slope/scl_inter)" : ""));
  if (spec.spacing) L.spacing = *spec.spacing;

  uint64_t data = checked_mul(checked_mul(L.dims.count(), voxel_size(H.stored), path), L.steps, path);
  if (H.gzip) {
    // The inflated size is only known by inflating; a short stream fails on load.
    L.gzip = true;
    L.offset = 0;
    L.gzip_skip = H.vox_offset;
  } else {
    uint64_t size = file_size_of(L.data_file);
    if (H.vox_offset > UINT64_MAX - data) fail(path + ": NIfTI data size overflows 64 bits");
    if (size < H.vox_offset + data)
      fail(L.data_file + ": file has " + std::to_string(size) + " bytes but the NIfTI header needs " +
           std::to_string(H.vox_offset + data) + " (vox_offset " + std::to_string(H.vox_offset) + " + " +
           std::to_string(data) + " bytes of " + describe(L.dims, H.stored, L.steps) + ")");
    L.offset = H.vox_offset;
  }
  return L;
}

// The public Step has no room for the scaling, so load() re-reads the 348-byte
// header (cheap next to the voxels) and checks that it still fits the series.
std::optional<NiftiScaling> nifti_scaling(const VolumeSeries::Step& st, const Dims& dims, VoxelType type) {
  if (type != VoxelType::Float32) return std::nullopt;  // scaled data are always float32
  std::string header = st.file;
  if (lower(fs::path(st.file).extension().string()) == ".img") {
    std::string ext = fs::path(st.file).extension().string();
    header = fs::path(st.file).replace_extension(ext == ".IMG" ? ".HDR" : ".hdr").string();
  }
  if (!looks_like_nifti(header)) return std::nullopt;
  NiftiHeader H = read_nifti_header(header);
  if (!H.scaled || H.data_file != st.file) return std::nullopt;
  if (H.dims != dims)
    fail(header + ": NIfTI header now gives dims " + to_string(H.dims) + " instead of " + to_string(dims) +
         " (was the file changed after opening?)");
  return NiftiScaling{H.stored, H.slope, H.inter};
}

uint64_t scale_to_float(uint8_t* p, uint64_t count, VoxelType stored, double slope, double inter) {
  switch (stored) {
    case VoxelType::UInt8: scale_to_float_typed<uint8_t>(p, count, slope, inter); break;
    case VoxelType::UInt16: scale_to_float_typed<uint16_t>(p, count, slope, inter); break;
    case VoxelType::Int16: scale_to_float_typed<int16_t>(p, count, slope, inter); break;
    case VoxelType::Float32: scale_to_float_typed<float>(p, count, slope, inter); break;
  }
  return fix_voxels(p, count, VoxelType::Float32, false);
}

}  // namespace tvray::detail

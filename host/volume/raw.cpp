// Raw voxel files: dims and type from --dims/--type, the JSON sidecar
// (volume_sidecar.cpp) or an Open SciVis name such as skull_256x256x256_uint8.raw.
#include "host/volume/format.hpp"

#include <climits>
#include <filesystem>
#include <optional>
#include <regex>

namespace tvray::detail {
namespace fs = std::filesystem;

NameInfo parse_scivis_name(const std::string& path) {
  static const std::regex re(R"(^.*_([0-9]+)x([0-9]+)x([0-9]+)(?:x([0-9]+))?_([A-Za-z0-9]+)$)");
  NameInfo info;
  std::string stem = fs::path(path).stem().string();
  std::smatch m;
  if (!std::regex_match(stem, m, re)) return info;
  bool ok = parse_u64(m[1], info.x) && parse_u64(m[2], info.y) && parse_u64(m[3], info.z);
  if (m[4].matched) ok = ok && parse_u64(m[4], info.t);
  if (!ok || info.x > UINT32_MAX || info.y > UINT32_MAX || info.z > UINT32_MAX)
    fail(path + ": dims in the file name exceed the limit of 2^40 voxels");
  if (info.t == 0) fail(path + ": the file name gives 0 time steps");
  if (info.t > uint64_t(INT_MAX)) fail(path + ": the file name gives too many time steps");
  info.type = m[5];
  info.matched = true;
  return info;
}

FileLayout describe_raw(const std::string& path, const SeriesSpec& spec, std::string sidecar_path) {
  uint64_t size = file_size_of(path);
  if (sidecar_path.empty()) sidecar_path = sidecar_path_for(path);
  std::optional<Sidecar> sc;
  if (sidecar_path != path && is_regular_file(sidecar_path)) sc = read_sidecar(sidecar_path);
  NameInfo name = parse_scivis_name(path);

  // Precedence: explicit options, then the sidecar, then the file name.
  FileLayout L;
  L.data_file = path;
  std::string dims_from, type_from;
  if (spec.dims) {
    L.dims = *spec.dims;
    dims_from = spec.names.dims;
  } else if (sc && sc->dims) {
    L.dims = *sc->dims;
    dims_from = sc->path;
  } else if (name.matched) {
    L.dims = Dims{uint32_t(name.x), uint32_t(name.y), uint32_t(name.z)};
    dims_from = "the file name";
  } else {
    fail(path + ": unknown dims: give " + spec.names.dims + " X,Y,Z, name the file NAME_XxYxZ_TYPE.raw or put a NAME.json sidecar beside it");
  }
  check_dims(L.dims, spec.dims ? spec.names.dims : path);
  if (spec.type) {
    L.type = *spec.type;
    type_from = spec.names.type;
  } else if (sc && sc->type) {
    L.type = *sc->type;
    type_from = sc->path;
  } else if (name.matched) {
    L.type = parse_voxel_type(name.type, path);
    type_from = "the file name";
  } else {
    fail(path + ": unknown voxel type: give " + spec.names.type + " uint8|uint16|int16|float32, name the file NAME_XxYxZ_TYPE.raw or put a "
                "NAME.json sidecar beside it");
  }
  if (sc && sc->steps)
    L.steps = *sc->steps;
  else if (name.matched)
    L.steps = name.t;
  if (spec.spacing)
    L.spacing = *spec.spacing;
  else if (sc && sc->spacing)
    L.spacing = *sc->spacing;
  L.big_endian = sc && sc->big_endian;
  if (sc) L.orientation.negative = sc->flip;

  if (sc && sc->bytes && *sc->bytes != size)
    fail(sc->path + ": says the data has " + std::to_string(*sc->bytes) + " bytes but " + path + " has " +
         std::to_string(size));
  uint64_t needed = checked_mul(checked_mul(L.dims.count(), voxel_size(L.type), path), L.steps, path);
  if (size != needed) {
    std::string from = "dims from " + dims_from + ", type from " + type_from;
    if (L.steps != 1) from += ", steps from " + (sc && sc->steps ? sc->path : std::string("the file name"));
    fail(path + ": file has " + std::to_string(size) + " bytes but " + describe(L.dims, L.type, L.steps) + " needs " +
         std::to_string(needed) + " (" + from + ")");
  }
  return L;
}

}  // namespace tvray::detail

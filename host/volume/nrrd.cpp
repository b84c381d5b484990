// NRRD: attached (.nrrd) or detached (.nhdr + data file) headers, raw or gzip
// encoding, 3-D volumes or 4-D time series with time as the last axis. The
// space directions give the spacing (their lengths) and, with 3 components
// (4 in a space with time), the orientation, converted to RAS+ from the
// 'space' (LPS, LAS, ...; scanner-xyz and 3D-*-handed as they are).
#include "host/volume/format.hpp"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <filesystem>
#include <map>

namespace tvray::detail {
namespace fs = std::filesystem;

namespace {

// One entry of 'space directions': a vector, or none.
struct SpaceDirection {
  bool none = false;
  double length = 0;
  std::vector<double> components;
};

// Reads "(a,b,c) none (d,e,f)" into one entry per axis.
std::vector<SpaceDirection> parse_space_directions(const std::string& value, const std::string& path) {
  std::vector<SpaceDirection> out;
  size_t i = 0;
  while (i < value.size()) {
    if (std::isspace(static_cast<unsigned char>(value[i]))) {
      ++i;
      continue;
    }
    if (value[i] == '(') {
      size_t close = value.find(')', i);
      if (close == std::string::npos) fail(path + ": malformed NRRD 'space directions': missing ')'");
      std::vector<double> comps;
      for (const std::string& c : split_any(value.substr(i + 1, close - i - 1), ",")) {
        double v;
        if (!parse_double(c, v) || !std::isfinite(v))
          fail(path + ": malformed NRRD 'space directions': '" + value + "'");
        comps.push_back(v);
      }
      double sum = 0;
      for (double v : comps) sum += v * v;
      double length = std::sqrt(sum);
      if (!std::isfinite(length) || length < 1e-150) {
        // Scaled by the largest component where the squares overflow (1e200
        // gave an infinite spacing) or underflow (a tiny vector, length 0).
        double big = 0;
        for (double v : comps) big = std::max(big, std::fabs(v));
        sum = 0;
        if (big > 0)
          for (double v : comps) sum += (v / big) * (v / big);
        length = big * std::sqrt(sum);
      }
      if (!std::isfinite(length))
        fail(path + ": NRRD 'space directions' has a vector too long for double precision: '" + value + "'");
      out.push_back({false, length, comps});
      i = close + 1;
    } else {
      size_t end = i;
      while (end < value.size() && !std::isspace(static_cast<unsigned char>(value[end]))) ++end;
      std::string word = value.substr(i, end - i);
      if (lower(word) != "none") fail(path + ": malformed NRRD 'space directions': '" + value + "'");
      out.push_back({true, -1, {}});
      i = end;
    }
  }
  return out;
}

// The signs that take a NRRD space's coordinates to RAS+, and whether it is
// anatomical; fails on a space NRRD does not define.
std::array<double, 3> space_to_ras(const std::string& space, const std::string& path, bool& anatomical) {
  std::string key = lower(space);
  if (key.size() > 5 && key.compare(key.size() - 5, 5, "-time") == 0) key.erase(key.size() - 5);
  anatomical = true;
  if (key == "right-anterior-superior" || key == "ras" || key == "rast") return {1, 1, 1};
  if (key == "left-posterior-superior" || key == "lps" || key == "lpst") return {-1, -1, 1};
  if (key == "left-anterior-superior" || key == "las" || key == "last") return {-1, 1, 1};
  anatomical = false;
  if (key == "scanner-xyz" || key == "3d-right-handed" || key == "3d-left-handed") return {1, 1, 1};
  fail(path + ": unknown NRRD space '" + space + "'");
}

}  // namespace

FileLayout describe_nrrd(const std::string& path, const SeriesSpec& spec) {
  uint64_t header_file_size = file_size_of(path);
  FilePtr in = open_read(path);
  // Lines are read with a cap, so a binary file misnamed .nrrd fails fast.
  const uint64_t kMaxHeader = 1 << 20;
  uint64_t pos = 0;
  auto read_line = [&](std::string& line) {
    line.clear();
    int c;
    while ((c = std::fgetc(in.get())) != EOF) {
      if (++pos > kMaxHeader) fail(path + ": NRRD header is longer than 1 MiB or lacks the blank line before the data");
      if (c == '\n') break;
      line += char(c);
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return c != EOF || !line.empty();
  };
  std::string line;
  read_line(line);
  if (line.size() != 8 || line.compare(0, 7, "NRRD000") != 0 || line[7] < '1' || line[7] > '9')
    fail(path + ": not a NRRD file (the first line must be NRRD0001..NRRD0005)");

  std::map<std::string, std::string> fields;
  bool blank_line = false;
  int line_no = 1;
  while (read_line(line)) {
    ++line_no;
    if (line.empty()) {
      blank_line = true;
      break;
    }
    if (line[0] == '#') continue;
    size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0)
      fail(path + ": malformed NRRD header line " + std::to_string(line_no) + ": '" + line + "'");
    if (colon + 1 < line.size() && line[colon + 1] == '=') continue;  // key:=value pairs carry no layout
    std::string key = lower(trim(line.substr(0, colon)));
    if (key == "datafile") key = "data file";
    if (fields.count(key)) fail(path + ": NRRD header has field '" + key + "' twice");
    fields[key] = trim(line.substr(colon + 1));
  }
  in.reset();
  uint64_t data_start = blank_line ? pos : header_file_size;

  auto need = [&](const char* key) -> const std::string& {
    auto it = fields.find(key);
    if (it == fields.end()) fail(path + ": NRRD header lacks the '" + std::string(key) + "' field");
    return it->second;
  };
  auto get_int = [&](const char* key, int64_t fallback, int64_t min) {
    auto it = fields.find(key);
    if (it == fields.end()) return fallback;
    int64_t v;
    if (!parse_i64(it->second, v) || v < min)
      fail(path + ": malformed NRRD '" + std::string(key) + "': '" + it->second + "'");
    return v;
  };

  FileLayout L;
  int64_t dimension;
  if (!parse_i64(need("dimension"), dimension)) fail(path + ": malformed NRRD 'dimension': '" + fields["dimension"] + "'");
  if (dimension != 3 && dimension != 4)
    fail(path + ": NRRD dimension " + std::to_string(dimension) +
         " is not supported (need 3, or 4 with time as the 4th axis)");
  L.type = parse_voxel_type(need("type"), path);

  std::vector<std::string> sizes = split_ws(need("sizes"));
  if (int64_t(sizes.size()) != dimension)
    fail(path + ": NRRD 'sizes' has " + std::to_string(sizes.size()) + " values but dimension is " +
         std::to_string(dimension));
  uint64_t n[4] = {1, 1, 1, 1};
  for (size_t i = 0; i < sizes.size(); ++i)
    if (!parse_u64(sizes[i], n[i]) || n[i] > UINT32_MAX)
      fail(path + ": malformed NRRD 'sizes': '" + fields["sizes"] + "'");
  if (n[3] == 0 || n[3] > uint64_t(INT_MAX)) fail(path + ": NRRD time axis has " + sizes.back() + " steps");
  L.dims = Dims{uint32_t(n[0]), uint32_t(n[1]), uint32_t(n[2])};
  check_dims(L.dims, path);
  L.steps = n[3];

  if (fields.count("kinds")) {
    std::vector<std::string> kinds = split_ws(fields["kinds"]);
    if (int64_t(kinds.size()) != dimension) fail(path + ": NRRD 'kinds' has " + std::to_string(kinds.size()) + " values but dimension is " + std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      std::string k = lower(kinds[size_t(i)]);
      if (k != "domain" && k != "space" && k != "none" && k != "???")
        fail(path + ": NRRD axis " + std::to_string(i) + " has kind '" + kinds[size_t(i)] +
             "'; only scalar volumes with x, y, z (and time as axis 3) are supported");
    }
  }

  std::string encoding = lower(need("encoding"));
  if (encoding == "raw") {
    L.gzip = false;
  } else if (encoding == "gzip" || encoding == "gz") {
    L.gzip = true;
  } else if (encoding == "ascii" || encoding == "text" || encoding == "txt" || encoding == "hex" ||
             encoding == "bzip2" || encoding == "bz2" || encoding == "zrl") {
    fail(path + ": NRRD encoding '" + encoding + "' is not supported (use raw or gzip)");
  } else {
    fail(path + ": unknown NRRD encoding '" + encoding + "'");
  }
  if (fields.count("endian")) {
    std::string e = lower(fields["endian"]);
    if (e != "little" && e != "big") fail(path + ": malformed NRRD 'endian': '" + fields["endian"] + "'");
    L.big_endian = e == "big";
  }

  // Space directions (their lengths) win over spacings; unknown spacings stay 1.
  if (fields.count("space directions")) {
    std::vector<SpaceDirection> dirs = parse_space_directions(fields["space directions"], path);
    if (int64_t(dirs.size()) != dimension)
      fail(path + ": NRRD 'space directions' has " + std::to_string(dirs.size()) + " entries but dimension is " +
           std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      if (dirs[size_t(i)].none) fail(path + ": NRRD 'space directions' gives no direction for spatial axis " + std::to_string(i));
      if (dirs[size_t(i)].length > 0) L.spacing[size_t(i)] = dirs[size_t(i)].length;
    }
    // Vectors of 3 components (4 with time) orient the volume; others give only spacings.
    const size_t n_comp = dirs[0].components.size();
    bool oriented = n_comp == 3 || n_comp == 4;
    for (int i = 0; i < 3; ++i) oriented = oriented && dirs[size_t(i)].components.size() == n_comp;
    if (oriented) {
      bool anatomical = false;
      std::array<double, 3> to_ras{1, 1, 1};
      if (fields.count("space")) to_ras = space_to_ras(fields["space"], path, anatomical);
      DirectionMatrix m{};
      for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) m[size_t(r)][size_t(c)] = to_ras[size_t(r)] * dirs[size_t(c)].components[size_t(r)];
      L.orientation = nearest_axes(m, anatomical, path, "NRRD 'space directions'");
    }
  } else if (fields.count("spacings")) {
    std::vector<std::string> sp = split_ws(fields["spacings"]);
    if (int64_t(sp.size()) != dimension)
      fail(path + ": NRRD 'spacings' has " + std::to_string(sp.size()) + " values but dimension is " +
           std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      double v;
      if (!parse_double(sp[size_t(i)], v)) fail(path + ": malformed NRRD 'spacings': '" + fields["spacings"] + "'");
      if (std::isfinite(v) && v != 0) L.spacing[size_t(i)] = std::fabs(v);
    }
  }

  int64_t line_skip = get_int("line skip", 0, 0);
  int64_t byte_skip = get_int("byte skip", 0, -1);

  if (fields.count("data file")) {
    const std::string& df = fields["data file"];
    std::vector<std::string> parts = split_ws(df);
    if (df == "LIST" || lower(df).rfind("list", 0) == 0 || (parts.size() >= 4 && parts[0].find('%') != std::string::npos))
      fail(path + ": NRRD 'data file' lists several files; only one data file is supported");
    fs::path p(df);
    if (p.is_relative()) p = fs::path(path).parent_path() / p;
    L.data_file = p.string();
    std::error_code ec;
    if (!fs::exists(L.data_file, ec)) fail(L.data_file + ": file not found (the data file of " + path + ")");
    L.offset = 0;
  } else {
    if (!blank_line) fail(path + ": NRRD header has no 'data file' and no blank line before attached data");
    L.data_file = path;
    L.offset = data_start;
  }
  uint64_t data_size = file_size_of(L.data_file);

  if (line_skip > 0) {
    FilePtr f = open_read(L.data_file);
    seek(f.get(), L.offset, L.data_file);
    for (int64_t lines = 0; lines < line_skip;) {
      int c = std::fgetc(f.get());
      if (c == EOF) fail(L.data_file + ": NRRD 'line skip' " + std::to_string(line_skip) + " runs past the end of the file");
      ++L.offset;
      if (c == '\n') ++lines;
    }
  }

  if (spec.dims && *spec.dims != L.dims)
    fail(path + ": " + spec.names.dims + " " + to_string(*spec.dims) + " differ from the NRRD header's sizes " + to_string(L.dims));
  if (spec.type && *spec.type != L.type)
    fail(path + ": " + spec.names.type + " " + voxel_type_name(*spec.type) + " differs from the NRRD header's type " +
         voxel_type_name(L.type));
  if (spec.spacing) L.spacing = *spec.spacing;

  uint64_t needed = checked_mul(checked_mul(L.dims.count(), voxel_size(L.type), path), L.steps, path);
  std::string where = L.data_file == path ? path : L.data_file + " (data of " + path + ")";
  if (!L.gzip) {
    if (byte_skip == -1) {
      // -1: the data are the last bytes of the file.
      if (data_size < needed || data_size - needed < L.offset)
        fail(where + ": file has " + std::to_string(data_size) + " bytes but " + describe(L.dims, L.type, L.steps) +
             " needs " + std::to_string(needed));
      L.offset = data_size - needed;
    } else {
      L.offset += uint64_t(byte_skip);
    }
    uint64_t avail = data_size > L.offset ? data_size - L.offset : 0;
    if (avail < needed)
      fail(where + ": has " + std::to_string(avail) + " bytes of data from byte " + std::to_string(L.offset) + " but " +
           describe(L.dims, L.type, L.steps) + " needs " + std::to_string(needed));
  } else {
    if (byte_skip < 0) fail(path + ": NRRD 'byte skip: -1' is not supported with gzip encoding");
    L.gzip_skip = uint64_t(byte_skip);
    // Inflating would read the voxels; here only check that a gzip (or zlib) stream starts.
    FilePtr f = open_read(L.data_file);
    seek(f.get(), L.offset, L.data_file);
    unsigned char magic[2] = {0, 0};
    size_t got = std::fread(magic, 1, 2, f.get());
    bool is_gzip = got == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    bool is_zlib = got == 2 && (magic[0] & 0x0f) == 8 && ((magic[0] << 8) | magic[1]) % 31 == 0;
    if (!is_gzip && !is_zlib) fail(where + ": gzip-encoded data do not start with a gzip header at byte " + std::to_string(L.offset));
  }
  return L;
}

}  // namespace tvray::detail

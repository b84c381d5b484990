#pragma once
// What the fuzz targets share: a scratch folder for the files a loader must
// open, gzip, and the checks every target makes of what a parser returns.
// A parser may reject its input only with a one-line tvray::Error; any other
// exception, a crash or a sanitizer report is a bug (libFuzzer stops on all).
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "tvray/base/error.hpp"
#include "tvray/base/printable_text.hpp"

namespace tvray::fuzz {

// One folder per process (libFuzzer's -jobs run several), under $TMPDIR or
// /tmp (scripts/fuzz.sh sets /dev/shm: on disk the file targets run 5x slower).
inline const std::string& scratch_dir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string d = std::string(tmp && *tmp ? tmp : "/tmp") + "/tvray-fuzz-" + std::to_string(getpid());
    std::system(("mkdir -p '" + d + "'").c_str());
    return d;
  }();
  return dir;
}

inline std::string scratch(const std::string& name) { return scratch_dir() + "/" + name; }

inline void write_file(const std::string& path, const uint8_t* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}
inline void write_file(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file(path, bytes.data(), bytes.size());
}

// gzip format (windowBits 15+16), as NRRD gzip encoding and .nii.gz use.
inline std::vector<uint8_t> gzip(const uint8_t* data, size_t size) {
  z_stream zs{};
  if (deflateInit2(&zs, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) std::abort();
  std::vector<uint8_t> out(deflateBound(&zs, uLong(size)) + 64);
  zs.next_in = const_cast<Bytef*>(data);
  zs.avail_in = uInt(size);
  zs.next_out = out.data();
  zs.avail_out = uInt(out.size());
  if (deflate(&zs, Z_FINISH) != Z_STREAM_END) std::abort();
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// A rejection must be one line of printable text: printable_text changes nothing.
inline void check_message(const char* what) {
  const std::string m = what;
  if (m.empty() || printable_text(m) != m) {
    std::fprintf(stderr, "error message is not one printable line: %s\n", printable_text(m).c_str());
    std::abort();
  }
}

// Runs `parse`; a tvray::Error is a fine answer, checked for its one line.
template <class F>
void expect_clean(F&& parse) {
  try {
    parse();
  } catch (const tvray::Error& e) {
    check_message(e.what());
  }
}

[[noreturn]] inline void broken(const std::string& what) {
  std::fprintf(stderr, "invariant broken: %s\n", what.c_str());
  std::abort();
}

}  // namespace tvray::fuzz

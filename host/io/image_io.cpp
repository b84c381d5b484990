// Image output: PNG/EXR through OpenImageIO when built with it, raw RGBA
// float32 + JSON sidecar always. Every file goes to a temporary name in its
// own folder first and is renamed into place, so readers (and a killed run)
// never see a truncated image.
#include "tvray/io/image_io.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tvray/base/error.hpp"

#if TVRAY_WITH_OIIO
#include <OpenImageIO/imageio.h>
#endif

namespace fs = std::filesystem;

namespace tvray {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Extension of the last path component without the dot, lower case; "" if none.
// A leading dot (".hidden") is not an extension.
std::string extension_of(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  return ext.empty() ? std::string() : lower(ext.substr(1));
}

std::string folder_of(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::string supported_list() {
#if TVRAY_WITH_OIIO
  return ".png, .jpg, .tif, .exr, .raw";
#else
  return ".raw (this build has no OpenImageIO, so no .png or .exr)";
#endif
}

// Unique per process and per call, so concurrent writers never share a temp.
std::string temp_path_for(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  fs::path p(path);
  std::string name = "." + p.filename().string() + ".tmp-" + std::to_string(long(::getpid())) + "-" +
                     std::to_string(counter.fetch_add(1));
  return (p.parent_path() / name).string();
}

// Removes the temporaries it holds unless released: every failure path,
// exceptions included, cleans up.
struct TempFiles {
  std::vector<std::string> paths;
  ~TempFiles() {
    for (const auto& p : paths) std::remove(p.c_str());
  }
  void release() { paths.clear(); }
};

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw Error("cannot write image '" + path + "': " + reason);
}

std::string errno_text() { return std::strerror(errno); }

// Writes `size` bytes to `file` and checks every step, fclose included (the
// error for a full disk often only shows there).
void write_file(const std::string& file, const void* data, size_t size, const std::string& target) {
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) fail(target, "cannot create a file in folder '" + folder_of(target) + "': " + errno_text());
  bool ok = size == 0 || std::fwrite(data, 1, size, f) == size;
  int saved = errno;
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    saved = errno;
  }
  if (!ok) fail(target, std::string("write failed: ") + std::strerror(saved));
}

void rename_into_place(const std::string& from, const std::string& to, const std::string& target) {
  if (std::rename(from.c_str(), to.c_str()) != 0)
    fail(target, "cannot rename the temporary file to '" + to + "': " + errno_text());
}

bool host_is_little_endian() {
  const uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void write_raw(const Image& image, const std::string& path) {
  TempFiles temps;
  std::string json_path = raw_sidecar_path(path);
  std::string raw_tmp = temp_path_for(path), json_tmp = temp_path_for(json_path);
  temps.paths = {raw_tmp, json_tmp};

  // The format is little endian whatever the host is.
  std::vector<unsigned char> bytes(image.rgba.size() * 4);
  std::memcpy(bytes.data(), image.rgba.data(), bytes.size());
  if (!host_is_little_endian())
    for (size_t i = 0; i < bytes.size(); i += 4) {
      std::swap(bytes[i], bytes[i + 3]);
      std::swap(bytes[i + 1], bytes[i + 2]);
    }
  write_file(raw_tmp, bytes.data(), bytes.size(), path);

  nlohmann::json meta = {{"width", image.width},  {"height", image.height},       {"channels", 4},
                         {"type", "float32"},     {"premultiplied", true},        {"origin", "top-left"},
                         {"endian", "little"},    {"data", fs::path(path).filename().string()}};
  if (!image.description.empty()) meta["description"] = image.description;
  std::string text = meta.dump(2) + "\n";
  write_file(json_tmp, text.data(), text.size(), path);

  // Sidecar first: once the .raw appears, its description is already there.
  rename_into_place(json_tmp, json_path, path);
  rename_into_place(raw_tmp, path, path);
  temps.release();
}

#if TVRAY_WITH_OIIO
// `format` is OIIO's format name: the temporary's name has no usable extension.
void write_oiio(const std::string& format, OIIO::ImageSpec spec, OIIO::TypeDesc data_type, const void* data,
                const std::string& path, const std::string& description) {
  if (!description.empty()) {
    // OpenImageIO keeps every string attribute value for good (ustring):
    // where the format keeps custom attributes, the part a run shares goes
    // into ImageDescription (one string per run) and the frame's own part
    // apart, so a long series does not grow the process by a description a
    // frame.
    const nlohmann::json j = nlohmann::json::parse(description, nullptr, false);
    if ((format == "png" || format == "openexr") && j.is_object() && j.contains("frame")) {
      nlohmann::json common = j;
      common.erase("frame");
      spec.attribute("ImageDescription", common.dump());
      spec.attribute("tvray:frame", j["frame"].dump());
    } else {
      spec.attribute("ImageDescription", description);
    }
  }
  spec.attribute("Software", "tvray");
  TempFiles temps;
  std::string tmp = temp_path_for(path);
  temps.paths = {tmp};

  auto out = OIIO::ImageOutput::create(format);
  if (!out) fail(path, "OpenImageIO has no " + format + " writer: " + OIIO::geterror());
  if (!out->open(tmp, spec)) {
    std::string why = out->geterror();
    // A missing or read-only folder is the common case; say which folder.
    if (std::FILE* probe = std::fopen(tmp.c_str(), "ab")) {
      std::fclose(probe);
    } else {
      why = "cannot create a file in folder '" + folder_of(path) + "': " + errno_text() +
            (why.empty() ? "" : " (" + why + ")");
    }
    fail(path, why.empty() ? "OpenImageIO could not open the file" : why);
  }
  bool ok = out->write_image(data_type, data);
  std::string why = ok ? "" : out->geterror();
  if (!out->close() && ok) {
    ok = false;
    why = out->geterror();
  }
  if (!ok) fail(path, why.empty() ? "OpenImageIO write failed" : why);
  out.reset();
  rename_into_place(tmp, path, path);
  temps.release();
}

// 8-bit frames (PNG, JPEG, TIFF): the premultiplied colour over an opaque
// background, out = C + (1 - A) * bg; with no background (transparent) the
// straight colour and its alpha, which JPEG cannot hold.
void write_8bit(const std::string& format, const Image& image, const std::string& path, const float background[3]) {
  if (!background) {
    if (format == "jpeg") fail(path, "JPEG has no alpha channel: give an opaque background, or write .png or .tif");
    OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
    spec.alpha_channel = 3;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // straight colour, as PNG defines it
    if (format == "tiff") spec.attribute("compression", "zip");
    const std::vector<uint8_t> rgba = display_rgba8(image);
    return write_oiio(format, spec, OIIO::TypeDesc::UINT8, rgba.data(), path, image.description);
  }
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  if (format == "jpeg") spec.attribute("CompressionQuality", 95);
  if (format == "tiff") spec.attribute("compression", "zip");
  if (!image.rgb8.empty()) {  // the renderer's display bytes (kernels/display.cl)
    for (int c = 0; c < 3; ++c)
      if (image.display_background[c] != background[c])
        fail(path, "the frame's display bytes are over another background than the one asked for");
    return write_oiio(format, spec, OIIO::TypeDesc::UINT8, image.rgb8.data(), path, image.description);
  }
  const std::vector<uint8_t> rgb = display_rgb8(image, background);
  write_oiio(format, spec, OIIO::TypeDesc::UINT8, rgb.data(), path, image.description);
}

void write_exr(const Image& image, const std::string& path) {
  // Half is plenty for display-referred colour and halves the file size.
  OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::HALF);
  spec.alpha_channel = 3;
  spec.attribute("compression", "zip");
  write_oiio("openexr", spec, OIIO::TypeDesc::FLOAT, image.rgba.data(), path, image.description);
}

// OpenImageIO's writer for an 8-bit extension; "" for any other.
std::string eight_bit_format(const std::string& ext) {
  if (ext == "png") return "png";
  if (ext == "jpg" || ext == "jpeg") return "jpeg";
  if (ext == "tif" || ext == "tiff") return "tiff";
  return "";
}
#endif

}  // namespace

std::string expand_output_pattern(const std::string& pattern, int step, bool series) {
  auto bad = [&](const std::string& why) -> Error {
    return Error("output pattern '" + pattern + "': " + why);
  };
  if (step < 0) throw bad("negative time step " + std::to_string(step));

  std::string out, number = std::to_string(step);
  int placeholders = 0;
  auto pad = [&](size_t width, char fill) {
    return number.size() >= width ? number : std::string(width - number.size(), fill) + number;
  };
  for (size_t i = 0; i < pattern.size();) {
    char c = pattern[i];
    if (c == '%') {
      if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
        out += '%';
        i += 2;
        continue;
      }
      // %d, %Nd, %0Nd: the only conversions a frame number needs.
      size_t j = i + 1;
      bool zero = false;
      if (j < pattern.size() && pattern[j] == '0') {
        zero = true;
        ++j;
      }
      size_t width = 0, digits = 0;
      while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) {
        width = width * 10 + size_t(pattern[j] - '0');
        if (++digits > 2) throw bad("field width too large");
        ++j;
      }
      if (j >= pattern.size() || pattern[j] != 'd')
        throw bad("unsupported conversion '" + pattern.substr(i, j - i + 1) +
                  "' (use %d or %0Nd for the step, %% for a percent sign)");
      if (++placeholders > 1) throw bad("more than one step placeholder");
      out += pad(width, zero ? '0' : ' ');
      i = j + 1;
    } else if (c == '#') {
      size_t j = i;
      while (j < pattern.size() && pattern[j] == '#') ++j;
      if (++placeholders > 1) throw bad("more than one step placeholder");
      out += pad(j - i, '0');
      i = j;
    } else {
      out += c;
      ++i;
    }
  }
  if (placeholders == 1) return out;
  if (!series) return out;

  // No placeholder but several steps: number the files before the extension.
  fs::path p(out);
  std::string stem = p.stem().string(), ext = p.extension().string();
  fs::path named = p.parent_path() / (stem + "_" + pad(4, '0') + ext);
  return named.string();
}

bool image_format_supported(const std::string& extension) {
  std::string ext = lower(extension);
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  if (ext == "raw") return true;
#if TVRAY_WITH_OIIO
  if (ext == "exr" || !eight_bit_format(ext).empty()) return true;
#endif
  return false;
}

bool image_format_is_8bit(const std::string& extension) {
  std::string ext = lower(extension);
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  return ext == "png" || ext == "jpg" || ext == "jpeg" || ext == "tif" || ext == "tiff";
}

std::string read_image_description(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "";
  if (extension_of(path) == "raw") {
    std::FILE* f = std::fopen(raw_sidecar_path(path).c_str(), "rb");
    if (!f) return "";
    std::string text;
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
    std::fclose(f);
    const nlohmann::json meta = nlohmann::json::parse(text, nullptr, false);
    return meta.is_object() && meta.contains("description") && meta["description"].is_string()
               ? meta["description"].get<std::string>()
               : "";
  }
#if TVRAY_WITH_OIIO
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    OIIO::geterror();  // clear it: an unreadable frame just has no settings
    return "";
  }
  const std::string text = in->spec().get_string_attribute("ImageDescription");
  const std::string frame = in->spec().get_string_attribute("tvray:frame");
  if (frame.empty()) return text;
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  const nlohmann::json f = nlohmann::json::parse(frame, nullptr, false);
  if (!j.is_object() || f.is_discarded()) return text;
  j["frame"] = f;
  return j.dump();
#else
  return "";
#endif
}

std::string raw_sidecar_path(const std::string& raw_path) {
  return fs::path(raw_path).replace_extension(".json").string();
}

void write_image(const Image& image, const std::string& path, const float background[3]) {
  if (image.width <= 0 || image.height <= 0)
    fail(path, "empty image (" + std::to_string(image.width) + "x" + std::to_string(image.height) + ")");
  if (fs::path(path).filename().empty()) fail(path, "the path names no file");
  std::string ext = extension_of(path);
  const size_t pixels = size_t(image.width) * size_t(image.height);
  if (image_format_is_8bit(ext) && image.rgba.empty() && !image.rgb8.empty()) {
    if (!background) fail(path, "only display bytes were read back, but a transparent background needs the alpha");
    if (image.rgb8.size() != pixels * 3)
      fail(path, "display buffer holds " + std::to_string(image.rgb8.size()) + " bytes, expected 3*" +
                     std::to_string(image.width) + "*" + std::to_string(image.height));
  } else if (image.rgba.size() != pixels * 4) {
    fail(path, "pixel buffer holds " + std::to_string(image.rgba.size()) + " floats, expected 4*" +
                   std::to_string(image.width) + "*" + std::to_string(image.height) +
                   (image.rgba.empty() && !image.rgb8.empty() ? " (only display bytes were read back: an 8-bit format only)" : ""));
  }

  if (ext == "raw") return write_raw(image, path);
  if (ext == "exr" || image_format_is_8bit(ext)) {
#if TVRAY_WITH_OIIO
    if (ext != "exr") return write_8bit(eight_bit_format(ext), image, path, background);
    return write_exr(image, path);
#else
    fail(path, "this build has no OpenImageIO (TVRAY_WITH_OIIO=OFF), so it cannot write ." + ext +
                   "; use a .raw output instead");
#endif
  }
  fail(path, "unknown image format '" + (ext.empty() ? std::string("(no extension)") : "." + ext) +
                 "'; supported: " + supported_list());
}

void ensure_output_folder(const std::string& path) {
  std::string folder = folder_of(path);
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    fs::create_directories(folder, ec);
    // create_directories reports no error when the last part exists as a file.
    if (ec || !fs::is_directory(folder))
      throw Error("cannot create output folder '" + folder + "': " +
                  (ec ? ec.message() : std::string("a file of that name is in the way")));
  }
  // Permission bits say nothing for root or on read-only mounts: try it.
  std::string probe = (fs::path(folder) / (".tvray-write-probe-" + std::to_string(long(::getpid())))).string();
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) throw Error("output folder '" + folder + "' is not writable: " + errno_text());
  std::fclose(f);
  std::remove(probe.c_str());
}

namespace {

// The writer's process id in a temporary's name (".NAME.tmp-PID-N", the
// folder probe ".tvray-write-probe-PID"); 0 for any other name.
long writer_pid(const std::string& name) {
  auto digits = [](const std::string& s) {
    return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
  };
  const std::string probe = ".tvray-write-probe-";
  if (name.rfind(probe, 0) == 0) {
    const std::string pid = name.substr(probe.size());
    return digits(pid) && pid.size() < 10 ? std::stol(pid) : 0;
  }
  const size_t tmp = name.rfind(".tmp-");
  if (name.empty() || name[0] != '.' || tmp == std::string::npos) return 0;
  const std::string rest = name.substr(tmp + 5);
  const size_t dash = rest.find('-');
  if (dash == std::string::npos) return 0;
  const std::string pid = rest.substr(0, dash);
  return digits(pid) && digits(rest.substr(dash + 1)) && pid.size() < 10 ? std::stol(pid) : 0;
}

}  // namespace

int remove_stale_temporaries(const std::string& folder) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const long pid = writer_pid(entry.path().filename().string());
    // Only a writer that is gone: a live one (this process, a concurrent
    // run) is still writing its temporary.
    if (pid <= 0 || pid == long(::getpid()) || ::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    if (entry.is_regular_file(rm) && fs::remove(entry.path(), rm)) ++removed;
  }
  return removed;
}

}  // namespace tvray

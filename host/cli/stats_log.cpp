#include "stats_log.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <vector>

#include "tvray/base/error.hpp"

namespace tvray {

namespace {

std::string errno_text() { return std::strerror(errno); }

}  // namespace

long truncate_torn_last_line(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR);
  if (fd < 0) {
    if (errno == ENOENT) return 0;
    throw Error(path + ": cannot open the stats file: " + errno_text());
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || st.st_size == 0) {
    ::close(fd);
    return 0;
  }
  // Backwards in blocks to the last newline: a record is a few KiB, the file may be long.
  const off_t size = st.st_size;
  std::vector<char> block(1 << 16);
  off_t end = size, keep = 0;
  bool found = false;
  while (end > 0 && !found) {
    const off_t begin = end > off_t(block.size()) ? end - off_t(block.size()) : 0;
    const ssize_t n = ::pread(fd, block.data(), size_t(end - begin), begin);
    if (n != ssize_t(end - begin)) {
      ::close(fd);
      throw Error(path + ": cannot read the stats file: " + errno_text());
    }
    for (ssize_t i = n - 1; i >= 0; --i)
      if (block[size_t(i)] == '\n') {
        keep = begin + i + 1;
        found = true;
        break;
      }
    end = begin;
  }
  const long dropped = long(size - keep);
  if (dropped > 0 && ::ftruncate(fd, keep) != 0) {
    ::close(fd);
    throw Error(path + ": cannot cut the interrupted last line of the stats file: " + errno_text());
  }
  ::close(fd);
  return dropped;
}

StatsLog::StatsLog(const std::string& path) : path_(path) {
  if (path == "-") {
    fd_ = STDOUT_FILENO;
    return;
  }
  dropped_ = truncate_torn_last_line(path);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(path + ": cannot open the stats file for writing: " + errno_text());
  owns_fd_ = true;
}

StatsLog::~StatsLog() {
  if (owns_fd_) ::close(fd_);
}

void StatsLog::append(const std::string& line) {
  const std::string record = line + "\n";
  if (!owns_fd_) {  // stdout: through std::cout, which the command's other output shares
    std::cout.write(record.data(), std::streamsize(record.size()));
    std::cout.flush();
    if (!std::cout) throw Error("stdout: cannot write the stats record");
    return;
  }
  size_t done = 0;
  while (done < record.size()) {
    const ssize_t n = ::write(fd_, record.data() + done, record.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(path_ + ": cannot write the stats record: " + errno_text());
    done += size_t(n);
  }
}

std::string rank_part_path(const std::string& base, int rank) { return base + ".rank-" + std::to_string(rank); }

int merge_rank_parts(const std::string& base, StatsLog& log) {
  namespace fs = std::filesystem;
  const fs::path b(base);
  const fs::path folder = b.parent_path().empty() ? fs::path(".") : b.parent_path();
  const std::string prefix = b.filename().string() + ".rank-";
  std::vector<fs::path> parts;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.size() > prefix.size() &&
        name.find_first_not_of("0123456789", prefix.size()) == std::string::npos)
      parts.push_back(entry.path());
  }
  std::sort(parts.begin(), parts.end());
  struct Record {
    long step;
    size_t order;
    std::string line;
  };
  std::vector<Record> records;
  for (const fs::path& part : parts) {
    std::ifstream in(part, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text.erase(text.find_last_of('\n') + 1);  // a killed rank's torn last line
    size_t at = 0;
    while (at < text.size()) {
      const size_t end = text.find('\n', at);
      std::string line = text.substr(at, end - at);
      at = end + 1;
      const nlohmann::json rec = nlohmann::json::parse(line, nullptr, false);
      if (rec.is_discarded() || !rec.is_object()) continue;
      const long step = rec.contains("step") && rec["step"].is_number_integer() ? rec["step"].get<long>() : -1;
      records.push_back({step, records.size(), std::move(line)});
    }
  }
  std::stable_sort(records.begin(), records.end(), [](const Record& a, const Record& b) { return a.step < b.step; });
  for (const Record& r : records) log.append(r.line);
  for (const fs::path& part : parts) fs::remove(part, ec);
  return int(records.size());
}

}  // namespace tvray

#include "stats_log.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <vector>

#include "tvray/error.hpp"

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

}  // namespace tvray

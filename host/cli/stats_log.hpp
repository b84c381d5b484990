// The JSON-lines stats file of `tvray render`: one record per finished frame,
// appended across runs, and whole lines only even after a SIGKILL.
#pragma once

#include <string>

namespace tvray {

class StatsLog {
 public:
  // `path` "-" writes to stdout. A file is opened for appending; a last line
  // without its newline (a run killed inside a write: the kernel may stop a
  // write() between pages) is cut off first, and `dropped_bytes()` says how
  // much. Throws tvray::Error naming the file.
  explicit StatsLog(const std::string& path);
  ~StatsLog();
  StatsLog(const StatsLog&) = delete;
  StatsLog& operator=(const StatsLog&) = delete;

  // Appends `line` and a newline in one write.
  void append(const std::string& line);
  long dropped_bytes() const { return dropped_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  bool owns_fd_ = false;
  long dropped_ = 0;
};

// The stats part a rank of a multi-rank run writes: `base`.rank-R.
std::string rank_part_path(const std::string& base, int rank);
// Appends the whole records of every `base`.rank-* part to `log` in step
// order (a record's "step"; ties keep their order) and removes the parts;
// returns the records moved. Rank 0 runs it after the ranks are done, and
// before a run starts for the parts a failed run left.
int merge_rank_parts(const std::string& base, StatsLog& log);

// Cuts `path` back to just after its last newline; returns the bytes removed
// (0 when the file ends with a newline, is empty or does not exist).
long truncate_torn_last_line(const std::string& path);

}  // namespace tvray

// Reading a raw step at disk speed: several preads in flight over pieces of
// a few MiB, straight into the caller's memory, each piece fixed (byte
// order, non-finite floats) by the thread that read it while it is still
// in cache. One thread reads from the page cache at about 10 GB/s; the
// machine's memory bandwidth needs several.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "host/volume/format.hpp"

namespace tvray {

int default_read_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return int(std::clamp(n == 0 ? 1u : n, 1u, 16u));
}

namespace detail {

namespace {

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

uint64_t read_raw_pieces(const std::string& file, uint64_t offset, uint8_t* dst, uint64_t n, VoxelType stored,
                         bool swap, const ReadOptions& options, int* threads_used, const PieceVisitor& visit) {
  Fd f;
  f.fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (f.fd < 0) fail(file + ": cannot open (" + std::strerror(errno) + ")");
  // A file cut after the series was opened names its sizes before any read.
  struct stat st {};
  if (::fstat(f.fd, &st) == 0 && uint64_t(st.st_size) < offset + n)
    fail(file + ": ends early: a step of " + std::to_string(n) + " bytes at byte " + std::to_string(offset) +
         " has only " + std::to_string(uint64_t(st.st_size) > offset ? uint64_t(st.st_size) - offset : 0) +
         " (was the file changed after opening?)");
  const size_t vsize = voxel_size(stored);
  // Whole voxels per piece, so every piece can be fixed on its own.
  const uint64_t piece = std::max<uint64_t>(options.piece_bytes / vsize, 1) * vsize;
  const uint64_t pieces = (n + piece - 1) / piece;
  const int threads = int(std::clamp<uint64_t>(options.threads > 0 ? uint64_t(options.threads)
                                                                     : uint64_t(default_read_threads()),
                                               1, std::max<uint64_t>(pieces, 1)));
  if (threads_used) *threads_used = threads;
  std::atomic<uint64_t> next{0}, nonfinite{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    try {
      std::vector<uint8_t> own;  // without `dst`: this thread's piece
      if (!dst) own.resize(size_t(std::min(piece, n)));
      for (uint64_t k; !failed && (k = next++) < pieces;) {
        const uint64_t begin = k * piece, size = std::min(piece, n - begin);
        uint8_t* to = dst ? dst + begin : own.data();
        for (uint64_t done = 0; done < size;) {
          const ssize_t got = ::pread(f.fd, to + done, size_t(size - done), off_t(offset + begin + done));
          if (got < 0 && errno == EINTR) continue;
          if (got < 0) fail(file + ": read error at byte " + std::to_string(offset + begin + done) + " (" +
                            std::strerror(errno) + ")");
          if (got == 0)
            fail(file + ": ends early: a step of " + std::to_string(n) + " bytes at byte " + std::to_string(offset) +
                 " has only " + std::to_string(begin + done) + " (was the file changed after opening?)");
          done += uint64_t(got);
        }
        nonfinite += fix_voxels(to, size / vsize, stored, swap);
        if (visit) visit(to, size / vsize);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };
  if (threads == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(size_t(threads - 1));
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
  return nonfinite;
}

}  // namespace detail
}  // namespace tvray

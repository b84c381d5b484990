#pragma once
// Frames written beside the render: a bounded queue of finished images that
// worker threads encode and write (write_image: a temporary name, renamed
// whole), so the next step's render never waits for PNG encoding or the
// disk unless the queue is full.
#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tvray/base/image.hpp"

namespace tvray {

class FrameWriter {
 public:
  // Called on a writer thread once the frame is in place, in the order the
  // frames were submitted; `write_ms` is its encoding and writing.
  using Written = std::function<void(double write_ms)>;

  // `threads` 0 writes on the caller's thread inside submit() (no queue);
  // `queue_depth` frames may wait beside those being written; no
  // `background`: 8-bit frames keep their alpha (write_image).
  FrameWriter(int threads, int queue_depth, const std::optional<std::array<float, 3>>& background);
  ~FrameWriter();  // finishes what was submitted; errors are lost: call finish()
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  // Queues a frame, blocking while the queue is full. Throws the error of a
  // frame that failed to write (later frames are then not written).
  void submit(Image image, std::string path, Written written);
  // Waits until every submitted frame is written and reported; throws the
  // first write's error.
  void finish();
  int threads() const { return int(workers_.size()); }

 private:
  struct Job {
    uint64_t sequence = 0;
    Image image;
    std::string path;
    Written written;
  };
  void work();
  void write(Job& job);
  void rethrow_locked();

  std::optional<std::array<float, 3>> background_;
  size_t queue_depth_ = 1;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Job> queue_;
  uint64_t submitted_ = 0, reported_ = 0;  // sequences handed out, and reported in order
  bool closing_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> workers_;
};

}  // namespace tvray

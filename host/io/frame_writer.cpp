#include "tvray/io/frame_writer.hpp"

#include <algorithm>
#include <chrono>

#include "tvray/io/image_io.hpp"

namespace tvray {

FrameWriter::FrameWriter(int threads, int queue_depth, const std::optional<std::array<float, 3>>& background)
    : background_(background), queue_depth_(size_t(std::max(queue_depth, 1))) {
  for (int t = 0; t < threads; ++t) workers_.emplace_back([this] { work(); });
}

FrameWriter::~FrameWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  changed_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void FrameWriter::rethrow_locked() {
  if (error_) std::rethrow_exception(error_);
}

void FrameWriter::write(Job& job) {
  const auto start = std::chrono::steady_clock::now();
  write_image(job.image, job.path, background_ ? background_->data() : nullptr);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  job.image = Image{};  // its memory goes before the report waits its turn
  if (job.written) job.written(ms);
}

void FrameWriter::submit(Image image, std::string path, Written written) {
  if (workers_.empty()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      rethrow_locked();
    }
    Job job{submitted_++, std::move(image), std::move(path), std::move(written)};
    write(job);
    ++reported_;
    return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return error_ || queue_.size() < queue_depth_; });
  rethrow_locked();
  queue_.push_back(Job{submitted_++, std::move(image), std::move(path), std::move(written)});
  lock.unlock();
  changed_.notify_all();
}

void FrameWriter::finish() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return reported_ == submitted_; });
  rethrow_locked();
}

void FrameWriter::work() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return closing_ || !queue_.empty(); });
      if (queue_.empty()) return;  // closing, nothing left
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    changed_.notify_all();  // room in the queue
    std::exception_ptr failed;
    double ms = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const bool skip = bool(error_);  // after a failure nothing more is written
      lock.unlock();
      if (!skip) try {
          const auto start = std::chrono::steady_clock::now();
          write_image(job.image, job.path, background_ ? background_->data() : nullptr);
          ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        } catch (...) {
          failed = std::current_exception();
        }
      job.image = Image{};
      lock.lock();
      if (failed && !error_) error_ = failed;
      // Reports go out in submission order, so the stats stay in step order.
      changed_.wait(lock, [&] { return reported_ == job.sequence; });
      const bool report = !skip && !failed && job.written;
      lock.unlock();
      if (report) {
        try {
          job.written(ms);
        } catch (...) {
          lock.lock();
          if (!error_) error_ = std::current_exception();
          lock.unlock();
        }
      }
      lock.lock();
      ++reported_;
    }
    changed_.notify_all();
  }
}

}  // namespace tvray

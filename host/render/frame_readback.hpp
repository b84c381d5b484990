#pragma once
// How a frame comes back to the host (host/render/frame_readback.cpp):
// pinned host memory mapped once and kept from frame to frame (on GPUs a
// read into pageable memory goes through the driver's bounce buffers at a
// fraction of the bus's speed, and fresh vectors per frame add page faults),
// and the 8-bit display conversion of kernels/display.cl.
#include <cstddef>

#include "tvray/device/opencl.hpp"

namespace tvray {

// A CL_MEM_ALLOC_HOST_PTR buffer mapped for reading and writing on the
// context's queue while it lives; unmapped when replaced or destroyed.
class PinnedHost {
 public:
  PinnedHost() = default;
  PinnedHost(ClContext& cl, size_t bytes, const char* what);
  ~PinnedHost();
  PinnedHost(PinnedHost&& other) noexcept;
  PinnedHost& operator=(PinnedHost&& other) noexcept;
  PinnedHost(const PinnedHost&) = delete;
  PinnedHost& operator=(const PinnedHost&) = delete;
  void* data() const { return ptr_; }

 private:
  void release() noexcept;
  ClContext* cl_ = nullptr;
  cl::Buffer buffer_;
  void* ptr_ = nullptr;
};

// kernels/display.cl over `pixels` float4 pixels of `image` into `rgb8` (3
// bytes a pixel over `background`); waits for it and returns its ms.
double enqueue_display(ClContext& cl, const cl::Buffer& image, const cl::Buffer& rgb8, size_t pixels,
                       const float background[3]);

}  // namespace tvray

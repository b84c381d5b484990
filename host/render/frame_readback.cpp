#include "host/render/frame_readback.hpp"

#include <utility>

#include "tvray/render/renderer.hpp"

namespace tvray {

PinnedHost::PinnedHost(ClContext& cl, size_t bytes, const char* what) : cl_(&cl) {
  buffer_ = cl.buffer(CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, bytes, what);
  cl_int err = CL_SUCCESS;
  ptr_ = cl.queue().enqueueMapBuffer(buffer_, CL_TRUE, CL_MAP_READ | CL_MAP_WRITE, 0, bytes, nullptr, nullptr, &err);
  cl_check(err, "clEnqueueMapBuffer", what);
}

PinnedHost::~PinnedHost() { release(); }

PinnedHost::PinnedHost(PinnedHost&& other) noexcept
    : cl_(other.cl_), buffer_(std::move(other.buffer_)), ptr_(std::exchange(other.ptr_, nullptr)) {}

PinnedHost& PinnedHost::operator=(PinnedHost&& other) noexcept {
  if (this != &other) {
    release();
    cl_ = other.cl_;
    buffer_ = std::move(other.buffer_);
    ptr_ = std::exchange(other.ptr_, nullptr);
  }
  return *this;
}

void PinnedHost::release() noexcept {
  if (!ptr_) return;
  try {
    cl_->queue().enqueueUnmapMemObject(buffer_, ptr_);
  } catch (...) {  // a destructor reports nothing; the buffer goes with the context
  }
  ptr_ = nullptr;
}

double enqueue_display(ClContext& cl, const cl::Buffer& image, const cl::Buffer& rgb8, size_t pixels,
                       const float background[3]) {
  cl::Kernel d = cl.make_kernel("display.cl", "display_rgb8");
  int arg = 0;
  const cl_int zero = 0, n = cl_int(pixels);
  cl_check(d.setArg(arg++, image), "clSetKernelArg", "display image");
  cl_check(d.setArg(arg++, rgb8), "clSetKernelArg", "display bytes");
  for (int c = 0; c < 3; ++c) cl_check(d.setArg(arg++, background[c]), "clSetKernelArg", "display background");
  cl_check(d.setArg(arg++, zero), "clSetKernelArg", "display zero");
  cl_check(d.setArg(arg++, n), "clSetKernelArg", "display pixels");
  cl::Event converted;
  cl_check(cl.queue().enqueueNDRangeKernel(d, cl::NullRange, cl::NDRange((pixels + 63) / 64 * 64), cl::NDRange(64),
                                           nullptr, &converted),
           "clEnqueueNDRangeKernel", "display_rgb8");
  return ClContext::event_ms(converted);  // waits for it
}

std::vector<uint8_t> display_rgb8_on_device(ClContext& cl, const Image& image, const float background[3]) {
  const size_t pixels = image.rgba.size() / 4;
  if (pixels == 0) return {};
  cl::Buffer in = cl.buffer(CL_MEM_READ_ONLY, pixels * 4 * sizeof(float), "display test image");
  cl::Buffer out = cl.buffer(CL_MEM_WRITE_ONLY, pixels * 3, "display test bytes");
  cl_check(cl.queue().enqueueWriteBuffer(in, CL_TRUE, 0, pixels * 4 * sizeof(float), image.rgba.data()),
           "clEnqueueWriteBuffer", "display test image");
  enqueue_display(cl, in, out, pixels, background);
  std::vector<uint8_t> rgb(pixels * 3);
  cl_check(cl.queue().enqueueReadBuffer(out, CL_TRUE, 0, rgb.size(), rgb.data()), "clEnqueueReadBuffer",
           "display test bytes");
  return rgb;
}

}  // namespace tvray

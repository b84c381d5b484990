#pragma once
// The OpenCL layer: device choice, program builds (embedded kernels or
// kernels/ from disk), and profiled launches. Every failure becomes a
// tvray::Error naming the OpenCL call and the error's name.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <CL/opencl.hpp>

namespace tvray {

const char* cl_error_name(cl_int code);  // "CL_OUT_OF_RESOURCES"
// Throws tvray::Error("<call> failed: <NAME> (<code>)[: detail]") if code != CL_SUCCESS.
// Out of device memory or resources: CL_MEM_OBJECT_ALLOCATION_FAILURE and
// CL_OUT_OF_RESOURCES (drivers that allocate lazily report these at an
// enqueue), and CL_INVALID_IMAGE_SIZE of an image too large to create.
bool is_out_of_memory(cl_int code);
// Throws tvray::Error("<call> failed: <NAME> (<code>)[: detail]") if code != CL_SUCCESS;
// running out of device memory says so.
void cl_check(cl_int code, const char* call, const std::string& detail = {});
// "1048576 bytes (1.0 MiB)": the sizes in device-limit errors.
std::string human_bytes(uint64_t bytes);

struct DeviceInfo {
  int index = 0;                  // global index over all platforms, as `tvray devices` lists it
  std::string platform, name, vendor, version, type;
  uint64_t global_mem = 0, max_alloc = 0;
  size_t image3d_max[3] = {0, 0, 0};  // CL_DEVICE_IMAGE3D_MAX_WIDTH, _HEIGHT, _DEPTH
  bool image_support = false;
  uint32_t compute_units = 0;
};
std::vector<DeviceInfo> list_devices();  // throws if there is no OpenCL platform

// clSetKernelArg with the argument's name in the error.
template <typename T>
void set_kernel_arg(cl::Kernel& k, cl_uint index, const T& value, const char* name) {
  cl_check(k.setArg(index, value), "clSetKernelArg", name);
}

// Developer knobs for measuring and tuning (docs/tuning.md). The defaults
// are the product's; the CLI fills them from its documented developer flags,
// and the core library reads no environment variable.
struct DeveloperOptions {
  std::string kernel_dir;     // build kernels from this folder instead of the embedded copies
  std::string build_options;  // appended to every program's build options
  bool build_log = false;     // print each build's log and its kernels' resource use
  std::string dump_binaries;  // write each program binary (NVIDIA: PTX) into this folder
  // Samples the compositing loop reads at once (naive, skipping); 0: the
  // device class's default (host/render/renderer.cpp).
  int sample_batch_naive = 0, sample_batch_skipping = 0;
  int group_w = 0, group_h = 0;  // the render kernels' work-group shape; 0: the default
  // Pixels per render launch of a frame in row bands; 0: the band rule of
  // host/render/frame_bands.hpp (one launch on GPUs up to 4096^2).
  uint64_t band_pixels = 0;
  // kd-tree summed build: construct_depth_group for depths with at most this
  // many live nodes; -1: the default (KdTree).
  long kd_group_nodes = -1;
  // Believe the device has at most this many bytes of global memory (and
  // no larger allocation); 0: the device's own. The device-limit paths at
  // test sizes, where PoCL's POCL_MEMORY_LIMIT counts whole GiB. Read
  // when the ClContext is made.
  uint64_t memory_limit = 0;
};

class ClContext {
 public:
  // `selector`: "" (the first GPU, else device 0), a global index, or a
  // case-insensitive substring of "platform device".
  explicit ClContext(const std::string& selector = "", const DeveloperOptions& developer = {});

  const DeviceInfo& info() const { return info_; }
  cl::Context& context() { return context_; }
  cl::CommandQueue& queue() { return queue_; }
  cl::Device& device() { return device_; }
  bool is_cpu() const { return is_cpu_; }
  const DeveloperOptions& developer() const { return developer_; }
  // Later builds and launches use the new knobs (tests sweep them).
  void set_developer(const DeveloperOptions& developer) { developer_ = developer; }

  // Builds (and caches by name + options) a program from kernels/NAME: the
  // embedded copy, or the file under developer().kernel_dir if that is set. A
  // failed build throws with the build log.
  cl::Program& program(const std::string& file, const std::string& options = "");

  // A kernel of program(file, options), and a buffer; failures name `what`.
  cl::Kernel kernel(const std::string& file, const std::string& options, const char* name);
  // The one way the host makes a kernel: `name` of kernels/`file` built as
  // OpenCL C 1.2 with `defines` ("-DNAME=VALUE ..."; see voxel_type_define).
  cl::Kernel make_kernel(const std::string& file, const char* name, const std::string& defines = "");
  // buffer() refuses, naming `what` and the sizes, an allocation larger
  // than the device's largest one or one that would take the memory tvray
  // holds on the device (live_allocations()) past its global memory.
  cl::Buffer buffer(cl_mem_flags flags, size_t bytes, const char* what);
  // Memory objects made by buffer() or handed to track() that the driver has
  // not released yet, and their bytes: what a long series must keep flat.
  struct Allocations {
    int64_t objects = 0, bytes = 0;
  };
  Allocations live_allocations() const;
  void track(const cl::Memory& memory, size_t bytes);

  // Milliseconds between an event's start and end (profiling queue).
  static double event_ms(const cl::Event& ev);

  // Launch bookkeeping: total ms and count per kernel name (pbrt style).
  void record(const std::string& kernel, double ms);
  const std::map<std::string, std::pair<double, int>>& launch_times() const { return launches_; }

 private:
  DeviceInfo info_;
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  bool is_cpu_ = false;
  DeveloperOptions developer_;
  std::map<std::string, cl::Program> programs_;
  std::map<std::string, std::pair<double, int>> launches_;
  struct LiveCounters;
  std::shared_ptr<LiveCounters> live_;  // shared with the release callbacks
};

// Throws tvray::Error naming `source` and both sizes if `bytes` exceeds the
// device's largest single allocation.
void check_fits_device(const DeviceInfo& device, uint64_t bytes, const std::string& source);

}  // namespace tvray

#include "tvray/device/opencl.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "host/device/embedded_kernels.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

const char* cl_error_name(cl_int code) {
  switch (code) {
#define TVRAY_CL_ERR(name) \
  case name:               \
    return #name;
    TVRAY_CL_ERR(CL_SUCCESS)
    TVRAY_CL_ERR(CL_DEVICE_NOT_FOUND)
    TVRAY_CL_ERR(CL_DEVICE_NOT_AVAILABLE)
    TVRAY_CL_ERR(CL_COMPILER_NOT_AVAILABLE)
    TVRAY_CL_ERR(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    TVRAY_CL_ERR(CL_OUT_OF_RESOURCES)
    TVRAY_CL_ERR(CL_OUT_OF_HOST_MEMORY)
    TVRAY_CL_ERR(CL_PROFILING_INFO_NOT_AVAILABLE)
    TVRAY_CL_ERR(CL_MEM_COPY_OVERLAP)
    TVRAY_CL_ERR(CL_IMAGE_FORMAT_MISMATCH)
    TVRAY_CL_ERR(CL_IMAGE_FORMAT_NOT_SUPPORTED)
    TVRAY_CL_ERR(CL_BUILD_PROGRAM_FAILURE)
    TVRAY_CL_ERR(CL_MAP_FAILURE)
    TVRAY_CL_ERR(CL_MISALIGNED_SUB_BUFFER_OFFSET)
    TVRAY_CL_ERR(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
    TVRAY_CL_ERR(CL_COMPILE_PROGRAM_FAILURE)
    TVRAY_CL_ERR(CL_LINKER_NOT_AVAILABLE)
    TVRAY_CL_ERR(CL_LINK_PROGRAM_FAILURE)
    TVRAY_CL_ERR(CL_DEVICE_PARTITION_FAILED)
    TVRAY_CL_ERR(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
    TVRAY_CL_ERR(CL_INVALID_VALUE)
    TVRAY_CL_ERR(CL_INVALID_DEVICE_TYPE)
    TVRAY_CL_ERR(CL_INVALID_PLATFORM)
    TVRAY_CL_ERR(CL_INVALID_DEVICE)
    TVRAY_CL_ERR(CL_INVALID_CONTEXT)
    TVRAY_CL_ERR(CL_INVALID_QUEUE_PROPERTIES)
    TVRAY_CL_ERR(CL_INVALID_COMMAND_QUEUE)
    TVRAY_CL_ERR(CL_INVALID_HOST_PTR)
    TVRAY_CL_ERR(CL_INVALID_MEM_OBJECT)
    TVRAY_CL_ERR(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
    TVRAY_CL_ERR(CL_INVALID_IMAGE_SIZE)
    TVRAY_CL_ERR(CL_INVALID_SAMPLER)
    TVRAY_CL_ERR(CL_INVALID_BINARY)
    TVRAY_CL_ERR(CL_INVALID_BUILD_OPTIONS)
    TVRAY_CL_ERR(CL_INVALID_PROGRAM)
    TVRAY_CL_ERR(CL_INVALID_PROGRAM_EXECUTABLE)
    TVRAY_CL_ERR(CL_INVALID_KERNEL_NAME)
    TVRAY_CL_ERR(CL_INVALID_KERNEL_DEFINITION)
    TVRAY_CL_ERR(CL_INVALID_KERNEL)
    TVRAY_CL_ERR(CL_INVALID_ARG_INDEX)
    TVRAY_CL_ERR(CL_INVALID_ARG_VALUE)
    TVRAY_CL_ERR(CL_INVALID_ARG_SIZE)
    TVRAY_CL_ERR(CL_INVALID_KERNEL_ARGS)
    TVRAY_CL_ERR(CL_INVALID_WORK_DIMENSION)
    TVRAY_CL_ERR(CL_INVALID_WORK_GROUP_SIZE)
    TVRAY_CL_ERR(CL_INVALID_WORK_ITEM_SIZE)
    TVRAY_CL_ERR(CL_INVALID_GLOBAL_OFFSET)
    TVRAY_CL_ERR(CL_INVALID_EVENT_WAIT_LIST)
    TVRAY_CL_ERR(CL_INVALID_EVENT)
    TVRAY_CL_ERR(CL_INVALID_OPERATION)
    TVRAY_CL_ERR(CL_INVALID_GL_OBJECT)
    TVRAY_CL_ERR(CL_INVALID_BUFFER_SIZE)
    TVRAY_CL_ERR(CL_INVALID_MIP_LEVEL)
    TVRAY_CL_ERR(CL_INVALID_GLOBAL_WORK_SIZE)
    TVRAY_CL_ERR(CL_INVALID_PROPERTY)
    TVRAY_CL_ERR(CL_INVALID_IMAGE_DESCRIPTOR)
    TVRAY_CL_ERR(CL_INVALID_COMPILER_OPTIONS)
    TVRAY_CL_ERR(CL_INVALID_LINKER_OPTIONS)
    TVRAY_CL_ERR(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef TVRAY_CL_ERR
    case -1001:
      return "CL_PLATFORM_NOT_FOUND_KHR";
    default:
      return "CL_UNKNOWN_ERROR";
  }
}

bool is_out_of_memory(cl_int code) {
  return code == CL_MEM_OBJECT_ALLOCATION_FAILURE || code == CL_OUT_OF_RESOURCES || code == CL_INVALID_IMAGE_SIZE;
}

void cl_check(cl_int code, const char* call, const std::string& detail) {
  if (code == CL_SUCCESS) return;
  std::ostringstream msg;
  msg << call << " failed: " << cl_error_name(code) << " (" << code << ")";
  if (!detail.empty()) msg << ": " << detail;
  if (is_out_of_memory(code))
    msg << " (the device ran out of memory or resources: a smaller image, volume or kd-tree depth, or larger "
           "emptiness cells, need less)";
  throw Error(msg.str());
}

std::string human_bytes(uint64_t bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%llu bytes (%.1f MiB)", (unsigned long long)bytes, bytes / 1048576.0);
  return buf;
}

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  size_t b = s.find_first_not_of(' ');
  return b == std::string::npos ? std::string() : s.substr(b);
}

struct Found {
  DeviceInfo info;
  cl::Device device;
};

std::vector<Found> enumerate() {
  std::vector<cl::Platform> platforms;
  cl_int err = cl::Platform::get(&platforms);
  if (err == -1001 || platforms.empty())
    throw Error("no OpenCL platform found (install pocl-opencl-icd, or register your GPU's ICD in /etc/OpenCL/vendors or $OCL_ICD_VENDORS)");
  cl_check(err, "clGetPlatformIDs");
  std::vector<Found> found;
  for (auto& platform : platforms) {
    std::vector<cl::Device> devices;
    err = platform.getDevices(CL_DEVICE_TYPE_ALL, &devices);
    if (err == CL_DEVICE_NOT_FOUND) continue;
    cl_check(err, "clGetDeviceIDs");
    for (auto& dev : devices) {
      Found f;
      f.device = dev;
      f.info.index = int(found.size());
      f.info.platform = trim(platform.getInfo<CL_PLATFORM_NAME>());
      f.info.name = trim(dev.getInfo<CL_DEVICE_NAME>());
      f.info.vendor = trim(dev.getInfo<CL_DEVICE_VENDOR>());
      f.info.version = trim(dev.getInfo<CL_DEVICE_VERSION>());
      cl_device_type type = dev.getInfo<CL_DEVICE_TYPE>();
      f.info.type = (type & CL_DEVICE_TYPE_GPU) ? "GPU" : (type & CL_DEVICE_TYPE_CPU) ? "CPU" : "other";
      f.info.global_mem = dev.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      f.info.max_alloc = dev.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
      f.info.image_support = dev.getInfo<CL_DEVICE_IMAGE_SUPPORT>() != 0;
      if (f.info.image_support) {
        f.info.image3d_max[0] = dev.getInfo<CL_DEVICE_IMAGE3D_MAX_WIDTH>();
        f.info.image3d_max[1] = dev.getInfo<CL_DEVICE_IMAGE3D_MAX_HEIGHT>();
        f.info.image3d_max[2] = dev.getInfo<CL_DEVICE_IMAGE3D_MAX_DEPTH>();
      }
      f.info.compute_units = dev.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
      found.push_back(f);
    }
  }
  if (found.empty()) throw Error("no OpenCL device found on any platform");
  return found;
}

}  // namespace

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  for (auto& f : enumerate()) out.push_back(f.info);
  return out;
}

ClContext::ClContext(const std::string& selector, const DeveloperOptions& developer) : developer_(developer) {
  auto found = enumerate();
  const Found* chosen = nullptr;
  if (selector.empty()) {
    for (auto& f : found)
      if (f.info.type == "GPU") {
        chosen = &f;
        break;
      }
    if (!chosen) chosen = &found[0];
  } else if (selector.find_first_not_of("0123456789") == std::string::npos) {
    size_t idx = std::stoul(selector);
    if (idx >= found.size())
      throw Error("no OpenCL device " + selector + " (there are " + std::to_string(found.size()) +
                  "; see `tvray devices`)");
    chosen = &found[idx];
  } else {
    std::string needle = lower(selector);
    for (auto& f : found)
      if (lower(f.info.platform + " " + f.info.name).find(needle) != std::string::npos) {
        chosen = &f;
        break;
      }
    if (!chosen) throw Error("no OpenCL device matches '" + selector + "' (see `tvray devices`)");
  }
  info_ = chosen->info;
  if (developer_.memory_limit > 0) {
    info_.global_mem = std::min<uint64_t>(info_.global_mem, developer_.memory_limit);
    info_.max_alloc = std::min(info_.max_alloc, info_.global_mem);
  }
  device_ = chosen->device;
  is_cpu_ = info_.type == "CPU";
  cl_int err = CL_SUCCESS;
  context_ = cl::Context(device_, nullptr, nullptr, nullptr, &err);
  cl_check(err, "clCreateContext", info_.name);
  queue_ = cl::CommandQueue(context_, device_, CL_QUEUE_PROFILING_ENABLE, &err);
  cl_check(err, "clCreateCommandQueue", info_.name);
}

cl::Program& ClContext::program(const std::string& file, const std::string& options) {
  const std::string key = file + "|" + options;
  auto it = programs_.find(key);
  if (it != programs_.end()) return it->second;

  std::string source, extra;
  if (!developer_.kernel_dir.empty()) {
    // Development: kernels straight from disk; the compiler resolves includes.
    const std::string& dir = developer_.kernel_dir;
    std::ifstream in(dir + "/" + file);
    if (!in) throw Error(dir + "/" + file + ": cannot read kernel source (kernel folder)");
    std::ostringstream ss;
    ss << in.rdbuf();
    source = ss.str();
    extra = " -I " + dir;
  } else {
    for (auto& k : embedded_kernels())
      if (k.name == file) source = k.source;
    if (source.empty()) throw Error("kernel " + file + " is not embedded in this build");
  }
  cl_int err = CL_SUCCESS;
  cl::Program program(context_, source, false, &err);
  cl_check(err, "clCreateProgramWithSource", file);
  // Developer knobs for tuning on a device: extra compiler options (e.g.
  // -cl-nv-verbose, -cl-nv-maxrregcount=64) and the build log on success.
  // GPUs: shared functions always inlined (see kernels/tvray_compat.h). On
  // CPUs the renderer asks for it for its own kernels (host/render/renderer.cpp):
  // PoCL then keeps the private arrays of every work-item of a work-group on
  // one thread's stack, which the distance map's line kernels overflow.
  if (!is_cpu()) extra += " -DTVRAY_FORCE_INLINE";
  // CPUs: floor() by truncation (kernels/tvray_render_math.h, tvray_ifloor),
  // and the traversals index the ray by a node's axis (kernels/tvray_skip.h).
  if (is_cpu()) extra += " -DTVRAY_TRUNCATING_FLOOR -DTVRAY_CPU_DEVICE";
  if (!developer_.build_options.empty()) extra += " " + developer_.build_options;
  const std::string opts = options + extra;
  err = program.build(std::vector<cl::Device>{device_}, opts.c_str());
  if (err == CL_SUCCESS && developer_.build_log) {
    const std::string log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_);
    std::fprintf(stderr, "tvray: build log of kernels/%s [%s]:\n%s\n", file.c_str(), opts.c_str(), log.c_str());
    // Per kernel: private memory (on NVIDIA: spilled "local memory" bytes
    // per work-item) and the local memory the kernel declares itself.
    std::vector<cl::Kernel> kernels;
    if (program.createKernels(&kernels) == CL_SUCCESS)
      for (const cl::Kernel& k : kernels)
        std::fprintf(stderr, "tvray:   kernel %s: private %llu B, local %llu B, max work-group %zu\n",
                     k.getInfo<CL_KERNEL_FUNCTION_NAME>().c_str(),
                     (unsigned long long)k.getWorkGroupInfo<CL_KERNEL_PRIVATE_MEM_SIZE>(device_),
                     (unsigned long long)k.getWorkGroupInfo<CL_KERNEL_LOCAL_MEM_SIZE>(device_),
                     k.getWorkGroupInfo<CL_KERNEL_WORK_GROUP_SIZE>(device_));
  }
  if (const std::string& dir = developer_.dump_binaries; err == CL_SUCCESS && !dir.empty()) {
    // Developer: the device's program binary (NVIDIA: PTX text), one file
    // per build, numbered in build order, to read the code a GPU runs.
    std::vector<std::vector<unsigned char>> binaries;
    if (program.getInfo(CL_PROGRAM_BINARIES, &binaries) == CL_SUCCESS && !binaries.empty()) {
      static int count = 0;
      const std::string path = dir + "/" + std::to_string(count++) + "_" + file + ".bin";
      std::ofstream out(path, std::ios::binary);
      out.write(reinterpret_cast<const char*>(binaries[0].data()), std::streamsize(binaries[0].size()));
      out << "\n// build options: " << opts << "\n";
      if (!out) throw Error(path + ": cannot write the program binary (binary dump folder)");
      std::fprintf(stderr, "tvray: wrote %s\n", path.c_str());
    }
  }
  if (err != CL_SUCCESS) {
    std::string log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_);
    // The log is multi-line by nature: print it first, then the one-line error.
    throw Error("clBuildProgram failed: " + std::string(cl_error_name(err)) + " (" + std::to_string(err) +
                "): kernels/" + file + " [" + opts + "]\n" + log);
  }
  return programs_.emplace(key, program).first->second;
}

cl::Kernel ClContext::make_kernel(const std::string& file, const char* name, const std::string& defines) {
  return kernel(file, defines.empty() ? std::string("-cl-std=CL1.2") : "-cl-std=CL1.2 " + defines, name);
}

cl::Kernel ClContext::kernel(const std::string& file, const std::string& options, const char* name) {
  cl_int err = CL_SUCCESS;
  cl::Kernel k(program(file, options), name, &err);
  cl_check(err, "clCreateKernel", name);
  return k;
}

struct ClContext::LiveCounters {
  std::atomic<int64_t> objects{0}, bytes{0};
};

namespace {
struct ReleaseNote {
  std::shared_ptr<void> counters;  // keeps the ClContext's counters alive until the release
  int64_t bytes;
};
}  // namespace

void ClContext::track(const cl::Memory& memory, size_t bytes) {
  if (!live_) live_ = std::make_shared<LiveCounters>();
  live_->objects += 1;
  live_->bytes += int64_t(bytes);
  auto* note = new ReleaseNote{live_, int64_t(bytes)};
  const cl_int err = clSetMemObjectDestructorCallback(
      memory(),
      [](cl_mem, void* user) {
        auto* n = static_cast<ReleaseNote*>(user);
        auto* c = static_cast<LiveCounters*>(n->counters.get());
        c->objects -= 1;
        c->bytes -= n->bytes;
        delete n;
      },
      note);
  if (err != CL_SUCCESS) {  // not tracked: undo the count
    live_->objects -= 1;
    live_->bytes -= int64_t(bytes);
    delete note;
  }
}

ClContext::Allocations ClContext::live_allocations() const {
  Allocations a;
  if (live_) {
    a.objects = live_->objects.load();
    a.bytes = live_->bytes.load();
  }
  return a;
}

cl::Buffer ClContext::buffer(cl_mem_flags flags, size_t bytes, const char* what) {
  if (bytes > info_.max_alloc)
    throw Error(std::string(what) + ": " + human_bytes(bytes) + " exceed the largest allocation of device '" +
                info_.name + "', " + human_bytes(info_.max_alloc));
  // A sure failure, said before the driver (which may allocate lazily)
  // fails at some later enqueue; other processes' memory is not counted.
  const int64_t held = live_allocations().bytes;
  if (uint64_t(held) + bytes > info_.global_mem)
    throw Error(std::string(what) + ": " + human_bytes(bytes) + " do not fit beside the " + human_bytes(uint64_t(held)) +
                " tvray holds on device '" + info_.name + "' (" + human_bytes(info_.global_mem) + " of global memory)");
  cl_int err = CL_SUCCESS;
  cl::Buffer b(context_, flags, bytes, nullptr, &err);
  cl_check(err, "clCreateBuffer", what);
  track(b, bytes);
  return b;
}

double ClContext::event_ms(const cl::Event& ev) {
  // A command's profiling times exist once its event is complete, and a
  // later blocking command on the same queue does not make it so on every
  // driver: NVIDIA's answered CL_PROFILING_INFO_NOT_AVAILABLE for an
  // earlier kernel of the queue now and then (issue 39). Waiting costs
  // nothing for an event that is complete.
  const auto what = [&ev] {
    cl_command_type type = 0;
    ev.getInfo(CL_EVENT_COMMAND_TYPE, &type);
    return "the event of an OpenCL command of type 0x" + [type] {
      char hex[16];
      std::snprintf(hex, sizeof hex, "%x", unsigned(type));
      return std::string(hex);
    }();
  };
  cl_int err = ev.wait();
  if (err != CL_SUCCESS) cl_check(err, "clWaitForEvents", what());
  cl_ulong start = 0, end = 0;
  err = ev.getProfilingInfo(CL_PROFILING_COMMAND_START, &start);
  if (err == CL_SUCCESS) err = ev.getProfilingInfo(CL_PROFILING_COMMAND_END, &end);
  if (err != CL_SUCCESS) cl_check(err, "clGetEventProfilingInfo", what());
  return double(end - start) * 1e-6;
}

void ClContext::record(const std::string& kernel, double ms) {
  auto& slot = launches_[kernel];
  slot.first += ms;
  slot.second += 1;
}

void check_fits_device(const DeviceInfo& device, uint64_t bytes, const std::string& source) {
  if (bytes > device.max_alloc)
    throw Error(source + ": volume needs " + human_bytes(bytes) + " but device '" + device.name +
                "' allows at most " + human_bytes(device.max_alloc) + " in one allocation");
}

}  // namespace tvray

// Generated data sets (see include/tvray/tools/generate.hpp for the catalogue): the
// list of them and the Generator that runs one. Each data set is its own
// file: generate_blobs.cpp (on the host), generate_lambda2.cpp,
// generate_supernova.cpp, generate_rayleigh_taylor.cpp, generate_flower.cpp
// and generate_analytic.cpp (the small test volumes). The device ones derive
// their time- and seed-dependent parameters (in double, from our own PRNG,
// never std:: distributions) and kernels/generate.cl evaluates them per voxel,
// in z-slabs run here. A seed gives the same bytes on the same device.
#include "tvray/tools/generate.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <future>
#include <string>
#include <utility>
#include <vector>

#include "host/generate/common.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

// ====================================================================== catalogue

const std::vector<GeneratedDataset>& generated_datasets() {
  static const std::vector<GeneratedDataset> list = {
      {"lambda2", "vortex strength -lambda2 >= 0 of 40 interacting, diffusing vortex tubes (spreads over time)",
       {529, 529, 529}, 80, VoxelType::Float32, "lambda2", true},
      {"supernova", "one compact turbulent mass that churns and expands slowly", {432, 432, 432}, 50,
       VoxelType::Float32, "supernova", true},
      {"rayleigh-taylor", "mixing layer 4c(1-c) of heavy over light fluid; a detached droplet appears at step steps/2",
       {128, 128, 256}, 25, VoxelType::Float32, "rayleigh-taylor", true},
      {"flower", "static micro-CT-like dried flower: thin curved petals, stem, leaves, filaments", {1024, 1024, 1024},
       1, VoxelType::UInt8, "flower", true},
      {"blobs", "moving, growing soft blobs (host)", {96, 96, 96}, 8, VoxelType::UInt8, "blobs", false},
      {"empty", "all voxels 0", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"full", "all voxels 255", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"sphere-shell", "a spherical shell about the centre", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"single-voxel", "one voxel of 255 at (X/2, Y/2, Z/2)", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"checkerboard", "8^3 blocks alternating 0 and 255", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"slab", "one cell-aligned 8-voxel layer of 255 across the box", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale",
       true},
      {"moving-sphere", "a solid sphere moving across the box in x", {64, 64, 64}, 8, VoxelType::UInt8, "grayscale",
       true},
  };
  return list;
}

const GeneratedDataset& find_generated_dataset(const std::string& name) {
  std::string names;
  for (const GeneratedDataset& d : generated_datasets()) {
    if (d.name == name) return d;
    names += (names.empty() ? "" : ", ") + d.name;
  }
  throw Error("generate: unknown data set '" + name + "' (available: " + names + ")");
}

// ====================================================================== device plumbing

namespace gen {

cl::Buffer GenerationContext::upload(const void* data, size_t bytes, const char* what) {
  cl_int err = CL_SUCCESS;
  cl::Buffer b = bytes ? cl::Buffer(cl->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes,
                                    const_cast<void*>(data), &err)
                       : cl::Buffer(cl->context(), CL_MEM_READ_ONLY, 64, nullptr, &err);  // never read
  cl_check(err, "clCreateBuffer", what);
  return b;
}

cl::Kernel GenerationContext::kernel(const char* name) {
  return cl->make_kernel("generate.cl", name, "-DGEN_VW=" + std::to_string(kVectorWidth));
}

GenParamsCl GenerationContext::base_params(int step) const {
  GenParamsCl p;
  std::memset(&p, 0, sizeof p);
  p.x = cl_int(params.dims.x);
  p.y = cl_int(params.dims.y);
  p.z = cl_int(params.dims.z);
  p.inv_m = cl_float(inv_m);
  p.seed = params.seed;
  p.t = cl_float(time_of(step));
  return p;
}

void GenerationContext::run_slabs(cl::Kernel& k, GenParamsCl p, Volume& vol) {
  const size_t vs = voxel_size(vol.type);
  const size_t slice = size_t(params.dims.x) * params.dims.y * vs;
  const size_t budget = size_t(128) << 20;
  const uint32_t nz = uint32_t(std::max<size_t>(1, std::min<size_t>(params.dims.z, budget / slice)));
  const size_t bytes = slice * nz;
  cl_int err = CL_SUCCESS;
  if (bytes > out_capacity) {
    out_buffer = cl::Buffer(cl->context(), CL_MEM_WRITE_ONLY, bytes, nullptr, &err);
    cl_check(err, "clCreateBuffer", "generated slab (" + std::to_string(bytes) + " bytes)");
    out_capacity = bytes;
  }
  size_t wg = 0;
  cl_check(k.getWorkGroupInfo(cl->device(), CL_KERNEL_WORK_GROUP_SIZE, &wg), "clGetKernelWorkGroupInfo");
  const size_t lx = 4, ly = 8;  // work items of kVectorWidth voxels each
  const bool use_local = wg >= lx * ly;
  const size_t items_x = (params.dims.x + kVectorWidth - 1) / kVectorWidth;
  cl_check(k.setArg(1, out_buffer), "clSetKernelArg", "generated slab");
  kernel_ms = 0;
  for (uint32_t z0 = 0; z0 < params.dims.z; z0 += nz) {
    const uint32_t n = std::min(nz, params.dims.z - z0);
    p.z0 = cl_int(z0);
    p.nz = cl_int(n);
    cl_check(k.setArg(0, sizeof p, &p), "clSetKernelArg", "gen_params");
    const cl::NDRange global((items_x + lx - 1) / lx * lx, (params.dims.y + ly - 1) / ly * ly, n);
    cl::Event ev;
    err = cl->queue().enqueueNDRangeKernel(k, cl::NullRange, global, use_local ? cl::NDRange(lx, ly, 1) : cl::NullRange,
                                           nullptr, &ev);
    cl_check(err, "clEnqueueNDRangeKernel", ds->name);
    err = cl->queue().enqueueReadBuffer(out_buffer, CL_TRUE, 0, slice * n, vol.bytes.data() + slice * z0);
    cl_check(err, "clEnqueueReadBuffer", ds->name);
    const double ms = ClContext::event_ms(ev);
    kernel_ms += ms;
    cl->record(std::string("generate ") + ds->name, ms);
  }
}

}  // namespace gen

// ====================================================================== Generator

// The data set's context, and its set-up when it runs on the device.
struct Generator::Impl : gen::GenerationContext {
  std::unique_ptr<gen::DeviceDataset> dataset;
};

Generator::Generator(ClContext* cl, const GenerateParams& params) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.ds = &find_generated_dataset(params.name);
  m.params = params;
  if (m.params.dims.count() == 0) m.params.dims = m.ds->default_dims;
  if (m.params.steps == 0) m.params.steps = m.ds->default_steps;
  const Dims& d = m.params.dims;
  if (d.x == 0 || d.y == 0 || d.z == 0)
    throw Error("generate " + m.ds->name + ": empty dims " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" +
                std::to_string(d.z));
  if (m.params.steps < 1) throw Error("generate " + m.ds->name + ": needs at least one step, got " +
                                      std::to_string(m.params.steps));
  if (m.ds->uses_device && !cl) throw Error("generate " + m.ds->name + ": needs an OpenCL device");
  m.cl = cl;
  const double M = double(std::max({d.x, d.y, d.z}));
  m.inv_m = 1.0 / M;
  m.extent = {d.x / M, d.y / M, d.z / M};
  const std::string& n = m.ds->name;
  if (n == "lambda2")
    m.dataset = gen::make_lambda2(m);
  else if (n == "supernova")
    m.dataset = gen::make_supernova(m);
  else if (n == "rayleigh-taylor")
    m.dataset = gen::make_rayleigh_taylor(m);
  else if (n == "flower")
    m.dataset = gen::make_flower(m);
  else if (m.ds->uses_device)
    m.dataset = gen::make_analytic(m);
}

Generator::~Generator() = default;

const GeneratedDataset& Generator::dataset() const { return *impl_->ds; }
const GenerateParams& Generator::params() const { return impl_->params; }
double Generator::last_kernel_ms() const { return impl_->kernel_ms; }

Volume Generator::step(int t) {
  Impl& m = *impl_;
  if (t < 0 || t >= m.params.steps)
    throw Error("generate " + m.ds->name + ": step " + std::to_string(t) + " outside 0.." +
                std::to_string(m.params.steps - 1));
  m.kernel_ms = 0;
  if (m.ds->name == "blobs") {
    BlobsParams bp;
    bp.dims = m.params.dims;
    bp.steps = m.params.steps;
    bp.seed = m.params.seed;
    return generate_blobs_step(bp, t);
  }
  Volume vol;
  vol.dims = m.params.dims;
  vol.type = m.ds->type;
  vol.spacing = {1.0, 1.0, 1.0};
  vol.source = "generated:" + m.ds->name + " step " + std::to_string(t);
  vol.bytes.resize(vol.dims.count() * voxel_size(vol.type));
  m.dataset->step(m, t, vol);
  return vol;
}

nlohmann::json Generator::sidecar_extra(int step) const {
  const Impl& m = *impl_;
  nlohmann::json gen = {{"name", m.ds->name},
                        {"seed", m.params.seed},
                        {"step", step},
                        {"steps", m.params.steps},
                        {"dims", {m.params.dims.x, m.params.dims.y, m.params.dims.z}}};
  if (m.ds->name == "rayleigh-taylor") gen["droplet_step"] = rayleigh_taylor_droplet_step(m.params.steps);
  if (m.ds->name == "lambda2") gen["value"] = "max(-lambda2, 0) in units of a reference core's squared rotation rate";
  return {{"transfer_function", m.ds->transfer_function}, {"generator", gen}};
}

// ====================================================================== writing

void write_generated_series(Generator& gen, const std::string& raw_path,
                            const std::function<void(int, double)>& progress) {
  RawSeriesWriter w(raw_path, gen.params().steps, gen.sidecar_extra(0));
  // Step t is written on another thread while step t+1 is generated (writing
  // is I/O bound, generating compute bound); at most two steps are in memory.
  std::future<void> pending;
  for (int t = 0; t < gen.params().steps; ++t) {
    const auto t0 = std::chrono::steady_clock::now();
    Volume v = gen.step(t);
    if (pending.valid()) pending.get();  // rethrows a write error
    pending = std::async(std::launch::async, [&w, v = std::move(v)]() { w.append(v); });
    if (progress) progress(t, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  pending.get();
  w.finish();
}

void write_generated_step(Generator& gen, int step, const std::string& raw_path) {
  std::vector<Volume> one;
  one.push_back(gen.step(step));  // moved, not copied: a step can be a GiB
  write_raw_with_sidecar(one, raw_path, gen.sidecar_extra(step));
}

}  // namespace tvray

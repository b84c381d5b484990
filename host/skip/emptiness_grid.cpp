#include "tvray/skip/emptiness_grid.hpp"

#include <string>

#include "tvray/base/error.hpp"

namespace tvray {

namespace {


// Launches, waits, records the kernel's time under its name; returns ms.
double launch(ClContext& cl, cl::Kernel& k, const cl::NDRange& global, const char* name) {
  cl::Event ev;
  cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, global, cl::NullRange, nullptr, &ev),
           "clEnqueueNDRangeKernel", name);
  cl_check(ev.wait(), "clWaitForEvents", name);
  const double ms = ClContext::event_ms(ev);
  cl.record(name, ms);
  return ms;
}

}  // namespace

EmptinessGrid::EmptinessGrid(ClContext& cl, int cell_size) : cl_(cl), cell_size_(cell_size) {
  if (cell_size < 1) throw Error("emptiness grid: cell size must be at least 1, got " + std::to_string(cell_size));
}

void EmptinessGrid::build(const Volume& volume) {
  const uint64_t bytes = volume.bytes.size();
  if (bytes != volume.dims.count() * voxel_size(volume.type))
    throw Error(volume.source + ": volume holds " + std::to_string(bytes) + " bytes, dims say otherwise");
  check_fits_device(cl_.info(), bytes, volume.source);
  uploaded_ = cl_.buffer(CL_MEM_READ_ONLY, bytes, "emptiness grid volume");
  cl::Event ev;
  cl_check(cl_.queue().enqueueWriteBuffer(uploaded_, CL_TRUE, 0, bytes, volume.bytes.data(), nullptr, &ev),
           "clEnqueueWriteBuffer", volume.source);
  cl_.record("upload", ClContext::event_ms(ev));
  build(uploaded_, volume.dims, volume.type);
}

void EmptinessGrid::build(const cl::Buffer& volume, const Dims& dims, VoxelType type) {
  if (dims.count() == 0) throw Error("emptiness grid: empty volume " + to_string(dims));
  const uint32_t cs = uint32_t(cell_size_);
  dims_ = dims;
  type_ = type;
  cells_ = {(dims.x + cs - 1) / cs, (dims.y + cs - 1) / cs, (dims.z + cs - 1) / cs};
  const size_t n = cells_.count();
  if (uint64_t(n) * sizeof(float) > cl_.info().max_alloc)
    throw Error("emptiness grid: " + to_string(cells_) + " cells of " + std::to_string(cell_size_) + "^3 voxels need " +
                human_bytes(uint64_t(n) * sizeof(float)) + " per min/max array but device '" + cl_.info().name +
                "' allows at most " + human_bytes(cl_.info().max_alloc) + " in one allocation (use larger cells)");
  if (n != allocated_cells_) {  // a series keeps its grid: allocated once
    min_ = cl_.buffer(CL_MEM_READ_WRITE, n * sizeof(float), "cell min");
    max_ = cl_.buffer(CL_MEM_READ_WRITE, n * sizeof(float), "cell max");
    occupied_ = cl_.buffer(CL_MEM_READ_WRITE, n, "cell occupancy");
    summed_ = cl_.buffer(CL_MEM_READ_WRITE, n * sizeof(cl_uint), "summed table");
    allocated_cells_ = n;
  }

  cl::Kernel k = cl_.make_kernel("emptiness.cl", "compute_cell_minmax", voxel_type_define(type));
  set_kernel_arg(k, 0, volume, "volume");
  set_kernel_arg(k, 1, cl_int(dims.x), "nx");
  set_kernel_arg(k, 2, cl_int(dims.y), "ny");
  set_kernel_arg(k, 3, cl_int(dims.z), "nz");
  set_kernel_arg(k, 4, cl_int(cell_size_), "cell_size");
  set_kernel_arg(k, 5, min_, "cell_min");
  set_kernel_arg(k, 6, max_, "cell_max");
  times_ = EmptinessTimes{};
  times_.minmax_ms = launch(cl_, k, cl::NDRange(cells_.x, cells_.y, cells_.z), "compute_cell_minmax");
  built_ = true;
  classified_ = false;
}

void EmptinessGrid::classify(const TransferFunction& tf, const EmptinessMapping& mapping) {
  if (!built_) throw Error("EmptinessGrid::classify called before build");
  const int n = int(tf.table.size());
  if (n == 0) throw Error("transfer function '" + tf.name + "' has an empty table");

  // Built on the host (N entries, once per TF) so that each cell's test is O(1).
  const std::vector<int32_t> next = next_visible_entries(tf);
  next_visible_ = cl_.buffer(CL_MEM_READ_ONLY, next.size() * sizeof(int32_t), "next_visible");
  cl_check(cl_.queue().enqueueWriteBuffer(next_visible_, CL_TRUE, 0, next.size() * sizeof(int32_t), next.data()),
           "clEnqueueWriteBuffer", "next_visible");

  // The scan's program holds the classification kernels too: no second build.
  cl::Kernel k = cl_.make_kernel("emptiness.cl", "classify_cells", voxel_type_define(type_));
  const cl_int count = cl_int(cells_.count());
  int a = 0;
  set_kernel_arg(k, a++, min_, "cell_min");
  set_kernel_arg(k, a++, max_, "cell_max");
  set_kernel_arg(k, a++, count, "cell_count");
  set_kernel_arg(k, a++, next_visible_, "next_visible");
  set_kernel_arg(k, a++, cl_int(n), "tf_size");
  set_kernel_arg(k, a++, cl_float(mapping.value_origin), "value_origin");
  set_kernel_arg(k, a++, cl_float(mapping.value_to_tf), "value_to_tf");
  set_kernel_arg(k, a++, cl_float(mapping.spread_guard), "spread_guard");
  set_kernel_arg(k, a++, cl_float(mapping.value_guard), "value_guard");
  set_kernel_arg(k, a++, cl_float(mapping.value_floor), "value_floor");
  set_kernel_arg(k, a++, cl_float(mapping.density), "density");
  set_kernel_arg(k, a++, occupied_, "occupied");
  times_.classify_ms = launch(cl_, k, cl::NDRange(size_t(count)), "classify_cells");
  compute_summed();
  classified_ = true;
}

void EmptinessGrid::unite(const EmptinessGrid& other) {
  if (!classified_ || !other.classified_) throw Error("emptiness grid: unite() needs two classified grids");
  if (other.cells_.x != cells_.x || other.cells_.y != cells_.y || other.cells_.z != cells_.z)
    throw Error("emptiness grid: cannot unite cell grid " + to_string(cells_) + " with " + to_string(other.cells_));
  const cl_int count = cl_int(cells_.count());
  cl::Kernel k = cl_.make_kernel("emptiness.cl", "unite_occupancy", voxel_type_define(type_));
  set_kernel_arg(k, 0, occupied_, "occupied");
  set_kernel_arg(k, 1, other.occupied_, "other");
  set_kernel_arg(k, 2, count, "cell_count");
  times_.classify_ms += launch(cl_, k, cl::NDRange(size_t(count)), "unite_occupancy");
  compute_summed();
}

void EmptinessGrid::compute_summed() {
  const cl_int cx = cl_int(cells_.x), cy = cl_int(cells_.y), cz = cl_int(cells_.z);
  cl::Kernel sx = cl_.make_kernel("emptiness.cl", "summed_table_x", voxel_type_define(type_));
  set_kernel_arg(sx, 0, occupied_, "occupied");
  set_kernel_arg(sx, 1, summed_, "table");
  set_kernel_arg(sx, 2, cx, "ncx");
  set_kernel_arg(sx, 3, cy, "ncy");
  set_kernel_arg(sx, 4, cz, "ncz");
  times_.summed_ms = launch(cl_, sx, cl::NDRange(cells_.y, cells_.z), "summed_table_x");
  cl::Kernel sy = cl_.make_kernel("emptiness.cl", "summed_table_y", voxel_type_define(type_));
  cl::Kernel sz = cl_.make_kernel("emptiness.cl", "summed_table_z", voxel_type_define(type_));
  for (cl::Kernel* k2 : {&sy, &sz}) {
    set_kernel_arg(*k2, 0, summed_, "table");
    set_kernel_arg(*k2, 1, cx, "ncx");
    set_kernel_arg(*k2, 2, cy, "ncy");
    set_kernel_arg(*k2, 3, cz, "ncz");
  }
  times_.summed_ms += launch(cl_, sy, cl::NDRange(cells_.x, cells_.z), "summed_table_y");
  times_.summed_ms += launch(cl_, sz, cl::NDRange(cells_.x, cells_.y), "summed_table_z");
}

uint64_t EmptinessGrid::occupied_cells() const {
  if (!classified_) throw Error("EmptinessGrid::occupied_cells called before classify");
  const size_t n = cells_.count();
  if (n == 0) return 0;
  cl_uint last = 0;
  cl_check(cl_.queue().enqueueReadBuffer(summed_, CL_TRUE, (n - 1) * sizeof(cl_uint), sizeof(cl_uint), &last),
           "clEnqueueReadBuffer", "summed table");
  return last;
}

EmptinessGrid::HostCopy EmptinessGrid::read_back() const {
  if (!built_) throw Error("EmptinessGrid::read_back called before build");
  HostCopy h;
  const size_t n = cells_.count();
  cl::CommandQueue& q = cl_.queue();
  h.min.resize(n);
  h.max.resize(n);
  cl_check(q.enqueueReadBuffer(min_, CL_TRUE, 0, n * sizeof(float), h.min.data()), "clEnqueueReadBuffer", "cell min");
  cl_check(q.enqueueReadBuffer(max_, CL_TRUE, 0, n * sizeof(float), h.max.data()), "clEnqueueReadBuffer", "cell max");
  if (classified_) {
    h.occupied.resize(n);
    h.summed.resize(n);
    cl_check(q.enqueueReadBuffer(occupied_, CL_TRUE, 0, n, h.occupied.data()), "clEnqueueReadBuffer", "occupancy");
    cl_check(q.enqueueReadBuffer(summed_, CL_TRUE, 0, n * sizeof(cl_uint), h.summed.data()), "clEnqueueReadBuffer",
             "summed table");
  }
  return h;
}

}  // namespace tvray

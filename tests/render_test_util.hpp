#pragma once
// Analytic volumes, a simple transfer function and image comparison for the
// renderer tests. On failure, compare_images writes the device image, the
// reference and a difference image under build/test-failures/ (OSPRay style).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "tvray/io/image_io.hpp"
#include "tvray/render/renderer.hpp"

namespace tvray::test {

template <typename T>
Volume make_volume(Dims dims, VoxelType type, const std::function<double(double, double, double)>& f) {
  Volume v;
  v.dims = dims;
  v.type = type;
  v.source = "analytic";
  v.bytes.resize(dims.count() * sizeof(T));
  T* p = reinterpret_cast<T*>(v.bytes.data());
  for (uint32_t z = 0; z < dims.z; ++z)
    for (uint32_t y = 0; y < dims.y; ++y)
      for (uint32_t x = 0; x < dims.x; ++x) {
        // Normalised voxel-centre coordinates in [0, 1].
        double u = (x + 0.5) / dims.x, w = (y + 0.5) / dims.y, s = (z + 0.5) / dims.z;
        *p++ = T(f(u, w, s));
      }
  return v;
}

// Straight colour ramp with opacity alpha_max * u (linear, so analytic sums are simple).
inline TransferFunction ramp_tf(float alpha_max) {
  TransferFunction tf;
  tf.name = "test-ramp";
  tf.table.resize(TransferFunction::kTableSize);
  for (int i = 0; i < TransferFunction::kTableSize; ++i) {
    float u = float(i) / (TransferFunction::kTableSize - 1);
    tf.table[i] = {u, 0.5f, 1.0f - u, alpha_max * u};
  }
  return tf;
}

inline TransferFunction constant_tf(float r, float g, float b, float a) {
  TransferFunction tf;
  tf.name = "test-constant";
  tf.table.assign(TransferFunction::kTableSize, {r, g, b, a});
  return tf;
}

struct ImageError {
  double max_abs[4] = {0, 0, 0, 0}, rmse[4] = {0, 0, 0, 0};  // per channel R, G, B, A
  double fraction_above = 0;  // of pixels with any channel above `tolerance`
  double worst_max_abs() const { return std::max({max_abs[0], max_abs[1], max_abs[2], max_abs[3]}); }
  double worst_rmse() const { return std::max({rmse[0], rmse[1], rmse[2], rmse[3]}); }
};

inline ImageError image_error(const Image& a, const Image& b, double tolerance) {
  ImageError e;
  double sum[4] = {0, 0, 0, 0};
  size_t above = 0, pixels = size_t(a.width) * a.height;
  for (size_t p = 0; p < pixels; ++p) {
    bool over = false;
    for (int c = 0; c < 4; ++c) {
      double d = std::fabs(double(a.rgba[p * 4 + c]) - double(b.rgba[p * 4 + c]));
      if (!(d == d)) d = 1e9;  // NaN counts as a failure
      e.max_abs[c] = std::max(e.max_abs[c], d);
      sum[c] += d * d;
      over = over || d > tolerance;
    }
    above += over;
  }
  for (int c = 0; c < 4; ++c) e.rmse[c] = std::sqrt(sum[c] / double(pixels));
  e.fraction_above = double(above) / double(pixels);
  return e;
}

inline void save_failure(const std::string& name, const Image& got, const Image& want) {
  namespace fs = std::filesystem;
  fs::create_directories(TVRAY_TEST_FAILURES);
  const float black[3] = {0, 0, 0};
  Image diff = got;
  for (size_t i = 0; i < diff.rgba.size(); ++i) diff.rgba[i] = std::fabs(got.rgba[i] - want.rgba[i]) * 10.0f;
  for (size_t i = 3; i < diff.rgba.size(); i += 4) diff.rgba[i] = 1.0f;
  const std::string ext = image_format_supported("png") ? ".png" : ".raw";
  const std::string base = std::string(TVRAY_TEST_FAILURES) + "/" + name;
  write_image(got, base + "_result" + ext, black);
  write_image(want, base + "_baseline" + ext, black);
  write_image(diff, base + "_diff_x10" + ext, black);
  std::printf("image test '%s' failed: wrote %s_{result,baseline,diff_x10}%s\n", name.c_str(), base.c_str(),
              ext.c_str());
}

// The device's linear image filter against exact linear interpolation: the
// largest error of the interpolation weight, probed at 4097 fractions of a
// voxel on a float image whose values go 0, 1 along x.
inline double linear_filter_weight_error(ClContext& cl) {
  const char* source = R"CL(
    __constant sampler_t s = CLK_NORMALIZED_COORDS_FALSE | CLK_ADDRESS_CLAMP_TO_EDGE | CLK_FILTER_LINEAR;
    __kernel void probe(__read_only image3d_t img, __global float* out, int n) {
      const int i = (int)get_global_id(0);
      if (i < n) out[i] = read_imagef(img, s, (float4)(0.5f + (float)i / (float)(n - 1), 1.0f, 1.0f, 0.0f)).x;
    })CL";
  const int n = 4097;
  const float texels[8] = {0, 1, 0, 1, 0, 1, 0, 1};  // 2x2x2, x fastest
  cl_int err = CL_SUCCESS;
  cl::Image3D img(cl.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, cl::ImageFormat(CL_R, CL_FLOAT), 2, 2, 2, 0,
                  0, const_cast<float*>(texels), &err);
  cl_check(err, "clCreateImage", "filter probe image");
  cl::Buffer out(cl.context(), CL_MEM_WRITE_ONLY, n * sizeof(float), nullptr, &err);
  cl_check(err, "clCreateBuffer", "filter probe output");
  cl::Program program(cl.context(), source, false, &err);
  cl_check(err, "clCreateProgramWithSource", "filter probe");
  cl_check(program.build(std::vector<cl::Device>{cl.device()}), "clBuildProgram", "filter probe");
  cl::Kernel k(program, "probe", &err);
  cl_check(err, "clCreateKernel", "filter probe");
  cl_check(k.setArg(0, img), "clSetKernelArg", "filter probe");
  cl_check(k.setArg(1, out), "clSetKernelArg", "filter probe");
  cl_check(k.setArg(2, n), "clSetKernelArg", "filter probe");
  cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(n), cl::NullRange),
           "clEnqueueNDRangeKernel", "filter probe");
  std::vector<float> got(n);
  cl_check(cl.queue().enqueueReadBuffer(out, CL_TRUE, 0, n * sizeof(float), got.data()), "clEnqueueReadBuffer",
           "filter probe");
  double worst = 0;
  for (int i = 0; i < n; ++i) worst = std::max(worst, std::fabs(double(got[i]) - double(i) / (n - 1)));
  return worst;
}

}  // namespace tvray::test

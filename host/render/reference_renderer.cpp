// The double-precision host reference renderer: the same compositing loop as
// the kernels (kernels/tvray_composite_loop.h), instantiated with double and
// a host trilinear sampler over the volume's exact voxel values.
#include <cmath>
#include <thread>
#include <vector>

#include "host/base/kernel_math.hpp"
#include "host/render/render_setup.hpp"
#include "tvray/base/error.hpp"
#include "tvray/render/adaptive.hpp"
#include "tvray/render/preintegration.hpp"
#include "tvray/render/renderer.hpp"

namespace tvray {
namespace f64 {

struct HostVolume {
  std::vector<double> values;  // NaN for non-finite voxels
};

#define TVRAY_VOLUME_PARAM const HostVolume* volume
#define TVRAY_VOLUME_ARG volume
static inline double tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 c) {
  int x0, x1, y0, y1, z0, z1;
  double wx, wy, wz;
  tvray_trilinear_axis(c.x, s->nx, &x0, &x1, &wx);
  tvray_trilinear_axis(c.y, s->ny, &y0, &y1, &wy);
  tvray_trilinear_axis(c.z, s->nz, &z0, &z1, &wz);
  auto at = [&](int x, int y, int z) { return volume->values[(size_t(z) * s->ny + y) * s->nx + x]; };
  double v[8] = {at(x0, y0, z0), at(x1, y0, z0), at(x0, y1, z0), at(x1, y1, z0),
                 at(x0, y0, z1), at(x1, y0, z1), at(x0, y1, z1), at(x1, y1, z1)};
  return tvray_trilerp(v, wx, wy, wz, 0);  // double: no difference of float voxels overflows
}
// The adaptive mode is the shade's, at run time (the device fixes it at build time).
#define TVRAY_ADAPTIVE_MODE(s) ((s)->adaptive)
#define TVRAY_REAL double
// With the lighting code the device's shaded programs have; whether a render
// uses it is tvray_shade::lighting (unshaded renders compute as before).
#define TVRAY_LIGHTING
// Likewise pre-integration: compiled in, used where tvray_shade::preintegrated is set.
#define TVRAY_PREINTEGRATED
#define TVRAY_PREINTEGRATED_ON(s) ((s)->preintegrated)
#include "kernels/tvray_composite_loop.h"
#undef TVRAY_PREINTEGRATED_ON
#undef TVRAY_PREINTEGRATED
#undef TVRAY_LIGHTING
#undef TVRAY_REAL
#undef TVRAY_VOLUME_PARAM
#undef TVRAY_VOLUME_ARG
#undef TVRAY_ADAPTIVE_MODE

static_assert(int(AdaptiveMode::Off) == TVRAY_ADAPTIVE_OFF && int(AdaptiveMode::Thesis) == TVRAY_ADAPTIVE_THESIS &&
                  int(AdaptiveMode::Bounded) == TVRAY_ADAPTIVE_BOUNDED,
              "AdaptiveMode names the loop's modes");

// The cells of the reference's stride limits: the step pipeline's default
// (PipelineOptions::cell_size), so the reference takes the device's strides.
constexpr int kReferenceStrideCellSize = 8;

}  // namespace f64

Image render_reference(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                       const RenderSettings& settings, uint64_t* samples_out, uint64_t* bound_hits_out) {
  using namespace f64;
  const RenderSetup rs = make_render_setup(volume.dims, volume.spacing, camera, settings);
  HostVolume hv;
  hv.values.resize(volume.dims.count());
  for (uint64_t i = 0; i < hv.values.size(); ++i) hv.values[i] = volume.value(i);

  tvray_shade s{};
  s.box_min = tvray_make_vec3(rs.box.min[0], rs.box.min[1], rs.box.min[2]);
  s.voxels_per_unit = tvray_make_vec3(rs.voxels_per_unit[0], rs.voxels_per_unit[1], rs.voxels_per_unit[2]);
  s.step = rs.step;
  s.ert_threshold = settings.ert_threshold;
  s.opacity_exponent = rs.opacity_exponent;
  s.density = settings.density;
  s.value_origin = rs.tf_coord.origin;
  s.value_to_tf = rs.tf_coord.to_tf;
  s.nx = int(volume.dims.x);
  s.ny = int(volume.dims.y);
  s.nz = int(volume.dims.z);
  s.tf_size = int(tf.table.size());
  s.max_samples = rs.max_samples;
  s.adaptive = int(settings.adaptive);
  s.max_stride = effective_max_stride(settings, rs.step, rs.voxels_per_unit, kReferenceStrideCellSize);
  s.adaptive_tolerance = settings.adaptive_tolerance;
  // Bounded: the limits as the pipeline builds them (float classification,
  // the same function), from the host's cell min/max with the apron.
  std::vector<uint8_t> stride_limits;
  if (settings.adaptive == AdaptiveMode::Bounded) {
    Dims cells{0, 0, 0};
    stride_limits = cell_stride_limits(volume, tf, settings, kReferenceStrideCellSize, &cells);
    s.stride_cell_size = kReferenceStrideCellSize;
    s.cells_per_voxel = 1.0 / kReferenceStrideCellSize;
    s.stride_cells[0] = int(cells.x);
    s.stride_cells[1] = int(cells.y);
    s.stride_cells[2] = int(cells.z);
    s.stride_limits = stride_limits.data();
  }
  s.ambient = tf.material.ambient;
  s.diffuse = tf.material.diffuse;
  s.specular = tf.material.specular;
  s.specular_power = tf.material.specular_power;
  s.lighting = shading_on(settings.shade, tf.material) ? 1 : 0;
  // Pre-integrated: the loop reads the n x n segment table in place of the TF.
  std::vector<std::array<float, 4>> preintegrated;
  if (settings.preintegrated) {
    if (settings.adaptive != AdaptiveMode::Off)
      throw Error("pre-integration does not combine with adaptive sampling (a pre-integrated segment is one step)");
    preintegrated = preintegrated_table(tf, settings.density, rs.opacity_exponent);
    s.preintegrated = 1;
  }
  const float* table = settings.preintegrated ? preintegrated.front().data() : tf.table.front().data();
  const tvray_vec3 bmax = tvray_make_vec3(rs.box.max[0], rs.box.max[1], rs.box.max[2]);
  auto v3 = [](const Vec3d& v) { return tvray_make_vec3(v[0], v[1], v[2]); };

  Image img;
  img.width = settings.width;
  img.height = settings.height;
  img.rgba.assign(size_t(img.width) * img.height * 4, 0.0f);
  std::vector<uint64_t> row_samples(img.height, 0), row_bound_hits(img.height, 0);
  auto render_rows = [&](int first, int stride) {
    tvray_shade ray_shade = s;  // per thread: t_exit is set per ray
    for (int py = first; py < img.height; py += stride) {
      for (int px = 0; px < img.width; ++px) {
        tvray_vec3 o, d;
        tvray_camera_ray(v3(rs.ray_plane_centre), rs.ray_plane_distance, v3(rs.frame.forward), v3(rs.frame.right),
                         v3(rs.frame.up), rs.frame.orthographic, px, py, img.width, img.height, &o, &d);
        tvray_rgba acc = {0, 0, 0, 0};
        int samples = 0, k_next = 0;
        double t0, t1;
        if (tvray_intersect_box(o, d, s.box_min, bmax, &t0, &t1)) {
          double t_entry = std::fmax(t0, 0.0);
          ray_shade.t_exit = t1;
          row_bound_hits[py] += tvray_composite_interval(&hv, table, &ray_shade, o, d, t_entry, t_entry, t1, &k_next,
                                                         &acc, &samples) == TVRAY_RAY_BOUND_HIT;
        }
        float* out = &img.rgba[(size_t(py) * img.width + px) * 4];
        out[0] = float(acc.r);
        out[1] = float(acc.g);
        out[2] = float(acc.b);
        out[3] = float(acc.a);
        row_samples[py] += samples;
      }
    }
  };
  const int threads = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(render_rows, t, threads);
  for (auto& t : pool) t.join();
  if (samples_out) {
    *samples_out = 0;
    for (auto n : row_samples) *samples_out += n;
  }
  if (bound_hits_out) {
    *bound_hits_out = 0;
    for (auto n : row_bound_hits) *bound_hits_out += n;
  }
  return img;
}

}  // namespace tvray

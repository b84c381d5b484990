#pragma once
// Synthetic data the project generates itself, so the demo and the tests
// need no downloads: `blobs` (host), data sets modelled on the four of the
// thesis (Jang 2015: lambda2, supernova, rayleigh-taylor, flower) and small
// analytic volumes for tests, computed by kernels/generate.cl.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tvray/device/opencl.hpp"
#include "tvray/volume/raw_series_writer.hpp"  // what write_generated_series writes with
#include "tvray/volume/volume.hpp"

namespace tvray {

struct BlobsParams {
  Dims dims{96, 96, 96};
  int steps = 8;
  uint32_t seed = 1;
};

// Step `step` of an analytic field of soft Gaussian blobs that move on smooth
// paths and grow over the series, uint8, in [0,255], with empty space between them.
// Deterministic for a seed on every platform; throws tvray::Error for a step
// outside [0, steps) or empty dims.
Volume generate_blobs_step(const BlobsParams& p, int step);

// ------------------------------------------------------------ the catalogue
//
// lambda2 (529^3 x 80, float32): the stored value is max(-lambda2, 0), a
//   "vortex strength" >= 0 that is exactly 0 where lambda2 >= 0 (no vortex),
//   of an analytic unsteady velocity field: the sum of 40 Lamb-Oseen vortex
//   tubes u = K h(s) w(s) T(xi) (a x d), s = rho^2 / rc^2, h = (1 - e^-s)/s,
//   w a smooth window over rho in [2, 3.5] rc (so a tube's influence is
//   local), T a taper along the axis. 16 tubes lie on random lines through
//   the box at the start; 24 are born during the series in a cascade, each
//   beside the core of an earlier tube, strength ramping in, and grow out
//   along their own axis (so the vortex region changes gradually). Axis points
//   drift, axes tilt, core radii grow by diffusion (rc^2 = r0^2 + 4 nu age);
//   circulation grows with rc (stretching), so the core rate decays as 1/rc
//   and -lambda2 as 1/rc^2, which keeps the range one TF can show. The vortex
//   region spreads through the box and the empty-cell fraction falls
//   steadily (96% -> 69% at 529^3, 87% -> 40% at 176^3). Values are in units
//   of a reference tube's squared core rotation rate (~1 at a fresh core).
//   The velocity gradient is the sum of the tubes' analytic gradients;
//   lambda2 is the middle eigenvalue of S^2 + W^2 in closed form
//   (trigonometric method; diagonal matrices handled apart).
// supernova (432^3 x 50, float32): one star-shaped turbulent mass,
//   density = edge(R(dir, t) - r) * core(r) * (0.25 + 0.75 T(p, t)) with
//   R = R0(t) (1 + 0.3 fbm(dir, t)), edge a smooth ramp, T turbulent (fbm and
//   ridged fbm) in [0, 1]; 0 outside R, > 0 inside, so it is one connected
//   component at every step; it expands and churns slowly.
// rayleigh-taylor (128x128x256 x 25, float32): mixing-layer indicator
//   4c(1-c) of the heavy-fluid fraction c (heavy above, light below; 0 in pure
//   fluid). The interface z0 + bubble/spike displacement of 10 periodic modes
//   grows like t^2 (broad bubbles rise, narrow spikes fall), the layer
//   thickens and carries fbm turbulence. At step rayleigh_taylor_droplet_step
//   (steps / 2, i.e. step 12 of 25) a droplet of mixed fluid appears in the
//   light fluid below the layer, at least two 8^3 cells below every cell the
//   layer occupied at the step before (and at that step), and then falls.
// flower (1024^3 x 1, uint8): a dried flower as in a micro-CT: three whorls
//   (21 + 34 + 34) of thin curved petals (sheets ~3 voxels thick at 1024^3,
//   veined, serrated, cupped) growing out of a domed receptacle, 80 curved
//   filaments with anthers, a hollow curved stem with three leaves; material
//   96..255 with a little hashed noise, air exactly 0 (a sharp boundary).
//   Thin sheets leave most 8^3 cells empty (~97% at 1024^3, >= 60% always).
// Small analytic volumes (uint8, 255 inside, 0 outside; 64^3 by default),
//   with integer definitions (integer division) that tests can repeat exactly:
//   empty, full; sphere-shell: centre c = (X/2, Y/2, Z/2), ro = max(2, 2m/5),
//   ri = ro - max(1, m/16), m = min(X, Y, Z): ri^2 < |v - c|^2 <= ro^2;
//   single-voxel at c; checkerboard: 8^3 blocks whose block coordinates have
//   an odd sum; slab: z in [8k, 8k + 8) with k = (Z/8)/2 (one cell-aligned
//   cell layer; needs Z >= 8); moving-sphere (8 steps): solid |v - c_t|^2 <=
//   r^2, r = max(1, m/6), c_t = (X/4 + (X/2) t / (steps-1), Y/2, Z/2).
// blobs (96^3 x 8, uint8): generate_blobs_step above (host, no device).

struct GeneratedDataset {
  std::string name;
  std::string description;          // one line
  Dims default_dims;
  int default_steps = 1;
  VoxelType type = VoxelType::UInt8;
  std::string transfer_function;    // the preset that shows it (sidecar "transfer_function")
  bool uses_device = true;          // false: generated on the host (blobs)
};
const std::vector<GeneratedDataset>& generated_datasets();
// Throws tvray::Error listing the names for an unknown one.
const GeneratedDataset& find_generated_dataset(const std::string& name);

struct GenerateParams {
  std::string name;
  Dims dims;      // {0,0,0}: the data set's default
  int steps = 0;  // 0: the data set's default
  uint32_t seed = 1;
};

// The step at which rayleigh-taylor's droplet appears: steps / 2 (12 of 25);
// -1 for a series of fewer than 2 steps (no droplet).
int rayleigh_taylor_droplet_step(int steps);

// A host reference for tests: lambda2's stored value max(-lambda2, 0) at voxel
// (x, y, z) of `step`, from the same tubes in double precision, with the
// velocity gradient by central differences of the velocity (not the analytic
// gradient the kernel sums) and the eigenvalues by Jacobi rotations (not the
// closed form). `params` as for Generator (0 dims / steps: the defaults).
double lambda2_reference(const GenerateParams& params, int step, uint32_t x, uint32_t y, uint32_t z);

// Generates the steps of one data set. Kernels run on `cl` (which must outlive
// the generator); `cl` may be null for data sets that do not use the device.
// Each step is computed in z-slabs of bounded size and returned whole.
class Generator {
 public:
  Generator(ClContext* cl, const GenerateParams& params);
  ~Generator();
  Generator(const Generator&) = delete;
  Generator& operator=(const Generator&) = delete;

  const GeneratedDataset& dataset() const;
  const GenerateParams& params() const;  // with the defaults filled in
  // Throws tvray::Error for a step outside [0, steps).
  Volume step(int t);
  // Device time of the last step's kernels, ms (0 on the host).
  double last_kernel_ms() const;
  // The sidecar's extra keys: "transfer_function" and "generator" {name,
  // seed, step, steps, dims[, droplet_step]}; `step` is the first step the
  // file holds.
  nlohmann::json sidecar_extra(int step) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// All steps into one multi-step raw file (+ sidecar), generated and written
// one at a time. `progress(step, seconds)` is called after each step if given.
void write_generated_series(Generator& gen, const std::string& raw_path,
                            const std::function<void(int, double)>& progress = {});
// One step into its own raw file (+ sidecar whose generator.step is `step`).
void write_generated_step(Generator& gen, int step, const std::string& raw_path);

}  // namespace tvray

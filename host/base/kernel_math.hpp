#pragma once
// The shared kernel headers instantiated for the host: tvray::f32 mirrors the
// device's float arithmetic (and holds the emptiness classification, which is
// float only), tvray::f64 is the double-precision reference.
#include <cmath>
#include <cstddef>

#include "kernels/tvray_compat.h"
#include "kernels/tvray_render_params.h"

namespace tvray {
namespace f32 {
using std::ceil;
using std::floor;
using std::fmax;
using std::fmin;
using std::isfinite;
using std::expm1;
using std::log1p;
using std::pow;
using std::sqrt;
using std::fabs;
#define TVRAY_REAL float
#include "kernels/tvray_render_math.h"
#include "kernels/tvray_shade.h"
#include "kernels/tvray_classify.h"
#include "kernels/tvray_adaptive.h"
#undef TVRAY_REAL
}  // namespace f32

namespace f64 {
using std::ceil;
using std::floor;
using std::fmax;
using std::fmin;
using std::isfinite;
using std::expm1;
using std::log1p;
using std::pow;
using std::sqrt;
using std::fabs;
#define TVRAY_REAL double
#include "kernels/tvray_render_math.h"
#include "kernels/tvray_shade.h"
#undef TVRAY_REAL
}  // namespace f64
}  // namespace tvray

// Error measures of an image against a reference (tvray/tools/image_metrics.hpp).
#include "tvray/tools/image_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "tvray/base/error.hpp"

namespace tvray {
namespace {

// The normalised 11-tap Gaussian of sigma 1.5 that SSIM's reference
// implementation uses.
std::array<double, 11> ssim_window() {
  std::array<double, 11> w{};
  double sum = 0;
  for (int i = 0; i < 11; ++i) sum += w[i] = std::exp(-(i - 5) * (i - 5) / (2 * 1.5 * 1.5));
  for (double& v : w) v /= sum;
  return w;
}

// Separable Gaussian filter over the "valid" region (every window wholly
// inside the image), as the reference implementation's filter2(..., 'valid').
std::vector<double> filter_valid(const std::vector<double>& in, int w, int h) {
  static const std::array<double, 11> g = ssim_window();
  const int ow = w - 10, oh = h - 10;
  std::vector<double> rows(size_t(ow) * h), out(size_t(ow) * oh);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int k = 0; k < 11; ++k) s += g[k] * in[size_t(y) * w + x + k];
      rows[size_t(y) * ow + x] = s;
    }
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int k = 0; k < 11; ++k) s += g[k] * rows[size_t(y + k) * ow + x];
      out[size_t(y) * ow + x] = s;
    }
  return out;
}

double finite_or_zero(float v) { return std::isfinite(v) ? double(v) : 0.0; }

}  // namespace

double ssim_channel(const Image& a, const Image& b, int channel) {
  const int w = a.width, h = a.height;
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;  // K1, K2 of the paper, dynamic range 1
  const size_t n = size_t(w) * h;
  std::vector<double> x(n), y(n), xx(n), yy(n), xy(n);
  for (size_t i = 0; i < n; ++i) {
    x[i] = finite_or_zero(a.rgba[4 * i + channel]);
    y[i] = finite_or_zero(b.rgba[4 * i + channel]);
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  auto ssim_of = [&](double mx, double my, double sxx, double syy, double sxy) {
    const double vx = sxx - mx * mx, vy = syy - my * my, cxy = sxy - mx * my;
    return ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
  };
  if (w < 11 || h < 11) {  // too small for the window: one global window
    double m[5] = {0, 0, 0, 0, 0};
    for (size_t i = 0; i < n; ++i) m[0] += x[i], m[1] += y[i], m[2] += xx[i], m[3] += yy[i], m[4] += xy[i];
    for (double& v : m) v /= double(n);
    return ssim_of(m[0], m[1], m[2], m[3], m[4]);
  }
  const std::vector<double> mx = filter_valid(x, w, h), my = filter_valid(y, w, h), sxx = filter_valid(xx, w, h),
                            syy = filter_valid(yy, w, h), sxy = filter_valid(xy, w, h);
  double sum = 0;
  for (size_t i = 0; i < mx.size(); ++i) sum += ssim_of(mx[i], my[i], sxx[i], syy[i], sxy[i]);
  return sum / double(mx.size());
}

ImageMetrics compare_images(const Image& image, const Image& reference) {
  if (image.width != reference.width || image.height != reference.height ||
      image.rgba.size() != reference.rgba.size() || image.rgba.size() != size_t(image.width) * image.height * 4)
    throw Error("compare_images: image " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                " against reference " + std::to_string(reference.width) + "x" + std::to_string(reference.height));
  ImageMetrics m;
  const size_t pixels = size_t(image.width) * image.height;
  if (pixels == 0) return m;
  double sq = 0, abs_sum = 0;
  size_t over1 = 0, over4 = 0;
  for (size_t p = 0; p < pixels; ++p) {
    double worst = 0;
    bool nan = false;
    for (int c = 0; c < 4; ++c) {
      const float v = image.rgba[4 * p + c], r = reference.rgba[4 * p + c];
      // A non-finite value is as wrong as a channel can be.
      const double e = std::isfinite(v) ? std::fabs(double(v) - double(r)) : (nan = true, 1.0);
      if (c < 3) sq += e * e;
      abs_sum += e;
      m.max_abs[c] = std::max(m.max_abs[c], e);
      worst = std::max(worst, e);
    }
    m.nan_pixels += nan;
    over1 += worst > 1.0 / 255;
    over4 += worst > 4.0 / 255;
  }
  m.mse = sq / double(3 * pixels);
  m.psnr = m.mse > 0 ? 10 * std::log10(1.0 / m.mse) : std::numeric_limits<double>::infinity();
  m.mean_abs = abs_sum / double(4 * pixels);
  m.max_abs_any = *std::max_element(m.max_abs.begin(), m.max_abs.end());
  m.frac_over_1 = double(over1) / double(pixels);
  m.frac_over_4 = double(over4) / double(pixels);
  m.ssim = (ssim_channel(image, reference, 0) + ssim_channel(image, reference, 1) + ssim_channel(image, reference, 2)) / 3;
  return m;
}

}  // namespace tvray

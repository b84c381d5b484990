#pragma once
// How far an image is from a reference image of the same size: the error
// measures of the quality report (`tvray quality`, thesis 4.5 done right).
// Images are tvray's premultiplied RGBA in [0, 1]; PSNR and SSIM are taken
// over R, G and B as seen over a black background (what a PNG shows by
// default), the max errors and the over-threshold fractions over all four
// channels, so an alpha error counts there even where the colour hides it.
#include <array>

#include "tvray/io/image_io.hpp"

namespace tvray {

struct ImageMetrics {
  double mse = 0;           // mean squared error over R, G, B
  double psnr = 0;          // 10 log10(1 / mse) dB; +inf for identical RGB
  double ssim = 1;          // mean SSIM (Wang et al. 2004: 11x11 Gaussian, sigma 1.5) over R, G, B
  std::array<double, 4> max_abs{};  // per channel R, G, B, A
  double max_abs_any = 0;   // the largest of max_abs
  double mean_abs = 0;      // mean absolute error over R, G, B, A
  double frac_over_1 = 0;   // pixels with some channel off by more than 1/255
  double frac_over_4 = 0;   // ... more than 4/255
  int nan_pixels = 0;       // pixels of `image` with a non-finite channel (counted as maximal error)
};

// Throws tvray::Error if the sizes differ.
ImageMetrics compare_images(const Image& image, const Image& reference);

// SSIM of one channel (0..3) of two images of the same size; exposed for tests.
double ssim_channel(const Image& a, const Image& b, int channel);

}  // namespace tvray

#pragma once
// The pre-integrated transfer function on the host (kernels/tvray_preintegrate.h):
// the prefix sums of its pieces, which the device's table build reads, and the whole table in
// double precision for the reference renderer and the tests.
#include <array>
#include <vector>

#include "tvray/base/transfer_function.hpp"

namespace tvray {

// The prefix sums of `tf`'s pieces at `density` that the table build reads
// (tvray_preint_sum): per table position, 4 hi then 4 lo floats.
std::vector<float> preintegration_prefix(const TransferFunction& tf, double density);

// The n x n table (row = front entry, column = back entry) of premultiplied
// colour and opacity per segment of one step, exponent = step / opacity unit:
// tvray_preint_entry in double over the prefix sums above, rounded to float.
std::vector<std::array<float, 4>> preintegrated_table(const TransferFunction& tf, double density, double exponent);

}  // namespace tvray

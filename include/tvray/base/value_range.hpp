#pragma once
// A closed range of data values: a series' range, or the values a transfer
// function is mapped onto.

namespace tvray {

struct ValueRange {
  double lo = 0, hi = 1;
};

}  // namespace tvray

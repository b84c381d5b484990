#pragma once
// Range checks of the command line's numbers: each gives a one-line error
// naming the option and its bounds (CLI11 prefixes the option's name).
// CLI::Range is closed at both ends; these say which ends are open.
#include <CLI/CLI.hpp>

#include <cmath>
#include <sstream>
#include <string>

namespace tvray {

// A number v with lo < v < hi (lo_open) or lo <= v (closed), and v < hi or
// v <= hi; an infinite bound is no bound. NaN and infinities never pass.
inline CLI::Validator number_in(double lo, double hi, bool lo_open, bool hi_open) {
  std::ostringstream bounds;
  bounds << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
  const std::string text = bounds.str();
  return CLI::Validator(
      [=](std::string& value) -> std::string {
        double v = 0;
        std::istringstream in(value);
        char tail = 0;
        if (!(in >> v) || (in >> tail)) return "expected a number, got '" + value + "'";
        const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
        return ok ? std::string() : "expected a value in " + text + ", got " + value;
      },
      "in " + text);
}

inline CLI::Validator positive_number() { return number_in(0, HUGE_VAL, true, true); }
inline CLI::Validator finite_number() { return number_in(-HUGE_VAL, HUGE_VAL, true, true); }

}  // namespace tvray

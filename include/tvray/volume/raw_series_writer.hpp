#pragma once
// The one writer of raw volumes with a JSON sidecar: `tvray generate` streams
// a series through it step by step, and write_raw_with_sidecar
// (tvray/volume/volume.hpp) writes steps already in memory through it.
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "tvray/volume/volume.hpp"

namespace tvray {

// Writes the steps of a multi-step raw file one at a time, so a series larger
// than memory can be written: RAW.tmp and NAME.json.tmp, renamed by finish().
// The sidecar has the same keys as write_raw_with_sidecar's plus `extra`.
// Destroying an unfinished writer removes the temporary files.
class RawSeriesWriter {
 public:
  RawSeriesWriter(const std::string& raw_path, int steps, const nlohmann::json& extra = nlohmann::json::object());
  ~RawSeriesWriter();
  RawSeriesWriter(const RawSeriesWriter&) = delete;
  RawSeriesWriter& operator=(const RawSeriesWriter&) = delete;
  void append(const Volume& step);  // same dims and type as the first
  void finish();                    // after exactly `steps` appends

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tvray

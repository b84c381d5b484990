#include <cstdio>
#include <vector>

#include "host/cli/commands.hpp"
#include "tvray/error.hpp"
#include "tvray/generate.hpp"
#include "tvray/image_io.hpp"

namespace tvray {

GenerateCommand::GenerateCommand(CLI::App& app) {
  cmd_ = app.add_subcommand("generate", "Write a generated time series (raw + JSON sidecar)");
  cmd_->add_option("name", name_, "Data set: blobs (moving, growing soft blobs)")->required();
  cmd_->add_option("--dims", dims_, "Dims X,Y,Z")->capture_default_str();
  cmd_->add_option("--steps", steps_, "Time steps")->capture_default_str();
  cmd_->add_option("--seed", seed_, "Random seed (same seed, same bytes)")->capture_default_str();
  cmd_->add_option("--out", out_, "One .raw file for all steps, or a pattern (step_%03d.raw) for one per step")
      ->required();
  cmd_->footer("Example:\n  tvray generate blobs --dims 96,96,96 --steps 8 --out data/generated/blobs_96x96x96x8_uint8.raw");
}

int GenerateCommand::run() {
  const std::string& name = name_;
  const std::string& dims_text = dims_;
  const int steps = steps_;
  const uint32_t seed = seed_;
  const std::string& out = out_;
  if (name != "blobs") throw Error("generate: unknown data set '" + name + "' (available: blobs)");
  if (steps < 1) throw Error("generate: --steps must be >= 1");
  BlobsParams p;
  p.dims = parse_dims(dims_text, "--dims");
  p.steps = steps;
  p.seed = seed;
  const bool per_step_files = out.find('%') != std::string::npos || out.find('#') != std::string::npos;
  ensure_output_folder(expand_output_pattern(out, 0, false));
  std::vector<Volume> all;
  for (int t = 0; t < steps; ++t) {
    Volume v = generate_blobs_step(p, t);
    if (per_step_files)
      write_raw_with_sidecar({v}, expand_output_pattern(out, t, true));
    else
      all.push_back(std::move(v));
  }
  if (!per_step_files) write_raw_with_sidecar(all, out);
  std::fprintf(stderr, "tvray: wrote %s (%s x %d steps, uint8)\n", out.c_str(), to_string(p.dims).c_str(), steps);
  return 0;
}

}  // namespace tvray

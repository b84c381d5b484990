// `tvray generate`: the generated data sets of include/tvray/tools/generate.hpp,
// written step by step as raw + JSON sidecar.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "host/cli/command.hpp"
#include "host/cli/options/device_options.hpp"
#include "host/cli/options/option_values.hpp"
#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/tools/generate.hpp"

namespace tvray {

namespace {

std::string dataset_help() {
  std::string s = "Data set:";
  for (const GeneratedDataset& d : generated_datasets()) {
    char line[512];
    std::snprintf(line, sizeof line, "\n  %-16s %s (default %s x %d, %s)", d.name.c_str(), d.description.c_str(),
                  to_string(d.default_dims).c_str(), d.default_steps, voxel_type_name(d.type));
    s += line;
  }
  return s;
}

class GenerateCommand : public Command {
 public:
  explicit GenerateCommand(CLI::App& app);
  int run() override;

 private:
  std::string time_, name_, dims_, out_;
  DeviceOptions device_;
  int steps_ = 0;  // 0: the data set's default
  uint32_t seed_ = 1;
  bool list_ = false;
};

GenerateCommand::GenerateCommand(CLI::App& app)
    : Command(app.add_subcommand("generate", "Write a generated time series (raw + JSON sidecar)")) {
  app_->add_option("name", name_, dataset_help());
  app_->add_option("--dims", dims_, "Dims X,Y,Z (default: the data set's)");
  app_->add_option("--steps", steps_, "Time steps (default: the data set's)");
  app_->add_option("--seed", seed_, "Random seed (same seed and device, same bytes)")->capture_default_str();
  app_->add_option("--time", time_, "Write only steps FIRST:LAST[:STRIDE] of the series (needs a per-step --out pattern)");
  app_->add_option("--out", out_, "One .raw file for all steps, or a pattern (step_%03d.raw, step_###.raw) for one per step");
  device_.add(app_, false);
  app_->add_flag("--list", list_, "List the data sets and exit");
  app_->footer(
      "Sidecars name the data set's transfer function (\"transfer_function\") and the generator settings.\n"
      "Examples:\n"
      "  tvray generate blobs --dims 96,96,96 --steps 8 --out data/generated/blobs_96x96x96x8_uint8.raw\n"
      "  tvray generate lambda2 --steps 1 --out /tmp/l2.raw\n"
      "  tvray generate rayleigh-taylor --out data/generated/rt/rt_%02d.raw");
}

int GenerateCommand::run() {
  if (list_) {
    std::printf("%s\n", dataset_help().c_str());
    return 0;
  }
  if (name_.empty()) throw Error("generate: give a data set name (--list lists them)");
  if (out_.empty()) throw Error("generate: --out is required");
  const GeneratedDataset& ds = find_generated_dataset(name_);
  if (steps_ < 0 || (app_->count("--steps") && steps_ < 1)) throw Error("generate: --steps must be >= 1");
  GenerateParams p;
  p.name = ds.name;
  if (!dims_.empty()) p.dims = parse_dims(dims_, "--dims");
  p.steps = steps_;
  p.seed = seed_;

  std::unique_ptr<ClContext> cl;
  if (ds.uses_device) cl = std::make_unique<ClContext>(device_.selector());
  Generator gen(cl.get(), p);
  const GenerateParams& gp = gen.params();
  const bool per_step_files = out_.find('%') != std::string::npos || out_.find('#') != std::string::npos;
  ensure_output_folder(expand_output_pattern(out_, 0, false));
  std::fprintf(stderr, "tvray: generating %s, %s x %d steps, %s, seed %u%s%s\n", ds.name.c_str(),
               to_string(gp.dims).c_str(), gp.steps, voxel_type_name(ds.type), gp.seed, cl ? " on " : "",
               cl ? cl->info().name.c_str() : "");
  auto progress = [&](int t, double seconds) {
    std::fprintf(stderr, "tvray:   step %d/%d: %.2f s (kernel %.0f ms)\n", t + 1, gp.steps, seconds,
                 gen.last_kernel_ms());
  };
  const auto t0 = std::chrono::steady_clock::now();
  int first = 0, last = gp.steps - 1, stride = 1;
  if (!time_.empty()) {
    // Writing a few steps of a long series (e.g. to time one late step) needs
    // one file per step, named by the step's number in the whole series.
    if (!per_step_files) throw Error("generate: --time needs an --out pattern with %d or # (one file per step)");
    const auto r = parse_time_range(time_, "--time");
    first = r[0], last = r[1], stride = r[2];
    if (first < 0 || last >= gp.steps)
      throw Error("generate: --time " + time_ + " is outside the series' steps 0.." + std::to_string(gp.steps - 1));
  }
  if (per_step_files) {
    for (int t = first; t <= last; t += stride) {
      const auto s0 = std::chrono::steady_clock::now();
      write_generated_step(gen, t, expand_output_pattern(out_, t, true));
      progress(t, std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count());
    }
  } else {
    write_generated_series(gen, out_, progress);
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "tvray: wrote %s (%s x %d steps, %s, transfer function '%s') in %.1f s\n", out_.c_str(),
               to_string(gp.dims).c_str(), gp.steps, voxel_type_name(ds.type), ds.transfer_function.c_str(), total);
  return 0;
}

}  // namespace

std::unique_ptr<Command> make_generate_command(CLI::App& app) { return std::make_unique<GenerateCommand>(app); }

}  // namespace tvray

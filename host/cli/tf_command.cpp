// `tvray tf NAME|FILE`: the table the renderer looks up, as JSON: what a peer
// renderer needs to reproduce the transfer function exactly
// (scripts/bench_peers.py).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "host/cli/command.hpp"
#include "tvray/base/transfer_function.hpp"

namespace tvray {
namespace {

class TfCommand : public Command {
 public:
  explicit TfCommand(CLI::App& app)
      : Command(app.add_subcommand("tf", "Print a transfer function's lookup table and material as JSON")) {
    app_->add_option("tf", name_, "Preset name, ParaView colormap JSON, or FILE:NAME (one colormap of several)")
        ->required();
    app_->footer("Table entry i is the RGBA at u = i / (entries - 1) of the value range; lookups are linear.\n"
                 "\"positions\": the data values entries 0 and N-1 stand for, in \"units\"; null for a\n"
                 "normalised map, which is stretched over whatever range it renders.\n"
                 "Example:\n  tvray tf ct-bone > ct-bone-table.json");
  }

  int run() override {
    const TransferFunction tf = TransferFunction::load(name_);
    for (const std::string& w : tf.warnings) std::fprintf(stderr, "tvray: warning: %s\n", w.c_str());
    nlohmann::json table = nlohmann::json::array();
    for (const auto& e : tf.table) table.push_back({e[0], e[1], e[2], e[3]});
    const Material& m = tf.material;  // under ParaView's names, as the TF JSON has them
    const nlohmann::json material = {{"Shade", m.shade},
                                     {"Ambient", m.ambient},
                                     {"Diffuse", m.diffuse},
                                     {"Specular", m.specular},
                                     {"SpecularPower", m.specular_power}};
    const nlohmann::json positions =
        tf.positions ? nlohmann::json::array({tf.positions->lo, tf.positions->hi}) : nlohmann::json();
    const nlohmann::json doc = {{"name", tf.name},   {"entries", tf.table.size()}, {"positions", positions},
                                {"units", tf.units}, {"material", material},       {"table", table}};
    std::printf("%s\n", doc.dump().c_str());
    return 0;
  }

 private:
  std::string name_;
};

}  // namespace

std::unique_ptr<Command> make_tf_command(CLI::App& app) { return std::make_unique<TfCommand>(app); }

}  // namespace tvray

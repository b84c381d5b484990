// `tvray bench --suite FILE`: the bench runs of a JSON suite file, in order,
// in one process. A GPU acceptance run is then a suite file plus a thin
// runner script (scripts/suites/, scripts/gpu_check.sh), and OUT, rewritten
// after every run, keeps what finished when the suite is stopped.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "host/cli/bench/bench_runs.hpp"
#include "host/cli/command.hpp"
#include "host/cli/json_output.hpp"
#include "host/cli/options/option_values.hpp"
#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace tvray {
namespace {

struct SuiteRun {
  std::string name, input;  // input resolved against the suite file's folder
  std::vector<std::string> args, generate;
  bool has_generate = false;
};

struct Suite {
  std::string name;
  double time_limit_s = -1;  // < 0: none
  std::vector<SuiteRun> runs;
};

// PATH as is when absolute, else relative to DIR.
std::string resolve(const fs::path& dir, const std::string& path) {
  const fs::path p(path);
  return p.is_absolute() ? path : (dir / p).lexically_normal().string();
}

std::vector<std::string> string_list(const json& value, const std::string& what) {
  if (!value.is_array()) throw Error(what + ": expected a list of strings");
  std::vector<std::string> out;
  for (const json& item : value) {
    if (!item.is_string()) throw Error(what + ": expected a list of strings, got " + item.dump());
    out.push_back(item.get<std::string>());
  }
  return out;
}

Suite load_suite(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the suite file");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const std::exception& e) {
    throw Error(path + ": malformed JSON: " + e.what());
  }
  if (!doc.is_object()) throw Error(path + ": expected a JSON object with \"name\" and \"runs\"");
  for (const auto& item : doc.items())
    if (item.key() != "name" && item.key() != "time_limit_s" && item.key() != "runs")
      throw Error(path + ": unknown key \"" + item.key() + "\" (name, time_limit_s, runs)");
  Suite s;
  s.name = doc.contains("name") && doc["name"].is_string() ? doc["name"].get<std::string>()
                                                            : fs::path(path).stem().string();
  if (doc.contains("time_limit_s")) {
    if (!doc["time_limit_s"].is_number() || doc["time_limit_s"].get<double>() < 0)
      throw Error(path + ": time_limit_s must be a number of seconds >= 0");
    s.time_limit_s = doc["time_limit_s"].get<double>();
  }
  if (!doc.contains("runs") || !doc["runs"].is_array() || doc["runs"].empty())
    throw Error(path + ": expected a non-empty list \"runs\"");
  const fs::path dir = fs::path(path).parent_path();
  std::set<std::string> names;
  for (size_t i = 0; i < doc["runs"].size(); ++i) {
    const json& r = doc["runs"][i];
    const std::string where = path + ": runs[" + std::to_string(i) + "]";
    if (!r.is_object()) throw Error(where + ": expected an object with \"name\", \"input\", \"args\"");
    for (const auto& item : r.items())
      if (item.key() != "name" && item.key() != "input" && item.key() != "args" && item.key() != "generate")
        throw Error(where + ": unknown key \"" + item.key() + "\" (name, input, args, generate)");
    SuiteRun run;
    if (!r.contains("name") || !r["name"].is_string() || r["name"].get<std::string>().empty())
      throw Error(where + ": every run needs a \"name\"");
    run.name = r["name"].get<std::string>();
    if (!names.insert(run.name).second) throw Error(where + ": run name \"" + run.name + "\" given twice");
    if (!r.contains("input") || !r["input"].is_string() || r["input"].get<std::string>().empty())
      throw Error(where + " (" + run.name + "): every run needs an \"input\" file");
    run.input = resolve(dir, r["input"].get<std::string>());
    if (r.contains("args")) run.args = string_list(r["args"], where + " (" + run.name + "): args");
    if (r.contains("generate")) {
      run.generate = string_list(r["generate"], where + " (" + run.name + "): generate");
      if (run.generate.empty()) throw Error(where + " (" + run.name + "): generate needs a data set name");
      run.has_generate = true;
    }
    s.runs.push_back(run);
  }
  return s;
}

bool has_option(const std::vector<std::string>& args, const std::string& name) {
  for (const std::string& a : args)
    if (a == name || a.rfind(name + "=", 0) == 0) return true;
  return false;
}

// The file that shows a run's input exists: the input itself, or for a
// per-step pattern (step_%02d.raw) the step that the run's --time starts at
// (else step 0).
std::string first_input_file(const SuiteRun& run) {
  if (run.input.find('%') == std::string::npos && run.input.find('#') == std::string::npos) return run.input;
  int first = 0;
  for (size_t i = 0; i + 1 < run.args.size(); ++i)
    if (run.args[i] == "--time") first = parse_time_range(run.args[i + 1], "--time")[0];
  return expand_output_pattern(run.input, first, false);
}

// Creates the run's missing input with `tvray generate`'s own command:
// GENERATE are its arguments; --out (default: the input) is resolved like
// the input.
void generate_input(const SuiteRun& run, const fs::path& dir, const std::string& device) {
  std::vector<std::string> args = {"generate"};
  bool has_out = false;
  for (size_t i = 0; i < run.generate.size(); ++i) {
    const std::string& a = run.generate[i];
    if (a == "--out" && i + 1 < run.generate.size()) {
      args.insert(args.end(), {"--out", resolve(dir, run.generate[++i])});
      has_out = true;
    } else if (a.rfind("--out=", 0) == 0) {
      args.insert(args.end(), {"--out", resolve(dir, a.substr(6))});
      has_out = true;
    } else {
      args.push_back(a);
    }
  }
  if (!has_out) args.insert(args.end(), {"--out", run.input});
  if (!device.empty() && !has_option(run.generate, "--device")) args.insert(args.end(), {"--device", device});
  CLI::App app{"tvray"};
  const std::unique_ptr<Command> generate = make_generate_command(app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes the arguments last first
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw Error("generate options: " + std::string(e.what()));
  }
  generate->run();
  if (!fs::exists(first_input_file(run)))
    throw Error(run.input + ": the run's generate wrote other files than its input");
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int run_bench_suite(const SuiteOptions& o, const BenchRunner& run_one) {
  const Suite suite = load_suite(o.path);
  const fs::path dir = fs::path(o.path).parent_path();
  const double limit = o.time_limit_s >= 0 ? o.time_limit_s : suite.time_limit_s;  // < 0: none
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);

  json runs = json::array();
  for (const SuiteRun& r : suite.runs)
    runs.push_back({{"name", r.name}, {"input", r.input}, {"args", r.args}, {"status", "pending"}});
  std::string device = o.device;  // the selector, until a run names the device it ran on
  const auto t0 = std::chrono::steady_clock::now();
  const auto save = [&](bool complete) {
    if (o.json_path.empty()) return;
    const json doc = {{"suite", suite.name},
                      {"file", o.path},
                      {"device", device.empty() ? json(nullptr) : json(device)},
                      {"time_limit_s", limit >= 0 ? json(limit) : json(nullptr)},
                      {"elapsed_s", seconds_since(t0)},
                      {"complete", complete},
                      {"runs", runs}};
    write_json_atomically(doc, o.json_path);
  };
  save(false);

  int ok = 0, failed = 0, skipped = 0;
  double previous_s = 0;
  for (size_t i = 0; i < suite.runs.size(); ++i) {
    const SuiteRun& run = suite.runs[i];
    const double elapsed = seconds_since(t0);
    // A limit of 0 starts nothing; the first run starts under any other, and
    // each later one only if it would end in time should it take as long as
    // the run before it.
    if (limit >= 0 && (limit == 0 || (i > 0 && elapsed + previous_s > limit))) {
      for (size_t j = i; j < suite.runs.size(); ++j) runs[j]["status"] = "skipped (time limit)";
      skipped = int(suite.runs.size() - i);
      std::fprintf(stderr, "tvray bench --suite: %.1f s of %g s spent: %d run(s) skipped from %s on\n", elapsed,
                   limit, skipped, run.name.c_str());
      break;
    }
    std::printf("== %s (%zu/%zu)\n", run.name.c_str(), i + 1, suite.runs.size());
    std::fflush(stdout);
    std::fprintf(stderr, "tvray bench --suite: run %zu/%zu %s, %.1f s elapsed\n", i + 1, suite.runs.size(),
                 run.name.c_str(), elapsed);
    runs[i]["status"] = "running";
    save(false);
    const auto start = std::chrono::steady_clock::now();
    try {
      if (run.has_generate && !fs::exists(first_input_file(run))) {
        generate_input(run, dir, o.device);
        runs[i]["generate_s"] = seconds_since(start);
      }
      std::vector<std::string> args = {run.input};
      args.insert(args.end(), run.args.begin(), run.args.end());
      if (!o.device.empty() && !has_option(run.args, "--device")) args.insert(args.end(), {"--device", o.device});
      runs[i]["result"] = run_one(args);
      runs[i]["status"] = "ok";
      if (runs[i]["result"].contains("device")) device = runs[i]["result"]["device"];
      ++ok;
    } catch (const std::exception& e) {
      runs[i]["status"] = "failed";
      runs[i]["error"] = printable_text(e.what());
      std::fprintf(stderr, "tvray bench --suite: run %s failed: %s\n", printable_text(run.name).c_str(), printable_text(e.what()).c_str());
      ++failed;
    }
    previous_s = seconds_since(start);
    runs[i]["seconds"] = previous_s;
    save(false);
  }
  save(true);
  std::fprintf(stderr, "tvray bench --suite: %s: %d ok, %d failed, %d skipped in %.1f s%s%s\n", suite.name.c_str(),
               ok, failed, skipped, seconds_since(t0), o.json_path.empty() ? "" : "; results in ",
               o.json_path.c_str());
  return failed ? 1 : 0;
}

}  // namespace tvray

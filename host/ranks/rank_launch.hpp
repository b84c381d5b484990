#pragma once
// Starting other processes: `tvray render --ranks N` runs mpirun with this
// program (host/ranks/rank_launch.cpp), and `tvray bench --ranks` times it.
#include <string>
#include <vector>

namespace tvray {

// Runs mpirun -n `ranks` with this program and `args`; returns mpirun's exit status.
int run_ranks(int ranks, const std::vector<std::string>& args);
// This program's own path; throws tvray::Error naming `what`.
std::string self_path(const std::string& what);
// Runs cmd[0] (searched in PATH) with `cmd` as its argv and waits for it;
// `started` sees its pid first. Returns the exit status (128 + signal).
int run_program(const std::vector<std::string>& cmd, const std::string& what, void (*started)(long pid) = nullptr);
// `args` without `name VALUE` and `name=VALUE`.
std::vector<std::string> without_option(const std::vector<std::string>& args, const std::string& name);

}  // namespace tvray

// `tvray render --ranks N`: runs `mpirun -n N` with this same program and the
// same arguments less --ranks, and waits for it.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "host/ranks/rank_group.hpp"
#include "host/ranks/rank_launch.hpp"
#include "tvray/base/error.hpp"

extern char** environ;

namespace tvray {

namespace {

volatile sig_atomic_t g_mpirun_pid = 0;

// SIGINT or SIGTERM to this launcher goes on to mpirun, which hands it to the
// ranks: they finish their frames and stop, as one process would.
void forward_to_mpirun(int sig) {
  if (g_mpirun_pid > 0) ::kill(pid_t(g_mpirun_pid), sig);
}

}  // namespace

std::vector<std::string> without_option(const std::vector<std::string>& args, const std::string& name) {
  std::vector<std::string> out;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == name) {
      ++i;  // and its value
      continue;
    }
    if (args[i].rfind(name + "=", 0) == 0) continue;
    out.push_back(args[i]);
  }
  return out;
}

std::string self_path(const std::string& what) {
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec || self.empty()) throw Error(what + ": cannot find this program's own path (/proc/self/exe)");
  return self;
}

int run_program(const std::vector<std::string>& cmd, const std::string& what, void (*started)(long pid)) {
  std::vector<std::string> words = cmd;
  std::vector<char*> argv;
  for (std::string& a : words) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ);
  if (rc == ENOENT) throw Error(what + ": " + cmd[0] + " not found in PATH");
  if (rc != 0) throw Error(what + ": cannot start " + cmd[0] + ": " + std::strerror(rc));
  if (started) started(long(pid));
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw Error(what + ": waiting for " + cmd[0] + ": " + std::strerror(errno));
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int run_ranks(int ranks, const std::vector<std::string>& args) {
  if (!RankGroup::built_with_mpi())
    throw Error("--ranks: this tvray was built without MPI (install libopenmpi-dev and rebuild; -DTVRAY_WITH_MPI=ON)");
  // One host: more ranks than cores are allowed (PoCL ranks share the CPU),
  // and no pinning, so each rank's PoCL threads may use every core.
  std::vector<std::string> cmd = {"mpirun", "-n", std::to_string(ranks), "--oversubscribe", "--bind-to", "none"};
  if (::geteuid() == 0) cmd.push_back("--allow-run-as-root");
  cmd.push_back(self_path("--ranks"));
  cmd.insert(cmd.end(), args.begin(), args.end());
  const int code = run_program(cmd, "--ranks", [](long pid) {
    g_mpirun_pid = pid_t(pid);
    struct sigaction sa {};
    sa.sa_handler = forward_to_mpirun;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
  });
  if (code != 0)
    std::fprintf(stderr,
                 "tvray: the %d-rank run failed (mpirun exit status %d); every frame written is whole: rerun to "
                 "render the rest\n",
                 ranks, code);
  return code;
}

}  // namespace tvray

#pragma once
// Running the tvray binary from a test: to completion with its output
// captured, or as a child process the test signals and waits for.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace tvray::test {

struct Run {
  int status = -1;  // the exit status, or 128 + the signal that ended it
  std::string out, err;
};

// The whole file as bytes ("" if it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string tmp(const std::string& name) { return std::string(TVRAY_TEST_TMP) + "/" + name; }

inline int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

inline int status_of(int raw) { return WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw); }

// Runs `tvray ARGS` through the shell with `env` prepended; captures stdout and stderr.
inline Run run_tvray(const std::string& args, const std::string& env = "") {
  const std::string out_file = tmp("stdout.txt"), err_file = tmp("stderr.txt");
  const std::string cmd = env + " " + TVRAY_BINARY + " " + args + " >" + out_file + " 2>" + err_file + " </dev/null";
  Run r;
  r.status = status_of(std::system(cmd.c_str()));
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  return r;
}

// The error contract: non-zero exit, exactly one line on stderr, containing `needle`.
inline void require_one_line_error(const Run& r, const std::string& needle) {
  INFO("stderr: " << r.err);
  CHECK(r.status != 0);
  CHECK(r.status < 128);  // a clean exit, not a crash
  CHECK(count_lines(r.err) == 1);
  CHECK_THAT(r.err, Catch::Contains(needle));
}

// `tvray ARGS...` as a child process (no shell between, so signals reach
// tvray itself), stdout and stderr into `log`.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log) : log_(log) {
    std::vector<std::string> argv_s = {TVRAY_BINARY};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const int err = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    REQUIRE(err == 0);
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  long pid() const { return long(pid_); }
  // Whether it has ended (reaps it); status() then holds its status.
  bool done() {
    if (pid_ <= 0) return true;
    int raw = 0;
    if (::waitpid(pid_, &raw, WNOHANG) != pid_) return false;
    status_ = status_of(raw);
    pid_ = -1;
    return true;
  }
  int wait() {
    if (pid_ > 0) {
      int raw = 0;
      ::waitpid(pid_, &raw, 0);
      status_ = status_of(raw);
      pid_ = -1;
    }
    return status_;
  }
  int status() const { return status_; }
  std::string output() const { return slurp(log_); }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
  std::string log_;
};

}  // namespace tvray::test

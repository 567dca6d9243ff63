// A real triaxd process for the e2e tests and the benchmark: started with fork/exec on
// 127.0.0.1:0, its port read back from the "listening on HOST:PORT" line on its stdout;
// its stderr (the log) goes to a file. Also: run the `triax` CLI and capture its output.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace triax::testutil {

class TriaxdProcess {
 public:
  // Starts `binary args...`; waits up to 30 s for the listening line. nullptr on failure
  // (the daemon's exit status in *exit_status when it exited, else -1).
  static std::unique_ptr<TriaxdProcess> Start(const std::string& binary,
                                              const std::vector<std::string>& args,
                                              const std::string& log_path,
                                              int* exit_status = nullptr) {
    int fds[2];
    if (pipe(fds) != 0) return nullptr;
    const pid_t pid = fork();
    if (pid < 0) return nullptr;
    if (pid == 0) {
      dup2(fds[1], STDOUT_FILENO);
      const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (log >= 0) dup2(log, STDERR_FILENO);
      close(fds[0]);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(binary.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(binary.c_str(), argv.data());
      _exit(127);
    }
    close(fds[1]);
    std::unique_ptr<TriaxdProcess> p(new TriaxdProcess(pid, fds[0]));
    std::string line;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < end) {
      pollfd pfd{fds[0], POLLIN, 0};
      if (poll(&pfd, 1, 100) <= 0) continue;
      char c;
      const ssize_t n = read(fds[0], &c, 1);
      if (n <= 0) break;  // the daemon exited
      if (c != '\n') {
        line += c;
        continue;
      }
      const std::string kPrefix = "listening on ";
      if (line.rfind(kPrefix, 0) == 0) {
        p->port_ = std::stoi(line.substr(line.rfind(':') + 1));
        return p;
      }
      line.clear();
    }
    int st = -1;
    if (waitpid(pid, &st, 0) == pid) {
      p->pid_ = -1;
      if (exit_status) *exit_status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return nullptr;
  }

  ~TriaxdProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    close(out_fd_);
  }

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  void Signal(int sig) { kill(pid_, sig); }
  // Waits up to `timeout` for the exit; returns the exit code (128+signal), or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      usleep(5000);
    }
    return -1;
  }

 private:
  TriaxdProcess(pid_t pid, int fd) : pid_(pid), out_fd_(fd) {}
  pid_t pid_;
  int out_fd_;
  int port_ = 0;
};

struct CliResult {
  int rc = -1;
  std::string out;  // stdout and stderr together
};

// Runs a shell command line and captures its output.
// The whole file (empty when it cannot be read): the daemon's log in failure messages.
inline std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline CliResult RunCommand(const std::string& cmd) {
  CliResult r;
  FILE* f = popen((cmd + " 2>&1").c_str(), "r");
  if (!f) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) r.out.append(buf, n);
  const int st = pclose(f);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace triax::testutil

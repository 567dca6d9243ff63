#include "server/jobs/slurm_client.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <sstream>

extern char** environ;

namespace triax::server {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::string FirstLine(const std::string& s) {
  std::string t = Trim(s);
  return t.substr(0, t.find('\n'));
}

}  // namespace

SlurmJobState ParseSlurmState(const std::string& word) {
  if (word == "RUNNING" || word == "COMPLETING" || word == "STAGE_OUT" || word == "SIGNALING")
    return SlurmJobState::kRunning;
  if (word == "PENDING" || word == "CONFIGURING" || word == "REQUEUED" || word == "REQUEUE_FED" ||
      word == "REQUEUE_HOLD" || word == "RESIZING" || word == "SUSPENDED" ||
      word == "RESV_DEL_HOLD" || word == "STOPPED")
    return SlurmJobState::kPending;
  // COMPLETED, FAILED, CANCELLED, TIMEOUT, PREEMPTED, NODE_FAIL, OUT_OF_MEMORY, BOOT_FAIL,
  // DEADLINE, SPECIAL_EXIT, REVOKED and anything unknown: the job does not run any more.
  return SlurmJobState::kEnded;
}

Result<ProcessResult> RunProcess(const std::vector<std::string>& argv,
                                 const std::vector<std::string>& extra_env,
                                 const std::string& stdin_text, double timeout_s) {
  if (argv.empty()) return Status::InvalidArgument("argv: empty");
  // Everything the child needs is built before fork (only async-signal-safe calls after it).
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; e && *e; ++e) {
    const std::string kv = *e;
    bool overridden = false;
    for (const auto& x : extra_env)
      if (kv.compare(0, x.find('=') + 1, x, 0, x.find('=') + 1) == 0) overridden = true;
    if (!overridden) env_strings.push_back(kv);
  }
  for (const auto& x : extra_env) env_strings.push_back(x);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);

  int in[2], out[2], err[2];
  if (pipe2(in, O_CLOEXEC) != 0) return Status::Unavailable("pipe failed");
  if (pipe2(out, O_CLOEXEC) != 0) {
    close(in[0]);
    close(in[1]);
    return Status::Unavailable("pipe failed");
  }
  if (pipe2(err, O_CLOEXEC) != 0) {
    for (int fd : {in[0], in[1], out[0], out[1]}) close(fd);
    return Status::Unavailable("pipe failed");
  }
  const pid_t pid = fork();
  if (pid < 0) {
    for (int fd : {in[0], in[1], out[0], out[1], err[0], err[1]}) close(fd);
    return Status::Unavailable("fork failed");
  }
  if (pid == 0) {
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);  // triaxd blocks SIGTERM/SIGINT in its threads
    dup2(in[0], STDIN_FILENO);
    dup2(out[1], STDOUT_FILENO);
    dup2(err[1], STDERR_FILENO);
    execvpe(args[0], args.data(), envp.data());
    _exit(127);
  }
  close(in[0]);
  close(out[1]);
  close(err[1]);
  // The script is small (a few hundred bytes): well within a pipe's buffer.
  size_t off = 0;
  while (off < stdin_text.size()) {
    const ssize_t n = write(in[1], stdin_text.data() + off, stdin_text.size() - off);
    if (n <= 0) break;
    off += static_cast<size_t>(n);
  }
  close(in[1]);
  ProcessResult r;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  bool out_open = true, err_open = true, timed_out = false;
  while (out_open || err_open) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd fds[2] = {{out_open ? out[0] : -1, POLLIN, 0}, {err_open ? err[0] : -1, POLLIN, 0}};
    const int pr = poll(fds, 2, static_cast<int>(std::min<int64_t>(left, 1000)));
    if (pr < 0 && errno != EINTR) break;
    char buf[4096];
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = read(fds[k].fd, buf, sizeof buf);
      if (n > 0) {
        (k == 0 ? r.out : r.err).append(buf, static_cast<size_t>(n));
      } else {
        (k == 0 ? out_open : err_open) = false;
      }
    }
  }
  close(out[0]);
  close(err[0]);
  if (timed_out) kill(pid, SIGKILL);
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    return Status::Unavailable(argv[0] + " did not answer within " +
                               std::to_string(static_cast<int>(timeout_s)) + " s");
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  if (r.exit_code == 127 && r.out.empty() && r.err.empty())
    return Status::Unavailable("cannot run " + argv[0] + " (not installed, or not in PATH)");
  return r;
}

Result<std::string> CommandSlurmClient::Submit(const SbatchRequest& req) {
  std::vector<std::string> argv = {opt_.sbatch,
                                   "--parsable",
                                   "--job-name=" + req.job_name,
                                   "--cpus-per-task=" + std::to_string(opt_.cpus_per_task),
                                   "--ntasks=1",
                                   "--nodes=1"};
  if (!opt_.output.empty()) argv.push_back("--output=" + opt_.output);
  if (!opt_.partition.empty()) argv.push_back("--partition=" + opt_.partition);
  if (!opt_.time_limit.empty()) argv.push_back("--time=" + opt_.time_limit);
  for (const auto& x : opt_.extra) argv.push_back(x);
  auto r = RunProcess(argv, req.env, req.script, opt_.timeout_s);
  if (!r.ok()) return r.status();
  if (r->exit_code != 0)
    return Status::Unavailable("sbatch failed (exit " + std::to_string(r->exit_code) +
                               "): " + FirstLine(r->err));
  // --parsable: "JOBID" or "JOBID;CLUSTER".
  std::string id = FirstLine(r->out);
  id = id.substr(0, id.find(';'));
  if (id.empty() || id.find_first_not_of("0123456789_") != std::string::npos)
    return Status::Unavailable("sbatch gave no job id: '" + FirstLine(r->out) + "'");
  return id;
}

Result<std::map<std::string, SlurmJobInfo>> CommandSlurmClient::Query(
    const std::vector<std::string>& ids) {
  std::map<std::string, SlurmJobInfo> out;
  if (ids.empty()) return out;
  std::string list;
  for (const auto& id : ids) list += (list.empty() ? "" : ",") + id;
  auto r =
      RunProcess({opt_.squeue, "--noheader", "--states=all", "--format=%i|%T", "--jobs=" + list},
                 {}, "", opt_.timeout_s);
  if (!r.ok()) return r.status();
  if (r->exit_code != 0) {
    // Every id unknown (purged, or from another cluster's life): squeue says so and fails.
    if (r->err.find("Invalid job id") != std::string::npos) return out;
    return Status::Unavailable("squeue failed (exit " + std::to_string(r->exit_code) +
                               "): " + FirstLine(r->err));
  }
  std::istringstream in(r->out);
  std::string line;
  while (std::getline(in, line)) {
    line = Trim(line);
    const auto bar = line.find('|');
    if (bar == std::string::npos) continue;
    SlurmJobInfo info;
    info.raw = line.substr(bar + 1);
    info.state = ParseSlurmState(info.raw);
    out[line.substr(0, bar)] = info;
  }
  return out;
}

Status CommandSlurmClient::Cancel(const std::string& slurm_id) {
  auto r = RunProcess({opt_.scancel, slurm_id}, {}, "", opt_.timeout_s);
  if (!r.ok()) return r.status();
  if (r->exit_code != 0)
    return Status::Unavailable("scancel " + slurm_id + " failed: " + FirstLine(r->err));
  return Status::Ok();
}

}  // namespace triax::server

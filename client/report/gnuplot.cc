#include "client/report/gnuplot.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

extern char** environ;

namespace triax::client {
namespace {

constexpr size_t kMaxErrorChars = 2000;

// The temporary directory, removed with everything in it when this goes out of scope.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/triax-gnuplot-XXXXXX";
    if (mkdtemp(tmpl.data())) path_ = tmpl;
  }
  ~TempDir() {
    if (path_.empty()) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  bool ok() const { return !path_.empty(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  if (s.size() > kMaxErrorChars) s = s.substr(0, kMaxErrorChars) + "...";
  return s;
}

}  // namespace

std::string GnuplotQuote(std::string_view s) {
  std::string o = "'";
  o.reserve(s.size() + 2);
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\'')
      o += "''";
    else if (u < 0x20 || u == 0x7f)
      o += ' ';
    else
      o += c;
  }
  return o + "'";
}

Status RunGnuplot(const std::string& script, const std::string& output, const std::string& flag) {
  // The output first: its own error, before any temporary file exists.
  const bool existed = std::filesystem::exists(output);
  {
    const int fd = ::open(output.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0)
      return Status::InvalidArgument(
          fmt::format("{}: cannot write {}: {}", flag, output, std::strerror(errno)));
    ::close(fd);
  }
  auto drop_output = [&] {
    if (!existed) ::unlink(output.c_str());
  };
  TempDir dir;
  if (!dir.ok()) {
    drop_output();
    return Status::Internal(
        fmt::format("cannot make a temporary directory: {}", std::strerror(errno)));
  }
  const std::string script_path = (dir.path() / "plot.gp").string();
  const std::string err_path = (dir.path() / "gnuplot.err").string();
  {
    std::ofstream f(script_path);
    f << script;
    f.close();
    if (!f) {
      drop_output();
      return Status::Internal("cannot write the gnuplot script in " + dir.path().string());
    }
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  std::string arg0 = "gnuplot";
  std::vector<char*> argv = {arg0.data(), const_cast<char*>(script_path.c_str()), nullptr};
  pid_t pid = 0;
  const int spawn_rc = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawn_rc != 0) {
    drop_output();
    if (spawn_rc == ENOENT)
      return Status::FailedPrecondition("gnuplot is not installed (Debian: gnuplot-nox)");
    return Status::Internal(fmt::format("cannot run gnuplot: {}", std::strerror(spawn_rc)));
  }
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) {
      drop_output();
      return Status::Internal(fmt::format("waiting for gnuplot: {}", std::strerror(errno)));
    }
  }
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) return Status::Ok();
  std::string err = ReadAll(err_path);
  drop_output();
  if (WIFSIGNALED(wstatus))
    return Status::Internal(fmt::format("gnuplot died of signal {}: {}", WTERMSIG(wstatus), err));
  return Status::Internal(
      fmt::format("gnuplot failed (exit status {}): {}", WEXITSTATUS(wstatus), err));
}

}  // namespace triax::client

#include "client/report/progress.h"

#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace triax::client {

ProgressTracker::ProgressTracker(const v1::JobSpec& spec)
    : est_(spec), n_(spec.has_num_clumps() ? spec.num_clumps() : 7500) {}

std::string ProgressTracker::Line(int width) const {
  width = std::max(width, 20);
  const int limit = width - 1;
  const bool any = est_.any();
  const double done = est_.progress();
  const v1::Sample& last = est_.last();
  const std::string pct = fmt::format("{:3.0f}%", 100 * done);
  const std::string phase =
      any ? std::string(est_.phase() == v1::PHASE_SHEAR ? "shear" : "compaction")
          : std::string("waiting");
  // Fields by importance; the tail ones are dropped first when the line does not fit.
  std::vector<std::string> fields = {fmt::format("{} {}", pct, phase),
                                     fmt::format("ETA {}", FormatEta(eta_s()))};
  if (any && est_.phase() == v1::PHASE_SHEAR) {
    fields.insert(fields.begin() + 1, fmt::format("eps_ax={:.4f}", last.eps_ax()));
    fields.push_back(fmt::format("q={:.4g}kPa", last.q_pa() / 1e3));
    fields.push_back(fmt::format("eps_V={:+.4f}", last.eps_v()));
    fields.push_back(fmt::format("rattlers={} ({:.1f}%)", last.rattlers(),
                                 100.0 * static_cast<double>(last.rattlers()) / std::max(1, n_)));
  } else if (any) {
    // Compaction: what it is waiting for, p against P_c and u_F against its gate (eps_ax
    // and eps_V of a box still shrinking from its cloud say nothing to the reader).
    fields.insert(fields.begin() + 1,
                  fmt::format("p={:.4g}/{:.4g}kPa", last.p_pa() / 1e3, est_.pc_pa() / 1e3));
    fields.insert(fields.begin() + 2,
                  fmt::format("u_F={:.2g}/{:.2g}", last.unbalanced(), est_.unbalanced_max()));
    fields.push_back(fmt::format("e={:.4f}", last.e()));
  }
  constexpr int kMinBar = 10, kMaxBar = 40;
  for (;;) {
    std::string stats;
    for (const auto& f : fields) {
      stats += ' ';
      stats += f;
    }
    const int room = limit - static_cast<int>(stats.size()) - 2;  // the brackets
    if (room >= kMinBar || fields.size() <= 1) {
      const int bar = std::clamp(room, 0, kMaxBar);
      const int fill = static_cast<int>(done * bar);
      std::string line(1, '[');
      line.append(fill, '#');
      line.append(bar - fill, '.');
      line += ']';
      line += stats;
      if (static_cast<int>(line.size()) > limit) line.resize(limit);
      return line;
    }
    fields.pop_back();
  }
}

std::string ProgressTracker::Record() const {
  const v1::Sample& last = est_.last();
  return fmt::format(
      "seq={} phase={} eps_ax={:.6f} q_kpa={:.6g} eps_v={:.6f} rattlers={} p_kpa={:.6g} "
      "u_f={:.4g} progress={:.3f} eta_s={:.1f}",
      last.seq(), v1::Phase_Name(last.phase()).substr(6), last.eps_ax(), last.q_pa() / 1e3,
      last.eps_v(), last.rattlers(), last.p_pa() / 1e3, last.unbalanced(), progress(), eta_s());
}

std::string FormatEta(double s) {
  if (s < 0) return "--";
  if (s < 60) return fmt::format("{:.0f}s", s);
  if (s < 3600) return fmt::format("{:.0f}m{:02.0f}s", std::floor(s / 60), std::fmod(s, 60));
  return fmt::format("{:.0f}h{:02.0f}m", std::floor(s / 3600), std::fmod(s / 60, 60));
}

int TerminalWidth(int fd) {
  if (const char* c = std::getenv("COLUMNS")) {
    char* end = nullptr;
    const long v = std::strtol(c, &end, 10);
    if (end != c && *end == '\0' && v > 0 && v < 10000) return static_cast<int>(v);
  }
  winsize ws{};
  if (ioctl(fd, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  return 80;
}

}  // namespace triax::client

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
    : pc_pa_(spec.has_confining_pressure_pa() ? spec.confining_pressure_pa() : 100e3),
      unbalanced_max_(spec.compaction().has_unbalanced_max() ? spec.compaction().unbalanced_max()
                                                             : 1e-2),
      stop_strain_(spec.shear().has_stop_strain() ? spec.shear().stop_strain() : 0.8),
      n_(spec.has_num_clumps() ? spec.num_clumps() : 7500) {}

void ProgressTracker::Add(const v1::Sample& s) {
  if (!any_ || s.phase() != phase_) {
    // A new phase: its clock starts at the last sample of the previous one (or here).
    phase_wall0_ = any_ ? last_.wall_time_s() : s.wall_time_s();
    phase_ = s.phase();
    progress_ = 0;
    u_max_seen_ = 0;
  }
  any_ = true;
  last_ = s;
  double f = 0;
  if (s.phase() == v1::PHASE_SHEAR) {
    f = stop_strain_ > 0 ? s.eps_ax() / stop_strain_ : 0;
  } else if (s.phase() == v1::PHASE_COMPACTION) {
    const double fp = pc_pa_ > 0 ? std::clamp(s.p_pa() / pc_pa_, 0.0, 1.0) : 0.0;
    double fu = 0;
    if (fp > 0.9) {
      u_max_seen_ = std::max(u_max_seen_, s.unbalanced());
      if (s.unbalanced() <= unbalanced_max_)
        fu = 1;
      else if (u_max_seen_ > unbalanced_max_ && s.unbalanced() > 0)
        fu = std::log(u_max_seen_ / s.unbalanced()) / std::log(u_max_seen_ / unbalanced_max_);
    }
    f = 0.5 * fp + 0.5 * std::clamp(fu, 0.0, 1.0);
  }
  progress_ = std::max(progress_, std::clamp(f, 0.0, 1.0));
}

double ProgressTracker::eta_s() const {
  if (!any_ || progress_ < 0.02) return -1;
  if (progress_ >= 1) return 0;
  const double elapsed = last_.wall_time_s() - phase_wall0_;
  if (elapsed <= 0) return -1;
  return elapsed * (1 - progress_) / progress_;
}

std::string ProgressTracker::Line(int width) const {
  width = std::max(width, 20);
  const int limit = width - 1;
  const std::string pct = fmt::format("{:3.0f}%", 100 * progress_);
  const std::string phase = any_ ? std::string(phase_ == v1::PHASE_SHEAR ? "shear" : "compaction")
                                 : std::string("waiting");
  // Fields by importance; the tail ones are dropped first when the line does not fit.
  std::vector<std::string> fields = {fmt::format("{} {}", pct, phase),
                                     fmt::format("ETA {}", FormatEta(eta_s()))};
  if (any_) {
    fields.insert(fields.begin() + 1, fmt::format("eps_ax={:.4f}", last_.eps_ax()));
    fields.push_back(fmt::format("q={:.4g}kPa", last_.q_pa() / 1e3));
    fields.push_back(fmt::format("eps_V={:+.4f}", last_.eps_v()));
    fields.push_back(fmt::format("rattlers={} ({:.1f}%)", last_.rattlers(),
                                 100.0 * static_cast<double>(last_.rattlers()) / std::max(1, n_)));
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
      const int fill = static_cast<int>(progress_ * bar);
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
  return fmt::format(
      "seq={} phase={} eps_ax={:.6f} q_kpa={:.6g} eps_v={:.6f} rattlers={} progress={:.3f} "
      "eta_s={:.1f}",
      last_.seq(), v1::Phase_Name(last_.phase()).substr(6), last_.eps_ax(), last_.q_pa() / 1e3,
      last_.eps_v(), last_.rattlers(), progress_, eta_s());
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

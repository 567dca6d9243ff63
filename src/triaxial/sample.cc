#include "triaxial/sample.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/rng.h"
#include "triaxial/compaction.h"

namespace triax::protocol {

double DefaultCloudFraction(int64_t n) {
  const auto interior = [](double clumps, double f) {
    const double side_over_rb = std::cbrt(clumps * 4.0 / 3.0 * M_PI / f);
    if (side_over_rb <= 2.0) return 1e300;
    return f * std::pow(side_over_rb / (side_over_rb - 2.0), 3);
  };
  const double target = interior(7500, 0.3);
  if (n < 1 || interior(static_cast<double>(n), 0.3) <= target) return 0.3;
  double lo = 0.0, hi = 0.3;  // interior(n, lo) < target < interior(n, hi); it grows with f
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (interior(static_cast<double>(n), mid) < target ? lo : hi) = mid;
  }
  return std::floor(lo * 1e4) / 1e4;
}

Result<std::unique_ptr<dem::Simulation>> GenerateCloud(const dem::ClumpTemplate& t,
                                                       const dem::Material& material,
                                                       const dem::EngineOptions& options,
                                                       const CloudSpec& spec,
                                                       std::stop_token stop) {
  if (spec.n < 1) return Status::InvalidArgument(fmt::format("n: {} must be >= 1", spec.n));
  if (!(spec.bounding_fraction > 0.0 && spec.bounding_fraction <= 0.3))
    return Status::InvalidArgument(
        fmt::format("bounding_fraction: {} is outside (0, 0.3]", spec.bounding_fraction));
  const double rb = t.bounding_radius_m();
  const double vb = 4.0 / 3.0 * M_PI * rb * rb * rb;
  const double side = std::cbrt(spec.n * vb / spec.bounding_fraction);
  Rng rng(spec.seed);
  // Rejection sampling on a grid of cells of side 2 rb: one centre per cell at most.
  const int nc = std::max(1, static_cast<int>(side / (2.0 * rb)));
  const double cell = side / nc;
  std::vector<std::vector<int>> grid(static_cast<size_t>(nc) * nc * nc);
  std::vector<Vec3> centres;
  centres.reserve(spec.n);
  auto cell_of = [&](double v) { return std::clamp(static_cast<int>(v / cell), 0, nc - 1); };
  int64_t attempts = 0;
  const int64_t max_attempts = 200LL * spec.n + 10000;
  // A stop request is polled every kPollEvery attempts and bodies (~0.1 ms of work at the
  // largest N): generating 200,000 clumps takes ~1 s.
  constexpr int64_t kPollEvery = 1024;
  const auto cancelled = [&] {
    return Status::Cancelled(
        fmt::format("generation: stop requested after {} of {} clumps", centres.size(), spec.n));
  };
  while (static_cast<int>(centres.size()) < spec.n) {
    if (attempts % kPollEvery == 0 && stop.stop_requested()) return cancelled();
    if (++attempts > max_attempts)
      return Status::ResourceExhausted(fmt::format(
          "generation: placed {} of {} clumps; lower bounding_fraction", centres.size(), spec.n));
    const Vec3 c(rng.Uniform(rb, side - rb), rng.Uniform(rb, side - rb),
                 rng.Uniform(rb, side - rb));
    const int cx = cell_of(c.x()), cy = cell_of(c.y()), cz = cell_of(c.z());
    bool free = true;
    for (int z = std::max(0, cz - 1); z <= std::min(nc - 1, cz + 1) && free; ++z)
      for (int y = std::max(0, cy - 1); y <= std::min(nc - 1, cy + 1) && free; ++y)
        for (int x = std::max(0, cx - 1); x <= std::min(nc - 1, cx + 1) && free; ++x)
          for (int j : grid[(static_cast<size_t>(z) * nc + y) * nc + x])
            if ((centres[j] - c).squaredNorm() < 4.0 * rb * rb) {
              free = false;
              break;
            }
    if (!free) continue;
    grid[(static_cast<size_t>(cz) * nc + cy) * nc + cx].push_back(static_cast<int>(centres.size()));
    centres.push_back(c);
  }
  std::vector<Quat> orient(spec.n);
  for (Quat& q : orient)
    q = Quat(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal()).normalized();

  auto sim = std::make_unique<dem::Simulation>(material, options);
  const int id = sim->AddTemplate(t);
  sim->AddBox(Vec3::Zero(), Vec3::Constant(side));
  // Add in cell order (z, y, x of the generation grid), stable within a cell.
  int64_t added = 0;
  for (const auto& bucket : grid)
    for (int j : bucket) {
      if (++added % kPollEvery == 0 && stop.stop_requested()) return cancelled();
      sim->AddBody(id, centres[j], orient[j]);
    }
  if (stop.stop_requested()) return cancelled();
  return sim;
}

Result<CompactionResult> CompactIsotropic(
    dem::Simulation& sim, const CompactionSpec& spec,
    const std::function<void(const CompactionResult&)>& progress) {
  if (!(spec.pressure_pa > 0.0)) return Status::InvalidArgument("pressure_pa: must be > 0");
  if (!(spec.gain > 0.0 && spec.gain <= 1.0))
    return Status::InvalidArgument("gain: outside (0, 1]");
  CompactionControl control;
  control.pressure_pa = spec.pressure_pa;
  control.servo_gain = spec.gain;
  control.max_wall_speed_m_s = spec.max_wall_speed_m_s;
  control.pressure_tolerance = spec.pressure_tolerance;
  control.unbalanced_max = spec.unbalanced_max;
  Compactor compactor(control);
  CompactionProgress state{spec.friction_deg, 0};
  sim.SetParticleFriction(spec.friction_deg);
  double v_clp_total = 0.0;
  for (int b = 0; b < sim.num_bodies(); ++b) v_clp_total += sim.body_template(b).volume_m3();
  CompactionResult r;
  for (int64_t step = 0; step < spec.max_steps; ++step) {
    compactor.Servo(sim);
    TRIAX_RETURN_IF_ERROR(sim.Step(1));
    if ((step + 1) % Compactor::kCheckEvery != 0) continue;
    std::string why;
    const CompactionVerdict v = compactor.Check(sim, state, &why);
    const Vec3 lb = BoxLengths(sim);
    r.steps = step + 1;
    r.pressure_pa = WallStresses(sim).mean();
    r.unbalanced = sim.UnbalancedForce();
    r.solid_fraction = v_clp_total / (lb.x() * lb.y() * lb.z());
    if (progress) progress(r);
    if (v == CompactionVerdict::kStalled) return Status(StatusCode::kDeadlineExceeded, why);
    if (v == CompactionVerdict::kDone) {
      sim.box().Stop();
      return r;
    }
  }
  return Status(StatusCode::kDeadlineExceeded,
                fmt::format("compaction: no equilibrium at {} Pa after {} steps", spec.pressure_pa,
                            spec.max_steps));
}

}  // namespace triax::protocol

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
  const bool mono = spec.scales.empty();
  if (!mono && static_cast<int>(spec.scales.size()) != spec.n)
    return Status::InvalidArgument(
        fmt::format("scales: {} values for {} clumps", spec.scales.size(), spec.n));
  const double rb = t.bounding_radius_m();
  const double vb = 4.0 / 3.0 * M_PI * rb * rb * rb;
  // Each clump's bounding radius, and the order of placement: the largest first (random
  // sequential addition jams the big ones last), index order for one size.
  std::vector<double> radius(mono ? 0 : spec.n);
  std::vector<int> order(spec.n);
  std::iota(order.begin(), order.end(), 0);
  double r_max = rb, v_total = 0.0;
  if (!mono) {
    for (int i = 0; i < spec.n; ++i) {
      radius[i] = rb * spec.scales[i];
      r_max = std::max(r_max, radius[i]);
      v_total += 4.0 / 3.0 * M_PI * radius[i] * radius[i] * radius[i];
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return radius[a] > radius[b]; });
  }
  const double side = mono ? std::cbrt(spec.n * vb / spec.bounding_fraction)
                           : std::cbrt(v_total / spec.bounding_fraction);
  Rng rng(spec.seed);
  // Rejection sampling on a grid of cells of side 2 r_max: a cell holds at most one centre
  // of one size (a few of mixed sizes).
  const int nc = std::max(1, static_cast<int>(side / (2.0 * r_max)));
  const double cell = side / nc;
  std::vector<std::vector<int>> grid(static_cast<size_t>(nc) * nc * nc);
  std::vector<Vec3> centres(spec.n);
  int placed = 0;
  auto cell_of = [&](double v) { return std::clamp(static_cast<int>(v / cell), 0, nc - 1); };
  int64_t attempts = 0;
  const int64_t max_attempts = 200LL * spec.n + 10000;
  // A stop request is polled every kPollEvery attempts and bodies (~0.1 ms of work at the
  // largest N): generating 200,000 clumps takes ~1 s.
  constexpr int64_t kPollEvery = 1024;
  const auto cancelled = [&] {
    return Status::Cancelled(
        fmt::format("generation: stop requested after {} of {} clumps", placed, spec.n));
  };
  while (placed < spec.n) {
    if (attempts % kPollEvery == 0 && stop.stop_requested()) return cancelled();
    if (++attempts > max_attempts)
      return Status::ResourceExhausted(fmt::format(
          "generation: placed {} of {} clumps; lower bounding_fraction", placed, spec.n));
    const int i = order[placed];
    const double ri = mono ? rb : radius[i];
    const Vec3 c(rng.Uniform(ri, side - ri), rng.Uniform(ri, side - ri),
                 rng.Uniform(ri, side - ri));
    const int cx = cell_of(c.x()), cy = cell_of(c.y()), cz = cell_of(c.z());
    bool free = true;
    for (int z = std::max(0, cz - 1); z <= std::min(nc - 1, cz + 1) && free; ++z)
      for (int y = std::max(0, cy - 1); y <= std::min(nc - 1, cy + 1) && free; ++y)
        for (int x = std::max(0, cx - 1); x <= std::min(nc - 1, cx + 1) && free; ++x)
          for (int j : grid[(static_cast<size_t>(z) * nc + y) * nc + x]) {
            const double reach = mono ? 4.0 * rb * rb : (ri + radius[j]) * (ri + radius[j]);
            if ((centres[j] - c).squaredNorm() < reach) {
              free = false;
              break;
            }
          }
    if (!free) continue;
    grid[(static_cast<size_t>(cz) * nc + cy) * nc + cx].push_back(i);
    centres[i] = c;
    ++placed;
  }
  std::vector<Quat> orient(spec.n);
  for (Quat& q : orient)
    q = Quat(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal()).normalized();

  auto sim = std::make_unique<dem::Simulation>(material, options);
  // One template per distinct scale.
  std::vector<int> tmpl(spec.n, 0);
  if (mono) {
    const int id = sim->AddTemplate(t);
    std::fill(tmpl.begin(), tmpl.end(), id);
  } else {
    std::vector<std::pair<double, int>> ids;
    for (int i = 0; i < spec.n; ++i) {
      auto it = std::find_if(ids.begin(), ids.end(),
                             [&](const auto& e) { return e.first == spec.scales[i]; });
      if (it == ids.end()) {
        ids.emplace_back(spec.scales[i], sim->AddTemplate(t.Scaled(spec.scales[i])));
        it = ids.end() - 1;
      }
      tmpl[i] = it->second;
    }
  }
  sim->AddBox(Vec3::Zero(), Vec3::Constant(side));
  // Add in cell order (z, y, x of the generation grid), stable within a cell.
  int64_t added = 0;
  for (const auto& bucket : grid)
    for (int j : bucket) {
      if (++added % kPollEvery == 0 && stop.stop_requested()) return cancelled();
      sim->AddBody(tmpl[j], centres[j], orient[j]);
    }
  if (stop.stop_requested()) return cancelled();
  return sim;
}

std::vector<double> DrawScales(const v1::SizeSpec& size, int n, uint64_t seed) {
  std::vector<double> out;
  if (size.distribution() == v1::SIZE_DISTRIBUTION_UNSPECIFIED) return out;
  Rng rng(seed ^ 0x5a17e5c0ffee1234ULL);  // a stream of its own
  const double ratio = size.has_size_ratio() ? size.size_ratio() : 3.0;
  constexpr int kClasses = 64;
  // Continuous draws go to the nearest of kClasses log-spaced classes in [1, ratio].
  const auto classed = [&](double s) {
    if (ratio <= 1.0) return 1.0;
    const double k = std::round(std::log(s) / std::log(ratio) * (kClasses - 1));
    return std::pow(ratio, std::clamp(k, 0.0, kClasses - 1.0) / (kClasses - 1));
  };
  out.resize(n);
  switch (size.distribution()) {
    case v1::SIZE_DISTRIBUTION_UNIFORM_BY_VOLUME: {
      // Volume pdf constant on [1, b] => number pdf ~ s^-3: inverse CDF of s^-3.
      const double a2 = 1.0, b2 = 1.0 / (ratio * ratio);
      for (double& s : out) s = classed(1.0 / std::sqrt(a2 - rng.Uniform(0.0, 1.0) * (a2 - b2)));
      break;
    }
    case v1::SIZE_DISTRIBUTION_LOGNORMAL: {
      const double sigma = size.has_lognormal_sigma() ? size.lognormal_sigma() : 0.5;
      const double mu = 0.5 * std::log(ratio);
      for (double& s : out) {
        double x = 0.0;
        do x = std::exp(mu + sigma * rng.Normal());
        while (x < 1.0 || x > ratio);
        s = classed(x);
      }
      break;
    }
    case v1::SIZE_DISTRIBUTION_DISCRETE: {
      // Number fractions from volume fractions: n_i ~ f_i / s_i^3; counts by largest remainder.
      const int k = size.sizes_size();
      std::vector<double> w(k);
      double wsum = 0.0;
      for (int i = 0; i < k; ++i) {
        w[i] = size.volume_fractions(i) / std::pow(size.sizes(i), 3);
        wsum += w[i];
      }
      std::vector<int> count(k);
      std::vector<std::pair<double, int>> rem;
      int total = 0;
      for (int i = 0; i < k; ++i) {
        const double exact = n * w[i] / wsum;
        count[i] = static_cast<int>(std::floor(exact));
        total += count[i];
        rem.emplace_back(exact - count[i], i);
      }
      std::sort(rem.begin(), rem.end(), [](const auto& x, const auto& y) {
        return x.first > y.first || (x.first == y.first && x.second < y.second);
      });
      for (int j = 0; total < n; ++j, ++total) ++count[rem[j % k].second];
      int at = 0;
      for (int i = 0; i < k; ++i)
        for (int c = 0; c < count[i]; ++c) out[at++] = size.sizes(i);
      // Shuffled so that positions do not follow sizes (Fisher-Yates on the size stream).
      for (int i = n - 1; i > 0; --i) {
        const int j = std::min(i, static_cast<int>(rng.Uniform(0.0, i + 1.0)));
        std::swap(out[i], out[j]);
      }
      break;
    }
    default:
      out.clear();
  }
  return out;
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

#include "triaxial/campaign.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "triaxial/runner.h"
#include "triaxial/spec_fields.h"

namespace triax::protocol {

Status SetSweepField(v1::JobSpec& s, const std::string& f, double v) {
  const std::vector<const SpecField*> targets = SweepTargets(f);
  if (targets.empty()) {
    std::string known;
    for (const auto& k : SweepableFields()) known += (known.empty() ? "" : ", ") + k;
    return Status::InvalidField("field",
                                fmt::format("'{}' is not sweepable (one of: {})", f, known));
  }
  for (const SpecField* t : targets) TRIAX_RETURN_IF_ERROR(SetSpecNumber(&s, *t, v));
  return Status::Ok();
}

Result<std::vector<v1::JobSpec>> ExpandCampaign(const v1::JobSpec& base,
                                                const std::vector<SweepAxis>& axes, SweepMode mode,
                                                size_t max_jobs) {
  // Count first, so nothing is built (or compared) past the limit: a 200,000-value axis or
  // a 1e9 cross product is refused before any per-value work.
  for (size_t i = 0; i < axes.size(); ++i)
    if (axes[i].values.empty())
      return Status::InvalidField(fmt::format("axes[{}].values", i),
                                  fmt::format("empty for field {}", axes[i].field));
  {
    std::map<std::string, size_t> seen;  // a repeated axis would only repeat jobs
    for (size_t i = 0; i < axes.size(); ++i) {
      auto [it, fresh] = seen.emplace(axes[i].field, i);
      if (!fresh)
        return Status::InvalidField(
            fmt::format("axes[{}].field", i),
            fmt::format("{} is already axes[{}]", axes[i].field, it->second));
    }
  }
  // One-at-a-time: a "seed" axis is the replicate dimension, crossed with every setting
  // (the base and each knob value), so every setting is judged over the same seeds.
  int seed_axis = -1;
  if (mode == SweepMode::kOneAtATime)
    for (size_t i = 0; i < axes.size(); ++i)
      if (axes[i].field == "seed") seed_axis = static_cast<int>(i);  // one: fields are distinct
  double count = 1.0;
  if (mode == SweepMode::kCrossProduct) {
    for (const auto& a : axes) count *= static_cast<double>(a.values.size());
  } else {
    for (size_t i = 0; i < axes.size(); ++i)
      if (static_cast<int>(i) != seed_axis) count += static_cast<double>(axes[i].values.size());
    if (seed_axis >= 0) count *= static_cast<double>(axes[seed_axis].values.size());
  }
  if (count > static_cast<double>(max_jobs))
    return Status::ResourceExhausted(
        fmt::format("campaign: {:.0f} jobs exceed the limit of {}", count, max_jobs));
  for (size_t i = 0; i < axes.size(); ++i) {
    const std::vector<double>& v = axes[i].values;
    for (size_t j = 0; j < v.size(); ++j)
      if (!std::isfinite(v[j]))
        return Status::InvalidField(
            fmt::format("axes[{}].values[{}]", i, j),
            fmt::format("{} = {} is not a finite number", axes[i].field, v[j]));
    // A repeated value would only repeat jobs: sorted indices, O(n log n); the first repeat
    // in value order of appearance is named (the smallest j with an equal values[k], k < j).
    std::vector<size_t> idx(v.size());
    for (size_t j = 0; j < idx.size(); ++j) idx[j] = j;
    std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
    size_t best_j = v.size(), best_k = 0;
    for (size_t n = 0; n + 1 < idx.size();) {
      size_t m = n + 1;
      while (m < idx.size() && v[idx[m]] == v[idx[n]]) ++m;
      if (m - n > 1 && idx[n + 1] < best_j) best_j = idx[n + 1], best_k = idx[n];
      n = m;
    }
    if (best_j < v.size())
      return Status::InvalidField(
          fmt::format("axes[{}].values[{}]", i, best_j),
          fmt::format("{} = {} repeats values[{}]", axes[i].field, v[best_j], best_k));
    v1::JobSpec probe = base;
    TRIAX_RETURN_IF_ERROR(SetSweepField(probe, axes[i].field, v.front()));
  }

  std::vector<v1::JobSpec> jobs;
  auto finish = [&](v1::JobSpec s, const std::string& where) -> Status {
    s = WithDefaults(s);
    Status v = ValidateJobSpec(s);
    if (!v.ok()) return v.WithContext(where);
    jobs.push_back(std::move(s));
    return Status::Ok();
  };
  if (mode == SweepMode::kOneAtATime) {
    // Settings in order (the base first), each repeated over the seeds (seed fastest).
    const size_t seeds = seed_axis >= 0 ? axes[seed_axis].values.size() : 1;
    auto replicate = [&](const v1::JobSpec& s, const std::string& where) -> Status {
      for (size_t k = 0; k < seeds; ++k) {
        v1::JobSpec r = s;
        std::string w = where;
        if (seed_axis >= 0) {
          const double v = axes[seed_axis].values[k];
          TRIAX_RETURN_IF_ERROR(SetSweepField(r, "seed", v));
          w += fmt::format(", axes[{}].values[{}] (seed = {})", seed_axis, k, v);
        }
        TRIAX_RETURN_IF_ERROR(finish(r, w));
      }
      return Status::Ok();
    };
    TRIAX_RETURN_IF_ERROR(replicate(base, "base"));
    for (size_t i = 0; i < axes.size(); ++i) {
      if (static_cast<int>(i) == seed_axis) continue;
      for (size_t j = 0; j < axes[i].values.size(); ++j) {
        v1::JobSpec s = base;
        TRIAX_RETURN_IF_ERROR(SetSweepField(s, axes[i].field, axes[i].values[j]));
        TRIAX_RETURN_IF_ERROR(replicate(s, fmt::format("axes[{}].values[{}] ({} = {})", i, j,
                                                       axes[i].field, axes[i].values[j])));
      }
    }
    return jobs;
  }
  std::vector<size_t> idx(axes.size(), 0);
  while (true) {
    v1::JobSpec s = base;
    std::string where;
    for (size_t i = 0; i < axes.size(); ++i) {
      TRIAX_RETURN_IF_ERROR(SetSweepField(s, axes[i].field, axes[i].values[idx[i]]));
      where += fmt::format("{}axes[{}].values[{}] ({} = {})", where.empty() ? "" : ", ", i, idx[i],
                           axes[i].field, axes[i].values[idx[i]]);
    }
    TRIAX_RETURN_IF_ERROR(finish(s, where.empty() ? "base" : where));
    size_t k = axes.size();
    while (k > 0 && ++idx[k - 1] == axes[k - 1].values.size()) {
      idx[k - 1] = 0;
      --k;
    }
    if (k == 0) break;
  }
  return jobs;
}

namespace {

std::vector<double> Linspace(double a, double b, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(n == 1 ? a : a + (b - a) * i / (n - 1));
  return v;
}

int Scaled(int n, double scale, int at_least) {
  return std::max(at_least, static_cast<int>(std::lround(n * scale)));
}

}  // namespace

Result<CampaignPreset> MakePreset(const std::string& name, double scale) {
  if (!(scale > 0.0 && scale <= 1.0))
    return Status::InvalidField("scale", fmt::format("{} is outside (0, 1]", scale));
  CampaignPreset p;
  p.name = name;
  // I_n grows as 1/scale up to 2e-3 (mini_s2: all 21 jobs of N = 400 complete there; at 1e-2
  // small samples are far from quasi-static).
  const double in = std::min(2e-3, 2e-4 / scale);
  if (name == "s1") {
    const int points = Scaled(40, scale, 3);
    const int n_max = Scaled(20000, scale, 200);
    std::vector<double> ns;
    for (int i = 1; i <= points; ++i)
      ns.push_back(std::round(static_cast<double>(n_max) * i / points));
    p.base.set_confining_pressure_pa(100e3);
    p.base.mutable_compaction()->set_target_e0(0.60);
    p.base.mutable_shear()->set_inertial_number(in);
    p.axes = {{"num_clumps", ns}};
    p.description = fmt::format(
        "S1 (RVE): {} sizes N = {:.0f}..{:.0f}, P_c = 100 kPa, target e_0 = 0.60, I_n = {:g}",
        points, ns.front(), ns.back(), in);
  } else if (name == "s2") {
    const int n = Scaled(7500, scale, 200);
    const int phis = Scaled(15, scale, 3);
    p.base.set_num_clumps(n);
    p.base.mutable_shear()->set_inertial_number(in);
    p.axes = {{"confining_pressure_pa", {250, 2e3, 10e3, 40e3, 100e3, 200e3, 400e3}},
              {"compaction.friction_deg", Linspace(0.01, 27.0, phis)}};
    p.description = fmt::format(
        "S2 (CSL): N = {}, 7 P_c from 0.25 to 400 kPa x {} phi_comp from 0.01 to 27 deg "
        "({} jobs), I_n = {:g}",
        n, phis, 7 * phis, in);
  } else if (name == "speed-accuracy") {
    // SPEC §6: each knob alone around a fine reference, every setting at the same 5 seeds
    // (the seed axis is the replicate dimension of a one-at-a-time sweep).
    const int n = Scaled(1000, scale, 200);
    p.base.set_num_clumps(n);
    p.base.mutable_shear()->set_inertial_number(in);
    p.base.mutable_numerics()->set_time_step_factor(0.05);
    p.mode = SweepMode::kOneAtATime;
    p.axes = {{"numerics.time_step_factor", {0.1, 0.2, 0.3, 0.4, 0.5}},
              {"numerics.skin_factor", {0.1, 1.0}},
              // Around the job defaults (job_spec.cc WithDefaults): the compaction's memory
              // servo at gain 1.0 (the ceiling) and cap 1 m/s, the shear's at gain 0.5.
              {"compaction.servo_gain", {0.5, 0.75}},
              {"compaction.max_wall_speed_m_s", {0.5, 2.0}},
              {"shear.servo_gain", {0.25, 1.0}},
              {"sampling.strain_interval", {0.005, 0.01}},
              {"num_clumps", {std::round(n / 2.0), 2.0 * n}},
              {"shear.inertial_number", {2.5 * in, 5.0 * in, 10.0 * in}},
              {"numerics.contact_precision", {v1::CONTACT_PRECISION_FLOAT_GEOMETRY}},
              {"seed", {1, 2, 3, 4, 5}}};
    p.description = fmt::format(
        "speed-accuracy: reference N = {}, I_n = {:g}, dt factor 0.05, skin 0.3, the default "
        "servos (compaction: memory servo, gain 1.0, cap 1 m/s; shear: gain 0.5); each knob "
        "varied alone (dt factor, skin, compaction gain and wall-speed cap, shear gain, "
        "sampling interval, N, I_n, float contact geometry), every setting at seeds 1-5 ({} "
        "jobs)",
        n, in, 22 * 5);
  } else if (name == "stability") {
    p.base.set_num_clumps(200);
    p.base.mutable_numerics()->set_allow_supercritical_dt(true);
    p.base.mutable_shear()->set_inertial_number(1e-3);
    p.base.mutable_shear()->set_stop_strain(0.05);
    p.base.mutable_limits()->set_wall_time_s(600);
    p.axes = {{"numerics.time_step_factor", {0.1, 0.5, 1.0, 1.5, 2.5}},
              {"material.restitution", {0.01, 0.1, 0.5, 0.9, 0.99}},
              {"servo_gain", {0.25, 0.5, 1.0}}};
    p.description =
        "stability: N = 200, time-step factor x e_n x servo gain (75 jobs), short shear";
  } else {
    return Status::InvalidField(
        "preset", fmt::format("'{}' is not one of s1, s2, speed-accuracy, stability", name));
  }
  return p;
}

}  // namespace triax::protocol

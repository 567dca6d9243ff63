#include "dem/simulation.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/units.h"

namespace triax::dem {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// exp of a rotation vector theta [rad] as a unit quaternion.
Quat RotationQuat(const Vec3& theta) {
  const double angle = theta.norm();
  if (angle < 1e-14)
    return Quat(1.0, 0.5 * theta.x(), 0.5 * theta.y(), 0.5 * theta.z()).normalized();
  const double s = std::sin(0.5 * angle) / angle;
  return Quat(std::cos(0.5 * angle), s * theta.x(), s * theta.y(), s * theta.z());
}

Vec3 OmegaFromL(const Quat& q, const Vec3& inv_i, const Vec3& l) {
  const Mat3 r = q.toRotationMatrix();
  return r * inv_i.cwiseProduct(r.transpose() * l);
}

// Leapfrog applies the force evaluated at t_{n+1} over [t_{n+1/2}, t_{n+3/2}]. A contact
// that began at t_{n+1} - tau, inside the last step, has a dashpot force that jumps to
// c_n v0 at onset, so its true impulse over that window plus the part of [t_n, t_{n+1/2}]
// after onset is c_n v0 (dt/2 + tau): the first evaluation's dashpot is scaled by
// 1/2 + tau/dt, tau = delta / (d delta/dt). Without it the onset phase makes a random error
// of relative size ~ xi omega0 dt in the restitution (0.9% at 180 steps per contact for
// e_n = 0.5); with it the error is second order. Returns 1 for a contact already touching.
inline double OnsetDampingScale(double f_n_prev, const Vec3& ft_prev, double delta, double vn_now,
                                double dt) {
  if (f_n_prev > 0.0 || dt <= 0.0 || vn_now >= 0.0) return 1.0;
  if (ft_prev.x() != 0.0 || ft_prev.y() != 0.0 || ft_prev.z() != 0.0) return 1.0;
  const double tau = delta / -vn_now;
  return tau < dt ? 0.5 + tau / dt : 1.0;
}

// Damping ratio with a one-entry memo: fixed e_n (or a repeated mean) costs one solve.
double DampingRatioCached(RestitutionLaw law, double e, double& last_e, double& last_xi) {
  if (e == last_e) return last_xi;
  Result<double> xi = DampingRatio(law, e);
  last_e = e;
  last_xi = xi.ok() ? *xi : 0.0;  // e was validated in (0, 1]: the solver cannot fail
  return last_xi;
}

}  // namespace

const char* EngineFailureName(EngineFailure f) {
  switch (f) {
    case EngineFailure::kNone:
      return "none";
    case EngineFailure::kNonFinite:
      return "non_finite";
    case EngineFailure::kExcessiveOverlap:
      return "excessive_overlap";
    case EngineFailure::kThroughWall:
      return "through_wall";
    case EngineFailure::kEnergyGrowth:
      return "energy_growth";
    case EngineFailure::kTimeStepTooLarge:
      return "time_step_too_large";
    default:
      return "unknown";
  }
}

Simulation::Simulation(Material material, EngineOptions options)
    : material_(std::move(material)), options_(options), rng_(options.seed) {}

Simulation::~Simulation() = default;

int Simulation::AddTemplate(ClumpTemplate t) {
  templates_.push_back(std::move(t));
  return static_cast<int>(templates_.size()) - 1;
}

int Simulation::AddBody(int template_id, const Vec3& position_m, const Quat& orientation,
                        const Vec3& velocity_m_s, const Vec3& angular_velocity_rad_s) {
  const ClumpTemplate& t = templates_.at(template_id);
  const int b = num_bodies();
  if (sph_begin_.empty()) sph_begin_.push_back(0);
  tmpl_.push_back(template_id);
  pos_.push_back(position_m);
  const Quat q = orientation.normalized();
  ori_.push_back(q);
  vel_.push_back(velocity_m_s);
  const Vec3 moments = t.principal_moments_kgm2();
  const Mat3 r = q.toRotationMatrix();
  angmom_.push_back(r * moments.cwiseProduct(r.transpose() * angular_velocity_rad_s));
  angvel_.push_back(angular_velocity_rad_s);
  vel_now_.push_back(velocity_m_s);
  angvel_now_.push_back(angular_velocity_rad_s);
  force_.push_back(Vec3::Zero());
  torque_.push_back(Vec3::Zero());
  mass_.push_back(t.mass_kg());
  inv_mass_.push_back(1.0 / t.mass_kg());
  inv_inertia_.push_back(moments.cwiseInverse());
  const double spread = (moments.maxCoeff() - moments.minCoeff()) / moments.maxCoeff();
  isotropic_.push_back(spread < 1e-9 ? 1 : 0);
  for (const SphereSpec& s : t.spheres()) {
    sph_body_.push_back(b);
    sph_local_.push_back(s.center_m);
    const Vec3 x = position_m + r * s.center_m;
    sph_.push_back({x.x(), x.y(), x.z(), s.radius_m});
    sph_ref_.push_back(x);
  }
  sph_begin_.push_back(static_cast<int32_t>(sph_body_.size()));
  return b;
}

int Simulation::AddWall(const Wall& wall) {
  Wall w = wall;
  w.normal.normalize();
  walls_.push_back(w);
  wall_ref_.push_back(w.point_m.dot(w.normal));
  return static_cast<int>(walls_.size()) - 1;
}

void Simulation::SetVelocity(int b, const Vec3& v) {
  energy_.initial_j += 0.5 * mass_[b] * (v.squaredNorm() - vel_[b].squaredNorm());
  vel_[b] = v;
}

void Simulation::SetAngularVelocity(int b, const Vec3& w) {
  const double before = 0.5 * angvel_[b].dot(angmom_[b]);
  const Mat3 r = ori_[b].toRotationMatrix();
  angmom_[b] = r * inv_inertia_[b].cwiseInverse().cwiseProduct(r.transpose() * w);
  UpdateOmega(b);
  energy_.initial_j += 0.5 * angvel_[b].dot(angmom_[b]) - before;
}

double Simulation::particle_friction_deg(int b) const { return phi_pp_drawn_deg_[b]; }

void Simulation::SetParticleFriction(double friction_deg) {
  const double t = std::tan(DegToRad(friction_deg));
  std::fill(tan_phi_pp_.begin(), tan_phi_pp_.end(), t);
}

void Simulation::RestoreDrawnFriction() {
  for (int b = 0; b < num_bodies(); ++b) tan_phi_pp_[b] = std::tan(DegToRad(phi_pp_drawn_deg_[b]));
}

Status Simulation::Fail(EngineFailure f, std::string message) {
  failure_ = f;
  failure_message_ = std::move(message);
  spdlog::warn("engine failure at step {}: {} ({})", step_, EngineFailureName(f), failure_message_);
  return Status::Aborted(fmt::format("{}: {}", EngineFailureName(f), failure_message_));
}

Status Simulation::Initialize() {
  TRIAX_RETURN_IF_ERROR(material_.Validate());
  std::string bad;
  if (options_.threads < 1 || options_.threads > 256)
    bad += fmt::format("threads: {} is outside [1, 256]; ", options_.threads);
  if (!(options_.skin_factor > 0.0 && options_.skin_factor <= 10.0))
    bad += fmt::format("skin_factor: {} is outside (0, 10]; ", options_.skin_factor);
  if (!(options_.time_step_factor > 0.0 && options_.time_step_factor <= 10.0))
    bad += fmt::format("time_step_factor: {} is outside (0, 10]; ", options_.time_step_factor);
  if (num_bodies() == 0) bad += "bodies: none were added; ";
  if (!bad.empty()) return Status::InvalidArgument(bad.substr(0, bad.size() - 2));

  const int n = num_bodies();
  // Per-body draws, in tag order, four per body: phi_pp, e_pp, phi_pw, e_pw (SPEC §1).
  rng_.Seed(options_.seed);
  phi_pp_drawn_deg_.resize(n);
  tan_phi_pp_.resize(n);
  tan_phi_pw_.resize(n);
  en_pp_.resize(n);
  en_pw_.resize(n);
  const ContactMaterial& pp = material_.particle_particle;
  const ContactMaterial& pw = material_.particle_wall;
  for (int b = 0; b < n; ++b) {
    phi_pp_drawn_deg_[b] = rng_.Uniform(pp.friction_deg.lo, pp.friction_deg.hi);
    en_pp_[b] = rng_.Uniform(pp.restitution.lo, pp.restitution.hi);
    tan_phi_pw_[b] = std::tan(DegToRad(rng_.Uniform(pw.friction_deg.lo, pw.friction_deg.hi)));
    en_pw_[b] = rng_.Uniform(pw.restitution.lo, pw.restitution.hi);
    tan_phi_pp_[b] = std::tan(DegToRad(phi_pp_drawn_deg_[b]));
  }

  r_min_ = 1e300;
  r_max_ = 0.0;
  for (const SphereWorld& s : sph_) {
    r_min_ = std::min(r_min_, s.r);
    r_max_ = std::max(r_max_, s.r);
  }
  skin_ = options_.skin_factor * r_min_;

  // Time step (time_step.h): lightest body, smallest principal moment, largest arm, and the
  // largest damping ratio each contact type can have (its smallest e_n).
  double m_min = 1e300, i_min = 1e300, arm = 0.0;
  for (int b = 0; b < n; ++b) {
    m_min = std::min(m_min, mass_[b]);
    i_min = std::min(i_min, 1.0 / inv_inertia_[b].maxCoeff());
    arm = std::max(arm, templates_[tmpl_[b]].bounding_radius_m());
  }
  auto xi_of = [&](double e) {
    Result<double> xi = DampingRatio(material_.restitution_law, e);
    return xi.ok() ? *xi : 0.0;
  };
  xi_pp_max_ = xi_of(pp.restitution.lo);
  ContactStiffness cpp{std::max(pp.k_n_n_per_m, pp.k_n_n_per_m * pp.kt_over_kn), 0.5 * m_min,
                       0.5 * i_min, arm, xi_pp_max_};
  ContactStiffness cpw{std::max(pw.k_n_n_per_m, pw.k_n_n_per_m * pw.kt_over_kn), m_min, i_min, arm,
                       xi_of(pw.restitution.lo)};
  ts_ = CriticalTimeStep(cpp, options_.time_step_factor);
  if (!walls_.empty()) ts_ = MinTimeStep(ts_, CriticalTimeStep(cpw, options_.time_step_factor));
  if (options_.time_step_factor > 1.0 && !options_.allow_supercritical_dt) {
    (void)Fail(EngineFailure::kTimeStepTooLarge,
               fmt::format("time_step_factor {} exceeds 1: dt {:.4g} s is past the critical "
                           "step {:.4g} s",
                           options_.time_step_factor, ts_.dt_s, ts_.dt_crit_s));
    return Status::FailedPrecondition(failure_message_);
  }
  if (ts_.dt_s > ts_.dt_crit_packing_s)
    spdlog::warn(
        "time step {:.4g} s (factor {}) is past the dense-packing bound {:.4g} s (factor "
        "{:.2g}, time_step.h): a dense damped packing may blow up (ENERGY_GROWTH)",
        ts_.dt_s, ts_.factor, ts_.dt_crit_packing_s, ts_.dt_crit_packing_s / ts_.dt_crit_s);

  SetUpThreads();
  for (int b = 0; b < n; ++b) UpdateOmega(b);
  vel_now_ = vel_;
  angvel_now_ = angvel_;
  double max_disp2 = 0.0;
  UpdateSpheres(0, n, max_disp2);
  RebuildNeighbors();
  energy_ = EnergyBalance{};
  ComputeForces(0.0);  // the first forces: no history increment, no work accounted
  initialized_ = true;
  energy_.kinetic_j = KineticEnergy();
  energy_.initial_j = energy_.kinetic_j + energy_.elastic_j;
  spdlog::debug("engine initialised: {} bodies, {} spheres, dt {:.4g} s (crit {:.4g} s)", n,
                num_spheres(), ts_.dt_s, ts_.dt_crit_s);
  return Status::Ok();
}

void Simulation::SetUpThreads() {
  const int n = num_bodies();
  team_ = std::make_unique<ThreadTeam>(options_.threads);
  acc_.assign(options_.threads, ThreadAccum{});
  for (ThreadAccum& a : acc_) {
    if (options_.threads > 1) {
      a.force.assign(n, Vec3::Zero());
      a.torque.assign(n, Vec3::Zero());
    }
    a.wall_force.assign(walls_.size(), Vec3::Zero());
    a.wall_stiffness.assign(walls_.size(), 0.0);
    a.wall_contacts.assign(walls_.size(), 0);
  }
}

void Simulation::UpdateOmega(int b) {
  if (isotropic_[b]) {
    angvel_[b] = angmom_[b] * inv_inertia_[b].x();
  } else {
    angvel_[b] = OmegaFromL(ori_[b], inv_inertia_[b], angmom_[b]);
  }
}

void Simulation::UpdateSpheres(int b_begin, int b_end, double& max_disp2) {
  for (int b = b_begin; b < b_end; ++b) {
    const Mat3 r = ori_[b].toRotationMatrix();
    for (int s = sph_begin_[b]; s < sph_begin_[b + 1]; ++s) {
      const Vec3 x = pos_[b] + r * sph_local_[s];
      sph_[s].x = x.x();
      sph_[s].y = x.y();
      sph_[s].z = x.z();
      max_disp2 = std::max(max_disp2, (x - sph_ref_[s]).squaredNorm());
    }
  }
}

bool Simulation::NeedsRebuild(double max_disp2) const {
  const double d = std::sqrt(max_disp2);
  if (2.0 * d > skin_) return true;
  double wall_disp = 0.0;
  for (size_t w = 0; w < walls_.size(); ++w)
    wall_disp =
        std::max(wall_disp, std::abs(walls_[w].point_m.dot(walls_[w].normal) - wall_ref_[w]));
  return d + wall_disp > skin_;
}

double Simulation::PairDamping(int body_a, int body_b, int sphere_a, int sphere_b) {
  double m_a = mass_[body_a], m_b = mass_[body_b];
  if (material_.effective_mass == EffectiveMass::kMemberSphere) {
    const double ka = 4.0 / 3.0 * kPi * templates_[tmpl_[body_a]].density_kg_m3();
    const double kb = 4.0 / 3.0 * kPi * templates_[tmpl_[body_b]].density_kg_m3();
    m_a = ka * std::pow(sph_[sphere_a].r, 3);
    m_b = kb * std::pow(sph_[sphere_b].r, 3);
  }
  const double m_eff = m_a * m_b / (m_a + m_b);
  const double xi = DampingRatioCached(
      material_.restitution_law, 0.5 * (en_pp_[body_a] + en_pp_[body_b]), memo_pp_[0], memo_pp_[1]);
  return DampingCoefficient(xi, m_eff, material_.particle_particle.k_n_n_per_m);
}

double Simulation::WallDamping(int body, int sphere) {
  double m = mass_[body];
  if (material_.effective_mass == EffectiveMass::kMemberSphere)
    m = 4.0 / 3.0 * kPi * templates_[tmpl_[body]].density_kg_m3() * std::pow(sph_[sphere].r, 3);
  const double xi =
      DampingRatioCached(material_.restitution_law, en_pw_[body], memo_pw_[0], memo_pw_[1]);
  return DampingCoefficient(xi, m, material_.particle_wall.k_n_n_per_m);
}

void Simulation::RebuildNeighbors() {
  ++rebuilds_;
  const int ns = num_spheres();
  // Cell grid over the spheres' bounding box; cells no smaller than the largest cut-off.
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const SphereWorld& s : sph_) {
    lo = lo.cwiseMin(Vec3(s.x, s.y, s.z));
    hi = hi.cwiseMax(Vec3(s.x, s.y, s.z));
  }
  double h = 2.0 * r_max_ + skin_;
  const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(h));
  // Cap the number of cells (a loose cloud in a large box) at a few per sphere.
  const double max_cells = std::max(64.0, 4.0 * ns);
  while ((std::floor(ext.x() / h) * std::floor(ext.y() / h) * std::floor(ext.z() / h)) > max_cells)
    h *= 1.25;
  const int nx = std::max(1, static_cast<int>(ext.x() / h));
  const int ny = std::max(1, static_cast<int>(ext.y() / h));
  const int nz = std::max(1, static_cast<int>(ext.z() / h));
  const Vec3 inv_cell(nx / ext.x(), ny / ext.y(), nz / ext.z());
  const int ncells = nx * ny * nz;
  cell_start_.assign(ncells + 1, 0);
  sph_cell_.resize(ns);
  auto cell_coord = [&](double v, double l, double inv, int nmax) {
    return std::clamp(static_cast<int>((v - l) * inv), 0, nmax - 1);
  };
  for (int s = 0; s < ns; ++s) {
    const int cx = cell_coord(sph_[s].x, lo.x(), inv_cell.x(), nx);
    const int cy = cell_coord(sph_[s].y, lo.y(), inv_cell.y(), ny);
    const int cz = cell_coord(sph_[s].z, lo.z(), inv_cell.z(), nz);
    sph_cell_[s] = (cz * ny + cy) * nx + cx;
    ++cell_start_[sph_cell_[s] + 1];
  }
  for (int c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(ns);
  {
    std::vector<int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int s = 0; s < ns; ++s) cell_items_[fill[sph_cell_[s]]++] = s;
  }

  pairs_old_.swap(pairs_);
  const double skin = skin_;
  team_->Run([&](int member) {
    ThreadAccum& acc = acc_[member];
    acc.new_pairs.clear();
    std::vector<int32_t> local;
    local.reserve(64);
    int64_t a_begin = 0, a_end = 0;
    ThreadTeam::Range(ns, member, team_->size(), a_begin, a_end);
    for (int a = static_cast<int>(a_begin); a < a_end; ++a) {
      const SphereWorld sa = sph_[a];
      const int body_a = sph_body_[a];
      const int c = sph_cell_[a];
      const int cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      local.clear();
      for (int z = std::max(0, cz - 1); z <= std::min(nz - 1, cz + 1); ++z)
        for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y)
          for (int x = std::max(0, cx - 1); x <= std::min(nx - 1, cx + 1); ++x) {
            const int cc = (z * ny + y) * nx + x;
            for (int k = cell_start_[cc]; k < cell_start_[cc + 1]; ++k) {
              const int b = cell_items_[k];
              if (b <= a || sph_body_[b] == body_a) continue;
              const SphereWorld& sb = sph_[b];
              const double dx = sa.x - sb.x, dy = sa.y - sb.y, dz = sa.z - sb.z;
              const double cut = sa.r + sb.r + skin;
              if (dx * dx + dy * dy + dz * dz < cut * cut) local.push_back(b);
            }
          }
      std::sort(local.begin(), local.end());
      for (int b : local)
        acc.new_pairs.push_back({a, b, body_a, sph_body_[b], 0.0, 0.0, Vec3::Zero()});
    }
  });
  size_t total = 0;
  for (const ThreadAccum& a : acc_) total += a.new_pairs.size();
  pairs_.clear();
  pairs_.reserve(total);
  for (const ThreadAccum& a : acc_)
    pairs_.insert(pairs_.end(), a.new_pairs.begin(), a.new_pairs.end());

  // Carry the histories over: both lists are sorted by (a, b).
  size_t j = 0;
  for (SpherePair& p : pairs_) {
    while (j < pairs_old_.size() &&
           (pairs_old_[j].a < p.a || (pairs_old_[j].a == p.a && pairs_old_[j].b < p.b)))
      ++j;
    if (j < pairs_old_.size() && pairs_old_[j].a == p.a && pairs_old_[j].b == p.b) {
      p.c_n = pairs_old_[j].c_n;
      p.f_n = pairs_old_[j].f_n;
      p.ft = pairs_old_[j].ft;
    } else {
      p.c_n = PairDamping(p.body_a, p.body_b, p.a, p.b);
    }
  }

  // Sphere-wall candidates, sorted by (sphere, wall).
  wpairs_old_.swap(wpairs_);
  wpairs_.clear();
  for (int s = 0; s < ns; ++s) {
    const Vec3 x(sph_[s].x, sph_[s].y, sph_[s].z);
    for (int w = 0; w < num_walls(); ++w)
      if (walls_[w].Distance(x) < sph_[s].r + skin)
        wpairs_.push_back({s, w, sph_body_[s], 0, 0.0, 0.0, Vec3::Zero()});
  }
  j = 0;
  for (WallPair& p : wpairs_) {
    while (j < wpairs_old_.size() &&
           (wpairs_old_[j].sphere < p.sphere ||
            (wpairs_old_[j].sphere == p.sphere && wpairs_old_[j].wall < p.wall)))
      ++j;
    if (j < wpairs_old_.size() && wpairs_old_[j].sphere == p.sphere &&
        wpairs_old_[j].wall == p.wall) {
      p.c_n = wpairs_old_[j].c_n;
      p.f_n = wpairs_old_[j].f_n;
      p.ft = wpairs_old_[j].ft;
    } else {
      p.c_n = WallDamping(p.body, p.sphere);
    }
  }

  for (int s = 0; s < ns; ++s) sph_ref_[s] = Vec3(sph_[s].x, sph_[s].y, sph_[s].z);
  for (int w = 0; w < num_walls(); ++w) wall_ref_[w] = walls_[w].point_m.dot(walls_[w].normal);
}

void Simulation::ComputeForces(double dt) {
  const int threads = Threads();
  const int n = num_bodies();
  const int nw = num_walls();
  const LawParams pp_base{
      material_.particle_particle.k_n_n_per_m,
      material_.particle_particle.k_n_n_per_m * material_.particle_particle.kt_over_kn, 0.0, 0.0};
  const LawParams pw_base{material_.particle_wall.k_n_n_per_m,
                          material_.particle_wall.k_n_n_per_m * material_.particle_wall.kt_over_kn,
                          0.0, 0.0};
  const int64_t np = static_cast<int64_t>(pairs_.size());
  const int64_t nwp = static_cast<int64_t>(wpairs_.size());
  team_->Run([&](int member) {
    ThreadAccum& acc = acc_[member];
    Vec3* f = threads == 1 ? force_.data() : acc.force.data();
    Vec3* tq = threads == 1 ? torque_.data() : acc.torque.data();
    std::fill(f, f + n, Vec3::Zero());
    std::fill(tq, tq + n, Vec3::Zero());
    std::fill(acc.wall_force.begin(), acc.wall_force.end(), Vec3::Zero());
    std::fill(acc.wall_stiffness.begin(), acc.wall_stiffness.end(), 0.0);
    std::fill(acc.wall_contacts.begin(), acc.wall_contacts.end(), 0);
    double e_damp = 0, e_slip = 0, e_el = 0, wall_power = 0, max_ratio = 0;
    bool through = false;
    int64_t p_begin = 0, p_end = 0;
    ThreadTeam::Range(np, member, threads, p_begin, p_end);
    for (int64_t i = p_begin; i < p_end; ++i) {
      SpherePair& p = pairs_[i];
      const SphereWorld& sa = sph_[p.a];
      const SphereWorld& sb = sph_[p.b];
      const Vec3 d(sa.x - sb.x, sa.y - sb.y, sa.z - sb.z);
      const double rsum = sa.r + sb.r;
      const double d2 = d.squaredNorm();
      if (d2 >= rsum * rsum) {
        p.ft.setZero();
        p.f_n = 0.0;
        continue;
      }
      const double dist = std::sqrt(d2);
      const Vec3 nrm = d / dist;
      const double delta = rsum - dist;
      const Vec3 c = Vec3(sb.x, sb.y, sb.z) + nrm * (sb.r - 0.5 * delta);
      const int A = p.body_a, B = p.body_b;
      const Vec3 arm_a = c - pos_[A];
      const Vec3 arm_b = c - pos_[B];
      const Vec3 v_rel = vel_[A] + angvel_[A].cross(arm_a) - vel_[B] - angvel_[B].cross(arm_b);
      const double vn_now =
          (vel_now_[A] + angvel_now_[A].cross(arm_a) - vel_now_[B] - angvel_now_[B].cross(arm_b))
              .dot(nrm);
      const double spin_n = 0.5 * (angvel_[A] + angvel_[B]).dot(nrm);
      LawParams lp = pp_base;
      lp.c_n = p.c_n * OnsetDampingScale(p.f_n, p.ft, delta, vn_now, dt);
      lp.tan_phi = std::min(tan_phi_pp_[A], tan_phi_pp_[B]);
      const ContactResult r =
          EvaluateLinearContact(nrm, delta, v_rel, vn_now, spin_n, lp, dt, p.ft);
      p.f_n = r.f_n;
      f[A] += r.force;
      tq[A] += arm_a.cross(r.force);
      f[B] -= r.force;
      tq[B] -= arm_b.cross(r.force);
      e_damp += r.e_damp;
      e_slip += r.e_slip;
      e_el += r.e_elastic;
      max_ratio = std::max(max_ratio, delta / std::min(sa.r, sb.r));
    }
    ThreadTeam::Range(nwp, member, threads, p_begin, p_end);
    for (int64_t i = p_begin; i < p_end; ++i) {
      WallPair& p = wpairs_[i];
      const Wall& w = walls_[p.wall];
      const SphereWorld& s = sph_[p.sphere];
      const Vec3 x(s.x, s.y, s.z);
      const double dist = w.Distance(x);
      const double delta = s.r - dist;
      if (delta <= 0.0) {
        p.ft.setZero();
        p.f_n = 0.0;
        continue;
      }
      if (dist < 0.0) through = true;
      const Vec3& nrm = w.normal;
      const Vec3 c = x - nrm * (s.r - 0.5 * delta);
      const int A = p.body;
      const Vec3 arm_a = c - pos_[A];
      const Vec3 v_rel = vel_[A] + angvel_[A].cross(arm_a) - w.velocity_m_s;
      const double vn_now = (vel_now_[A] + angvel_now_[A].cross(arm_a) - w.velocity_m_s).dot(nrm);
      const double spin_n = 0.5 * angvel_[A].dot(nrm);
      LawParams lp = pw_base;
      lp.c_n = p.c_n * OnsetDampingScale(p.f_n, p.ft, delta, vn_now, dt);
      lp.tan_phi = tan_phi_pw_[A];
      const ContactResult r =
          EvaluateLinearContact(nrm, delta, v_rel, vn_now, spin_n, lp, dt, p.ft);
      p.f_n = r.f_n;
      f[A] += r.force;
      tq[A] += arm_a.cross(r.force);
      acc.wall_force[p.wall] -= r.force;
      // The wall's one-step force response to its own displacement: k_n + c_n / dt (the
      // dashpot answers a displacement dx made in one step with c_n dx / dt; the onset
      // correction of the first step is left out).
      acc.wall_stiffness[p.wall] += dt > 0.0 ? lp.k_n + p.c_n / dt : lp.k_n;
      acc.wall_contacts[p.wall] += 1;
      wall_power += r.force.dot(w.velocity_m_s);
      e_damp += r.e_damp;
      e_slip += r.e_slip;
      e_el += r.e_elastic;
      max_ratio = std::max(max_ratio, delta / s.r);
    }
    acc.e_damp = e_damp;
    acc.e_slip = e_slip;
    acc.e_elastic = e_el;
    acc.wall_power = wall_power;
    acc.max_overlap_ratio = max_ratio;
    acc.through_wall = through;
  });
  if (threads > 1) {
    // Sum the members' buffers in member order (fixed order: bit-identical for a fixed size).
    team_->Run([&](int member) {
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      for (int64_t b = b_begin; b < b_end; ++b) {
        Vec3 fs = acc_[0].force[b], ts = acc_[0].torque[b];
        for (int t = 1; t < threads; ++t) {
          fs += acc_[t].force[b];
          ts += acc_[t].torque[b];
        }
        force_[b] = fs;
        torque_[b] = ts;
      }
    });
  }
  double e_damp = 0, e_slip = 0, e_el = 0, wall_power = 0;
  max_overlap_ratio_ = 0.0;
  through_wall_ = false;
  for (int w = 0; w < nw; ++w) {
    walls_[w].force_n.setZero();
    walls_[w].stiffness_n_per_m = 0.0;
    walls_[w].contacts = 0;
  }
  for (const ThreadAccum& a : acc_) {
    e_damp += a.e_damp;
    e_slip += a.e_slip;
    e_el += a.e_elastic;
    wall_power += a.wall_power;
    max_overlap_ratio_ = std::max(max_overlap_ratio_, a.max_overlap_ratio);
    through_wall_ = through_wall_ || a.through_wall;
    for (int w = 0; w < nw; ++w) {
      walls_[w].force_n += a.wall_force[w];
      walls_[w].stiffness_n_per_m += a.wall_stiffness[w];
      walls_[w].contacts += a.wall_contacts[w];
    }
  }
  energy_.damping_j += e_damp;
  energy_.slip_j += e_slip;
  energy_.elastic_j = e_el;
  energy_.wall_work_j += wall_power * dt;
}

Status Simulation::Step(int64_t nsteps) {
  if (!initialized_) return Status::FailedPrecondition("Simulation::Step before Initialize");
  if (failure_ != EngineFailure::kNone) return Status::Aborted(failure_message_);
  const int threads = Threads();
  const int n = num_bodies();
  const double dt = ts_.dt_s;
  const double half = 0.5 * dt;
  for (int64_t k = 0; k < nsteps; ++k) {
    if (stop_requested_.load(std::memory_order_relaxed)) {
      stop_requested_.store(false);
      return Status::Cancelled("stop requested");
    }
    const auto t0 = Clock::now();
    team_->Run([&](int member) {
      double max_disp2 = 0.0;
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      for (int b = static_cast<int>(b_begin); b < b_end; ++b) {
        vel_[b] += force_[b] * (inv_mass_[b] * half);
        angmom_[b] += torque_[b] * half;
        pos_[b] += vel_[b] * dt;
        if (isotropic_[b]) {
          angvel_[b] = angmom_[b] * inv_inertia_[b].x();
          ori_[b] = (RotationQuat(angvel_[b] * dt) * ori_[b]).normalized();
        } else {
          const Vec3 w0 = OmegaFromL(ori_[b], inv_inertia_[b], angmom_[b]);
          const Quat q_mid = (RotationQuat(w0 * half) * ori_[b]).normalized();
          const Vec3 w_mid = OmegaFromL(q_mid, inv_inertia_[b], angmom_[b]);
          ori_[b] = (RotationQuat(w_mid * dt) * ori_[b]).normalized();
          angvel_[b] = OmegaFromL(ori_[b], inv_inertia_[b], angmom_[b]);
        }
        // Velocities predicted at t_{n+1} for the dashpots (contact_law.h).
        vel_now_[b] = vel_[b] + force_[b] * (inv_mass_[b] * half);
        const Vec3 l_now = angmom_[b] + torque_[b] * half;
        angvel_now_[b] = isotropic_[b] ? Vec3(l_now * inv_inertia_[b].x())
                                       : OmegaFromL(ori_[b], inv_inertia_[b], l_now);
        UpdateSpheres(b, b + 1, max_disp2);
      }
      acc_[member].max_disp2 = max_disp2;
    });
    double max_disp2 = 0.0;
    for (const ThreadAccum& a : acc_) max_disp2 = std::max(max_disp2, a.max_disp2);
    for (Wall& w : walls_) w.point_m += w.velocity_m_s * dt;
    const auto t1 = Clock::now();
    if (NeedsRebuild(max_disp2)) RebuildNeighbors();
    const auto t2 = Clock::now();
    ComputeForces(dt);
    const auto t3 = Clock::now();
    team_->Run([&](int member) {
      bool ok = true;
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      for (int b = static_cast<int>(b_begin); b < b_end; ++b) {
        vel_[b] += force_[b] * (inv_mass_[b] * half);
        angmom_[b] += torque_[b] * half;
        UpdateOmega(b);
        const double probe = pos_[b].sum() + vel_[b].sum() + angmom_[b].sum();
        ok = ok && std::isfinite(probe);
      }
      acc_[member].finite = ok;
    });
    bool finite = true;
    for (const ThreadAccum& a : acc_) finite = finite && a.finite;
    const auto t4 = Clock::now();
    phase_s_[0] += Seconds(t1, t2);
    phase_s_[1] += Seconds(t2, t3);
    phase_s_[2] += Seconds(t0, t1) + Seconds(t3, t4);
    time_ += dt;
    ++step_;
    if (!finite)
      return Fail(EngineFailure::kNonFinite,
                  "a position, velocity or angular momentum is not finite");
    // Behind a wall first: it also makes the overlap exceed the radius, and is the more telling.
    if (through_wall_)
      return Fail(EngineFailure::kThroughWall, "a sphere centre passed behind a wall");
    if (max_overlap_ratio_ > 1.0)
      return Fail(EngineFailure::kExcessiveOverlap,
                  fmt::format("a contact overlap reached {:.3g} times the sphere radius",
                              max_overlap_ratio_));
    if ((step_ & 63) == 0) TRIAX_RETURN_IF_ERROR(CheckHealth());
  }
  return Status::Ok();
}

Status Simulation::CheckHealth() {
  energy_.kinetic_j = KineticEnergy();
  const double err = energy_.Error();
  const double scale = std::abs(energy_.initial_j) + std::abs(energy_.wall_work_j) +
                       energy_.damping_j + energy_.slip_j + 1e-300;
  if (!std::isfinite(err)) return Fail(EngineFailure::kNonFinite, "energy is not finite");
  if (err > 0.2 * scale + 1e-12)
    return Fail(EngineFailure::kEnergyGrowth,
                fmt::format("energy grew by {:.4g} J beyond the {:.4g} J put in: the time step "
                            "({:.4g} s, factor {}) is unstable for this packing (the dense-"
                            "packing bound is {:.4g} s, factor {:.2g})",
                            err, scale, ts_.dt_s, ts_.factor, ts_.dt_crit_packing_s,
                            ts_.dt_crit_packing_s / ts_.dt_crit_s));
  return Status::Ok();
}

double Simulation::KineticEnergy() const {
  double e = 0.0;
  for (int b = 0; b < num_bodies(); ++b)
    e += 0.5 * mass_[b] * vel_[b].squaredNorm() + 0.5 * angvel_[b].dot(angmom_[b]);
  return e;
}

EnergyBalance Simulation::Energy() const {
  EnergyBalance e = energy_;
  e.kinetic_j = KineticEnergy();
  return e;
}

ContactStats Simulation::Contacts() const {
  ContactStats st;
  const int n = num_bodies();
  st.contacts_per_body.assign(n, 0);
  std::vector<uint64_t> keys;
  double force_sum = 0.0;
  for (const SpherePair& p : pairs_) {
    const SphereWorld& a = sph_[p.a];
    const SphereWorld& b = sph_[p.b];
    const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z, rs = a.r + b.r;
    if (dx * dx + dy * dy + dz * dz >= rs * rs) continue;
    ++st.sphere_contacts;
    force_sum += std::sqrt(p.f_n * p.f_n + p.ft.squaredNorm());
    const uint64_t lo = std::min(p.body_a, p.body_b), hi = std::max(p.body_a, p.body_b);
    keys.push_back(lo << 32 | hi);
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  st.particle_contacts = static_cast<int64_t>(keys.size());
  for (uint64_t k : keys) {
    ++st.contacts_per_body[k >> 32];
    ++st.contacts_per_body[k & 0xffffffffu];
  }
  std::vector<uint64_t> wkeys;
  for (const WallPair& p : wpairs_) {
    const SphereWorld& s = sph_[p.sphere];
    if (walls_[p.wall].Distance(Vec3(s.x, s.y, s.z)) >= s.r) continue;
    ++st.sphere_contacts;
    force_sum += std::sqrt(p.f_n * p.f_n + p.ft.squaredNorm());
    wkeys.push_back(static_cast<uint64_t>(p.body) << 32 | static_cast<uint64_t>(p.wall));
  }
  std::sort(wkeys.begin(), wkeys.end());
  wkeys.erase(std::unique(wkeys.begin(), wkeys.end()), wkeys.end());
  st.wall_contacts = static_cast<int64_t>(wkeys.size());
  for (uint64_t k : wkeys) ++st.contacts_per_body[k >> 32];
  for (int b = 0; b < n; ++b)
    if (st.contacts_per_body[b] <= 1) ++st.rattlers;
  int64_t cm = 0;
  for (uint64_t k : keys)
    if (st.contacts_per_body[k >> 32] > 1 && st.contacts_per_body[k & 0xffffffffu] > 1) ++cm;
  st.z = n > 0 ? 2.0 * st.particle_contacts / n : 0.0;
  st.z_m = n - st.rattlers > 0 ? 2.0 * cm / (n - st.rattlers) : 0.0;
  st.mean_contact_force_n = st.sphere_contacts > 0 ? force_sum / st.sphere_contacts : 0.0;
  return st;
}

std::vector<TouchingContact> Simulation::TouchingContacts() const {
  std::vector<TouchingContact> out;
  for (const SpherePair& p : pairs_) {
    const SphereWorld& a = sph_[p.a];
    const SphereWorld& b = sph_[p.b];
    const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z, rs = a.r + b.r;
    if (dx * dx + dy * dy + dz * dz >= rs * rs) continue;
    out.push_back({p.a, p.b, false, std::abs(p.f_n)});
  }
  for (const WallPair& p : wpairs_) {
    const SphereWorld& s = sph_[p.sphere];
    if (walls_[p.wall].Distance(Vec3(s.x, s.y, s.z)) >= s.r) continue;
    out.push_back({p.sphere, p.wall, true, std::abs(p.f_n)});
  }
  return out;
}

double Simulation::UnbalancedForce() const {
  double contact_sum = 0.0;
  int64_t contacts = 0;
  for (const SpherePair& p : pairs_)
    if (p.f_n > 0.0 || p.ft.squaredNorm() > 0.0) {
      contact_sum += std::sqrt(p.f_n * p.f_n + p.ft.squaredNorm());
      ++contacts;
    }
  for (const WallPair& p : wpairs_)
    if (p.f_n > 0.0 || p.ft.squaredNorm() > 0.0) {
      contact_sum += std::sqrt(p.f_n * p.f_n + p.ft.squaredNorm());
      ++contacts;
    }
  if (contacts == 0 || contact_sum <= 0.0) return 0.0;
  double body_sum = 0.0;
  for (int b = 0; b < num_bodies(); ++b) body_sum += force_[b].norm();
  return (body_sum / num_bodies()) / (contact_sum / contacts);
}

size_t Simulation::MemoryBytes() const {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  size_t bytes = cap(tmpl_) + cap(pos_) + cap(vel_) + cap(angmom_) + cap(angvel_) + cap(vel_now_) +
                 cap(angvel_now_) + cap(force_) + cap(torque_) + cap(ori_) + cap(mass_) +
                 cap(inv_mass_) + cap(inv_inertia_) + cap(isotropic_) + cap(sph_begin_) +
                 cap(phi_pp_drawn_deg_) + cap(tan_phi_pp_) + cap(tan_phi_pw_) + cap(en_pp_) +
                 cap(en_pw_) + cap(sph_body_) + cap(sph_local_) + cap(sph_) + cap(sph_ref_) +
                 cap(pairs_) + cap(pairs_old_) + cap(wpairs_) + cap(wpairs_old_) +
                 cap(cell_start_) + cap(cell_items_) + cap(sph_cell_);
  for (const ThreadAccum& a : acc_)
    bytes += cap(a.force) + cap(a.torque) + cap(a.new_pairs) + cap(a.wall_force);
  return bytes;
}

}  // namespace triax::dem

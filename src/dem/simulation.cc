#include "dem/simulation.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/units.h"
#include "dem/integrator.h"

namespace triax::dem {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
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
  pd_.templates.push_back(std::move(t));
  return static_cast<int>(pd_.templates.size()) - 1;
}

int Simulation::AddBody(int template_id, const Vec3& position_m, const Quat& orientation,
                        const Vec3& velocity_m_s, const Vec3& angular_velocity_rad_s) {
  return pd_.AddBody(template_id, position_m, orientation, velocity_m_s, angular_velocity_rad_s);
}

int Simulation::AddWall(const Wall& wall) {
  Wall w = wall;
  w.normal.normalize();
  walls_.push_back(w);
  if (box_first_wall_ >= 0) box_ = BoxBoundary(&walls_, box_first_wall_);  // storage moved
  return static_cast<int>(walls_.size()) - 1;
}

int Simulation::AddBox(const Vec3& lo_m, const Vec3& hi_m) {
  const int first = num_walls();
  for (int axis = 0; axis < 3; ++axis) {
    Wall lo, hi;
    lo.point_m = lo_m;
    lo.normal = Vec3::Unit(axis);
    hi.point_m = hi_m;
    hi.normal = -Vec3::Unit(axis);
    AddWall(lo);
    AddWall(hi);
  }
  box_first_wall_ = first;
  box_ = BoxBoundary(&walls_, first);
  return first;
}

void Simulation::SetVelocity(int b, const Vec3& v) {
  energy_.initial_j += 0.5 * pd_.mass[b] * (v.squaredNorm() - pd_.vel[b].squaredNorm());
  pd_.vel[b] = v;
}

void Simulation::SetAngularVelocity(int b, const Vec3& w) {
  const double before = 0.5 * pd_.angvel[b].dot(pd_.angmom[b]);
  const Mat3 r = pd_.ori[b].toRotationMatrix();
  pd_.angmom[b] = r * pd_.inv_inertia[b].cwiseInverse().cwiseProduct(r.transpose() * w);
  pd_.UpdateOmega(b);
  energy_.initial_j += 0.5 * pd_.angvel[b].dot(pd_.angmom[b]) - before;
}

double Simulation::particle_friction_deg(int b) const { return pd_.phi_pp_drawn_deg[b]; }

void Simulation::SetParticleFriction(double friction_deg) {
  const double t = std::tan(DegToRad(friction_deg));
  std::fill(pd_.tan_phi_pp.begin(), pd_.tan_phi_pp.end(), t);
}

void Simulation::RestoreDrawnFriction() {
  for (int b = 0; b < num_bodies(); ++b)
    pd_.tan_phi_pp[b] = std::tan(DegToRad(pd_.phi_pp_drawn_deg[b]));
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
  rng_.Seed(options_.seed);
  pd_.DrawMaterial(material_, rng_);
  const ContactMaterial& pp = material_.particle_particle;
  const ContactMaterial& pw = material_.particle_wall;

  r_min_ = 1e300;
  r_max_ = 0.0;
  for (const SphereWorld& s : pd_.sph) {
    r_min_ = std::min(r_min_, s.r);
    r_max_ = std::max(r_max_, s.r);
  }
  nl_.set_skin(options_.skin_factor * r_min_);
  SetUpModel();

  // Time step (time_step.h): per clump template in use (mixed sizes: a template per size),
  // its mass, smallest principal moment and arm, with the model's stiffness and largest
  // damping ratio of each contact type (at its smallest e_n); the smallest step over the
  // templates. (One template: the lightest body, smallest moment and largest arm, as ever.)
  std::vector<uint8_t> used(pd_.templates.size(), 0);
  for (int b = 0; b < n; ++b) used[pd_.tmpl[b]] = 1;
  const ModelStiffness kpp = std::visit(
      [&](const auto& m) {
        return m.TimeStepStiffness(ContactType::kParticleParticle, r_max_, pp.restitution.lo);
      },
      model_);
  const ModelStiffness kpw = std::visit(
      [&](const auto& m) {
        return m.TimeStepStiffness(ContactType::kParticleWall, r_max_, pw.restitution.lo);
      },
      model_);
  bool first = true;
  for (size_t t = 0; t < pd_.templates.size(); ++t) {
    if (!used[t]) continue;
    double m_min = 1e300, i_min = 1e300, arm = 0.0;
    for (int b = 0; b < n; ++b) {
      if (pd_.tmpl[b] != static_cast<int32_t>(t)) continue;
      m_min = std::min(m_min, pd_.mass[b]);
      i_min = std::min(i_min, 1.0 / pd_.inv_inertia[b].maxCoeff());
      arm = std::max(arm, pd_.templates[pd_.tmpl[b]].bounding_radius_m());
    }
    ContactStiffness cpp{kpp.k_n_per_m, 0.5 * m_min, 0.5 * i_min, arm, kpp.xi};
    ContactStiffness cpw{kpw.k_n_per_m, m_min, i_min, arm, kpw.xi};
    TimeStepInfo ts = CriticalTimeStep(cpp, options_.time_step_factor);
    if (!walls_.empty()) ts = MinTimeStep(ts, CriticalTimeStep(cpw, options_.time_step_factor));
    ts_ = first ? ts : MinTimeStep(ts_, ts);
    first = false;
  }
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
  for (int b = 0; b < n; ++b) pd_.UpdateOmega(b);
  pd_.vel_now = pd_.vel;
  pd_.angvel_now = pd_.angvel;
  nl_.Reset(pd_, walls_);
  double max_disp2 = 0.0;
  pd_.UpdateSpheres(0, n, nl_.sphere_ref(), max_disp2);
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

void Simulation::SetUpModel() {
  switch (material_.contact_model) {
    case ContactModelKind::kHertzMindlin:
      model_ = HertzMindlin(material_);
      break;
    case ContactModelKind::kLinear:
    default:
      model_ = LinearSpringDashpot(material_);
      break;
  }
}

void Simulation::SetUpThreads() {
  team_ = std::make_unique<ThreadTeam>(options_.threads);
  scratch_.assign(options_.threads, MemberScratch{});
  forces_.SetUp(options_.threads, num_bodies(), num_walls());
}

ContactHistory Simulation::NewContact(int32_t sphere, int32_t other, bool wall) {
  NewContactInfo info;
  const int body_a = pd_.sph_body[sphere];
  const double r_a = pd_.sph[sphere].r;
  if (wall) {
    info.type = ContactType::kParticleWall;
    info.e_n = pd_.en_pw[body_a];
    info.m_eff_kg = pd_.DampingMass(material_, body_a, sphere);
    info.r_eff_m = r_a;
  } else {
    const int body_b = pd_.sph_body[other];
    const double m_a = pd_.DampingMass(material_, body_a, sphere);
    const double m_b = pd_.DampingMass(material_, body_b, other);
    const double r_b = pd_.sph[other].r;
    info.type = ContactType::kParticleParticle;
    info.e_n = 0.5 * (pd_.en_pp[body_a] + pd_.en_pp[body_b]);
    info.m_eff_kg = m_a * m_b / (m_a + m_b);
    info.r_eff_m = r_a * r_b / (r_a + r_b);
  }
  return std::visit([&](auto& m) { return m.NewContact(info); }, model_);
}

void Simulation::RebuildNeighbors() {
  nl_.Build(pd_, walls_, r_max_, *team_,
            [this](int32_t a, int32_t b, bool wall) { return NewContact(a, b, wall); });
}

void Simulation::AddWeights(int64_t b_begin, int64_t b_end) {
  if (!has_gravity()) return;
  const Vec3 g = gravity_;
  for (int64_t b = b_begin; b < b_end; ++b) pd_.force[b] += pd_.mass[b] * g;
}

void Simulation::ComputeForces(double dt, bool reduce) {
  forces_.Compute(model_, pd_, nl_, walls_, *team_, dt, geometry_precision_, reduce);
  if (reduce) AddWeights(0, num_bodies());
  const ForceTotals& t = forces_.totals();
  max_overlap_ratio_ = t.max_overlap_ratio;
  through_wall_ = t.through_wall;
  energy_.damping_j += t.e_damp_j;
  energy_.slip_j += t.e_slip_j;
  energy_.elastic_j = t.e_elastic_j;
  energy_.wall_work_j += t.wall_power_w * dt;
}

Status Simulation::Step(int64_t nsteps) {
  if (!initialized_) return Status::FailedPrecondition("Simulation::Step before Initialize");
  if (failure_ != EngineFailure::kNone) return Status::Aborted(failure_message_);
  const int threads = Threads();
  const int n = num_bodies();
  const double dt = ts_.dt_s;
  for (int64_t k = 0; k < nsteps; ++k) {
    if (stop_requested_.load(std::memory_order_relaxed)) {
      stop_requested_.store(false);
      return Status::Cancelled("stop requested");
    }
    const auto t0 = Clock::now();
    const Vec3* near_ref = nl_.near_valid() ? nl_.near_ref().data() : nullptr;
    const bool gravity_on = has_gravity();
    const Vec3 g = gravity_;
    team_->Run([&](int member) {
      double max_disp2 = 0.0, max_near2 = 0.0;
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      IntegrateFirstHalf(pd_, static_cast<int>(b_begin), static_cast<int>(b_end), dt,
                         nl_.sphere_ref(), max_disp2, near_ref, &max_near2);
      scratch_[member].max_disp2 = max_disp2;
      scratch_[member].max_near2 = max_near2;
      if (gravity_on) {  // the drift was v_{n+1/2} dt: gravity's work over it, exactly
        double power = 0.0;
        for (int64_t b = b_begin; b < b_end; ++b) power += pd_.mass[b] * g.dot(pd_.vel[b]);
        scratch_[member].gravity_power_w = power;
      }
    });
    double max_disp2 = 0.0, max_near2 = 0.0, gravity_power = 0.0;
    for (const MemberScratch& a : scratch_) {
      max_disp2 = std::max(max_disp2, a.max_disp2);
      max_near2 = std::max(max_near2, a.max_near2);
      gravity_power += a.gravity_power_w;
    }
    if (gravity_on) energy_.gravity_work_j += gravity_power * dt;
    for (Wall& w : walls_) w.point_m += w.velocity_m_s * dt;
    const auto t1 = Clock::now();
    if (nl_.NeedsRebuild(max_disp2, walls_))
      RebuildNeighbors();  // also rebuilds the near list
    else if (nl_.NearNeedsRebuild(max_near2))
      nl_.BuildNear(pd_, *team_);
    const auto t2 = Clock::now();
    ComputeForces(dt, /*reduce=*/false);
    const auto t3 = Clock::now();
    team_->Run([&](int member) {
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      // The force sums of this member's bodies first (one fork fewer than in ComputeForces).
      forces_.Reduce(pd_, b_begin, b_end);
      AddWeights(b_begin, b_end);
      scratch_[member].finite =
          IntegrateSecondHalf(pd_, static_cast<int>(b_begin), static_cast<int>(b_end), dt);
    });
    bool finite = true;
    for (const MemberScratch& a : scratch_) finite = finite && a.finite;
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

double Simulation::KineticEnergy() const { return pd_.KineticEnergy(); }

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
  const std::vector<SphereWorld>& sph = pd_.sph;
  nl_.ForEachPair([&](const SpherePair& p, const ContactHistory& h) {
    const SphereWorld& a = sph[p.a];
    const SphereWorld& b = sph[p.b];
    const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z, rs = a.r + b.r;
    if (dx * dx + dy * dy + dz * dz >= rs * rs) return;
    ++st.sphere_contacts;
    force_sum += std::sqrt(h.f_n * h.f_n + h.ft.squaredNorm());
    const uint64_t lo = std::min(p.body_a, p.body_b), hi = std::max(p.body_a, p.body_b);
    keys.push_back(lo << 32 | hi);
  });
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  st.particle_contacts = static_cast<int64_t>(keys.size());
  for (uint64_t k : keys) {
    ++st.contacts_per_body[k >> 32];
    ++st.contacts_per_body[k & 0xffffffffu];
  }
  std::vector<uint64_t> wkeys;
  nl_.ForEachWallPair([&](const WallPair& p, const ContactHistory& h) {
    const SphereWorld& s = sph[p.sphere];
    if (walls_[p.wall].Distance(Vec3(s.x, s.y, s.z)) >= s.r) return;
    ++st.sphere_contacts;
    force_sum += std::sqrt(h.f_n * h.f_n + h.ft.squaredNorm());
    wkeys.push_back(static_cast<uint64_t>(p.body) << 32 | static_cast<uint64_t>(p.wall));
  });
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
  const std::vector<SphereWorld>& sph = pd_.sph;
  nl_.ForEachPair([&](const SpherePair& p, const ContactHistory& h) {
    const SphereWorld& a = sph[p.a];
    const SphereWorld& b = sph[p.b];
    const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z, rs = a.r + b.r;
    if (dx * dx + dy * dy + dz * dz >= rs * rs) return;
    out.push_back({p.a, p.b, false, std::abs(h.f_n)});
  });
  nl_.ForEachWallPair([&](const WallPair& p, const ContactHistory& h) {
    const SphereWorld& s = sph[p.sphere];
    if (walls_[p.wall].Distance(Vec3(s.x, s.y, s.z)) >= s.r) return;
    out.push_back({p.sphere, p.wall, true, std::abs(h.f_n)});
  });
  return out;
}

double Simulation::UnbalancedForce() const {
  double contact_sum = 0.0;
  int64_t contacts = 0;
  auto add = [&](const ContactHistory& h) {
    if (h.f_n > 0.0 || h.ft.squaredNorm() > 0.0) {
      contact_sum += std::sqrt(h.f_n * h.f_n + h.ft.squaredNorm());
      ++contacts;
    }
  };
  nl_.ForEachPair([&](const SpherePair&, const ContactHistory& h) { add(h); });
  nl_.ForEachWallPair([&](const WallPair&, const ContactHistory& h) { add(h); });
  if (contacts == 0 || contact_sum <= 0.0) return 0.0;
  double body_sum = 0.0;
  for (int b = 0; b < num_bodies(); ++b) body_sum += pd_.force[b].norm();
  return (body_sum / num_bodies()) / (contact_sum / contacts);
}

Mat3 Simulation::ContactStressSum() const {
  Mat3 sum = Mat3::Zero();
  const std::vector<SphereWorld>& sph = pd_.sph;
  // A sphere pair: the force f on A at contact point c, -f on B at the same point:
  // f (x) (c - x_A) + (-f) (x) (c - x_B) = f (x) (x_B - x_A), the branch vector of the bodies.
  nl_.ForEachPair([&](const SpherePair& p, const ContactHistory& h) {
    const SphereWorld& a = sph[p.a];
    const SphereWorld& b = sph[p.b];
    const Vec3 d(a.x - b.x, a.y - b.y, a.z - b.z);
    const double rs = a.r + b.r;
    if (d.squaredNorm() >= rs * rs) return;
    const Vec3 f = h.f_n * d.normalized() + h.ft;
    sum -= f * (pd_.pos[p.body_b] - pd_.pos[p.body_a]).transpose();
  });
  nl_.ForEachWallPair([&](const WallPair& p, const ContactHistory& h) {
    const SphereWorld& s = sph[p.sphere];
    const Vec3 x(s.x, s.y, s.z);
    const Wall& w = walls_[p.wall];
    const double dist = w.Distance(x);
    if (dist >= s.r) return;
    const double delta = s.r - dist;
    const Vec3 c = x - w.normal * (s.r - 0.5 * delta);
    const Vec3 f = h.f_n * w.normal + h.ft;
    sum -= f * (c - pd_.pos[p.body]).transpose();
  });
  return 0.5 * (sum + sum.transpose());
}

size_t Simulation::MemoryBytes() const {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return pd_.MemoryBytes() + nl_.MemoryBytes() + cap(walls_) + forces_.MemoryBytes();
}

}  // namespace triax::dem

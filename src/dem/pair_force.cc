#include "dem/pair_force.h"

#include <algorithm>
#include <cmath>

namespace triax::dem {

void PairForce::SetUp(int threads, int bodies, int walls) {
  members_.assign(threads, Member{});
  for (size_t t = 0; t < members_.size(); ++t) {
    Member& a = members_[t];
    a.block = std::make_shared<PairBlock>();
    if (t > 0) {  // member 0 sums into pd.force / pd.torque
      a.force.assign(bodies, Vec3::Zero());
      a.torque.assign(bodies, Vec3::Zero());
    }
    a.wall_force.assign(walls, Vec3::Zero());
    a.wall_stiffness.assign(walls, 0.0);
    a.wall_contacts.assign(walls, 0);
  }
}

void PairForce::Compute(const ContactModel& model, ParticleData& pd, NeighborList& nl,
                        std::vector<Wall>& walls, ThreadTeam& team, double dt,
                        GeometryPrecision precision, bool reduce) {
  std::visit([&](const auto& m) { ComputeWith(m, pd, nl, walls, team, dt, precision); }, model);
  const int threads = static_cast<int>(members_.size());
  if (threads > 1 && reduce) {
    const int n = pd.num_bodies();
    team.Run([&](int member) {
      int64_t b_begin = 0, b_end = 0;
      ThreadTeam::Range(n, member, threads, b_begin, b_end);
      Reduce(pd, b_begin, b_end);
    });
  }
  // The members' totals and wall sums, in member order.
  ForceTotals t;
  const int nw = static_cast<int>(walls.size());
  for (int w = 0; w < nw; ++w) {
    walls[w].force_n.setZero();
    walls[w].stiffness_n_per_m = 0.0;
    walls[w].contacts = 0;
  }
  for (const Member& a : members_) {
    t.e_damp_j += a.totals.e_damp_j;
    t.e_slip_j += a.totals.e_slip_j;
    t.e_elastic_j += a.totals.e_elastic_j;
    t.wall_power_w += a.totals.wall_power_w;
    t.max_overlap_ratio = std::max(t.max_overlap_ratio, a.totals.max_overlap_ratio);
    t.through_wall = t.through_wall || a.totals.through_wall;
    for (int w = 0; w < nw; ++w) {
      walls[w].force_n += a.wall_force[w];
      walls[w].stiffness_n_per_m += a.wall_stiffness[w];
      walls[w].contacts += a.wall_contacts[w];
    }
  }
  totals_ = t;
}

void PairForce::Reduce(ParticleData& pd, int64_t b_begin, int64_t b_end) const {
  const int threads = static_cast<int>(members_.size());
  if (threads == 1) return;
  for (int64_t b = b_begin; b < b_end; ++b) {
    Vec3 fs = pd.force[b], ts = pd.torque[b];
    for (int t = 1; t < threads; ++t) {
      fs += members_[t].force[b];
      ts += members_[t].torque[b];
    }
    pd.force[b] = fs;
    pd.torque[b] = ts;
  }
}

template <typename M>
void PairForce::ComputeWith(const M& model, ParticleData& pd, NeighborList& nl,
                            std::vector<Wall>& walls, ThreadTeam& team, double dt,
                            GeometryPrecision precision) {
  const int threads = static_cast<int>(members_.size());
  const int n = pd.num_bodies();
  const SphereWorld* sph = pd.sph.data();
  const Vec3* pos = pd.pos.data();
  const Vec3* vel = pd.vel.data();
  const Vec3* angvel = pd.angvel.data();
  const Vec3* vel_now = pd.vel_now.data();
  const Vec3* angvel_now = pd.angvel_now.data();
  const double* tan_phi_pp = pd.tan_phi_pp.data();
  const double* tan_phi_pw = pd.tan_phi_pw.data();
  const Wall* wall = walls.data();
  // The near list's own copies, in its order (neighbor_list.h): the loop reads them in sequence.
  const NeighborList::LoopView view = nl.loop_view();
  const SpherePair* npairs = view.pairs;
  ContactHistory* nhist = view.history;
  const WallPair* wpairs = view.wall_pairs;
  ContactHistory* whist = view.wall_history;
  const int64_t nwp = view.num_wall_pairs;
  const bool float_geometry = precision == GeometryPrecision::kFloat;
  // The pointers by value: one load from the closure instead of two when the compiler reloads.
  team.Run([&, sph, pos, vel, angvel, vel_now, angvel_now, tan_phi_pp, tan_phi_pw, npairs, nhist,
            wpairs, whist, wall](int member) {
    Member& acc = members_[member];
    // Member 0 sums straight into the bodies' arrays, the others into their own buffers,
    // added to it in member order (the same sums as adding all buffers in that order).
    Vec3* f = member == 0 ? pd.force.data() : acc.force.data();
    Vec3* tq = member == 0 ? pd.torque.data() : acc.torque.data();
    std::fill(f, f + n, Vec3::Zero());
    std::fill(tq, tq + n, Vec3::Zero());
    std::fill(acc.wall_force.begin(), acc.wall_force.end(), Vec3::Zero());
    std::fill(acc.wall_stiffness.begin(), acc.wall_stiffness.end(), 0.0);
    std::fill(acc.wall_contacts.begin(), acc.wall_contacts.end(), 0);
    double e_damp = 0, e_slip = 0, e_el = 0, wall_power = 0, max_ratio = 0;
    bool through = false;
    int64_t q_begin = 0, q_end = 0;
    nl.NearShare(member, threads, q_begin, q_end);
    // Sphere pairs in blocks of 16 (16 and 8 lanes were faster than 64 on the bench: the block
    // stays in L1): A. gather the touching ones, B. compute, C. scatter in pair order.
    PairBlock& blk = *acc.block;
    int64_t lane_pair[PairBlock::kLanes];
    for (int64_t q = q_begin; q < q_end;) {
      // A1. The touching pairs (one that stopped touching has its history cleared). A
      // branch-free selection, an activity byte per pair (to skip reading the history of
      // pairs apart) and a packed per-body copy of the kinematics (one gather per body) were
      // each measured slower on the bench (docs/results.md).
      int m = 0;
      for (; q < q_end && m < PairBlock::kLanes; ++q) {
        const SpherePair& p = npairs[q];
        const SphereWorld& sa = sph[p.a];
        const SphereWorld& sb = sph[p.b];
        const double dx = sa.x - sb.x, dy = sa.y - sb.y, dz = sa.z - sb.z;
        const double rsum = sa.r + sb.r;
        const double d2 = (dx * dx + dy * dy) + dz * dz;
        if (d2 >= rsum * rsum) {
          nhist[q].ClearForces();
          continue;
        }
        blk.dx[m] = dx;
        blk.dy[m] = dy;
        blk.dz[m] = dz;
        blk.d2[m] = d2;
        blk.rsum[m] = rsum;
        blk.bx[m] = sb.x;
        blk.by[m] = sb.y;
        blk.bz[m] = sb.z;
        blk.br[m] = sb.r;
        blk.ar[m] = sa.r;
        lane_pair[m++] = q;
      }
      // A2. Gather the bodies' state and the histories of the touching lanes.
      for (int k = 0; k < m; ++k) {
        const int64_t pq = lane_pair[k];
        const SpherePair& p = npairs[pq];
        const ContactHistory& h = nhist[pq];
        const int A = p.body_a, B = p.body_b;
        blk.pax[k] = pos[A].x();
        blk.pay[k] = pos[A].y();
        blk.paz[k] = pos[A].z();
        blk.pbx[k] = pos[B].x();
        blk.pby[k] = pos[B].y();
        blk.pbz[k] = pos[B].z();
        blk.vax[k] = vel[A].x();
        blk.vay[k] = vel[A].y();
        blk.vaz[k] = vel[A].z();
        blk.vbx[k] = vel[B].x();
        blk.vby[k] = vel[B].y();
        blk.vbz[k] = vel[B].z();
        blk.wax[k] = angvel[A].x();
        blk.way[k] = angvel[A].y();
        blk.waz[k] = angvel[A].z();
        blk.wbx[k] = angvel[B].x();
        blk.wby[k] = angvel[B].y();
        blk.wbz[k] = angvel[B].z();
        blk.nvax[k] = vel_now[A].x();
        blk.nvay[k] = vel_now[A].y();
        blk.nvaz[k] = vel_now[A].z();
        blk.nvbx[k] = vel_now[B].x();
        blk.nvby[k] = vel_now[B].y();
        blk.nvbz[k] = vel_now[B].z();
        blk.nwax[k] = angvel_now[A].x();
        blk.nway[k] = angvel_now[A].y();
        blk.nwaz[k] = angvel_now[A].z();
        blk.nwbx[k] = angvel_now[B].x();
        blk.nwby[k] = angvel_now[B].y();
        blk.nwbz[k] = angvel_now[B].z();
        blk.tan_phi[k] = std::min(tan_phi_pp[A], tan_phi_pp[B]);
        blk.c[k] = h.c;
        blk.fn[k] = h.f_n;
        blk.ftx[k] = h.ft.x();
        blk.fty[k] = h.ft.y();
        blk.ftz[k] = h.ft.z();
      }
      if (m == 0) continue;
      // B. Compute.
      if (float_geometry)
        ContactGeometryKernelFloat(blk, m);
      else
        ContactGeometryKernel(blk, m);
      model.EvaluateBlock(blk, m, ContactType::kParticleParticle, dt);
      TorqueKernel(blk, m);
      // C. Scatter.
      for (int k = 0; k < m; ++k) {
        const int64_t pq = lane_pair[k];
        ContactHistory& h = nhist[pq];
        h.f_n = blk.fn[k];
        h.ft = Vec3(blk.ftx[k], blk.fty[k], blk.ftz[k]);
        const int A = npairs[pq].body_a, B = npairs[pq].body_b;
        const Vec3 force(blk.fx[k], blk.fy[k], blk.fz[k]);
        f[A] += force;
        tq[A] += Vec3(blk.tax[k], blk.tay[k], blk.taz[k]);
        f[B] -= force;
        tq[B] -= Vec3(blk.tbx[k], blk.tby[k], blk.tbz[k]);
        e_damp += blk.e_damp[k];
        e_slip += blk.e_slip[k];
        e_el += blk.e_el[k];
        max_ratio = std::max(max_ratio, blk.overlap_ratio[k]);
      }
    }
    // Sphere-wall pairs, through the same law in blocks: A. the touching ones with their
    // geometry (a plane: no kernel of its own), B. the law and the torque, C. scatter in
    // list order, with the walls' force, one-step stiffness and contact count.
    int64_t w_begin = 0, w_end = 0;
    ThreadTeam::Range(nwp, member, threads, w_begin, w_end);
    int64_t lane_wall[PairBlock::kLanes];
    for (int64_t i = w_begin; i < w_end;) {
      int m = 0;
      for (; i < w_end && m < PairBlock::kLanes; ++i) {
        const WallPair& p = wpairs[i];
        const Wall& w = wall[p.wall];
        const SphereWorld& s = sph[p.sphere];
        const Vec3 x(s.x, s.y, s.z);
        const double dist = w.Distance(x);
        const double delta = s.r - dist;
        ContactHistory& h = whist[i];
        if (delta <= 0.0) {
          h.ft.setZero();
          h.f_n = 0.0;
          continue;
        }
        if (dist < 0.0) through = true;
        const Vec3& nrm = w.normal;
        const Vec3 c = x - nrm * (s.r - 0.5 * delta);
        const int A = p.body;
        const Vec3 arm_a = c - pos[A];
        const Vec3 v_rel = vel[A] + angvel[A].cross(arm_a) - w.velocity_m_s;
        blk.nx[m] = nrm.x();
        blk.ny[m] = nrm.y();
        blk.nz[m] = nrm.z();
        blk.delta[m] = delta;
        blk.ar[m] = s.r;  // R* of a sphere on a plane
        blk.overlap_ratio[m] = delta / s.r;
        blk.aax[m] = arm_a.x();
        blk.aay[m] = arm_a.y();
        blk.aaz[m] = arm_a.z();
        blk.vrx[m] = v_rel.x();
        blk.vry[m] = v_rel.y();
        blk.vrz[m] = v_rel.z();
        blk.vn_now[m] = (vel_now[A] + angvel_now[A].cross(arm_a) - w.velocity_m_s).dot(nrm);
        blk.spin_n[m] = 0.5 * angvel[A].dot(nrm);
        blk.tan_phi[m] = tan_phi_pw[A];
        blk.c[m] = h.c;
        blk.fn[m] = h.f_n;
        blk.ftx[m] = h.ft.x();
        blk.fty[m] = h.ft.y();
        blk.ftz[m] = h.ft.z();
        lane_wall[m++] = i;
      }
      if (m == 0) continue;
      model.EvaluateBlock(blk, m, ContactType::kParticleWall, dt);
      TorqueKernel(blk, m);
      for (int k = 0; k < m; ++k) {
        const int64_t wi = lane_wall[k];
        const WallPair& p = wpairs[wi];
        ContactHistory& h = whist[wi];
        h.f_n = blk.fn[k];
        h.ft = Vec3(blk.ftx[k], blk.fty[k], blk.ftz[k]);
        const int A = p.body;
        const Vec3 force(blk.fx[k], blk.fy[k], blk.fz[k]);
        f[A] += force;
        tq[A] += Vec3(blk.tax[k], blk.tay[k], blk.taz[k]);
        acc.wall_force[p.wall] -= force;
        // The wall's one-step force response to its own displacement (the model's k + c/dt;
        // the onset correction of the first step is left out).
        acc.wall_stiffness[p.wall] += blk.k1[k];
        acc.wall_contacts[p.wall] += 1;
        wall_power += force.dot(wall[p.wall].velocity_m_s);
        e_damp += blk.e_damp[k];
        e_slip += blk.e_slip[k];
        e_el += blk.e_el[k];
        max_ratio = std::max(max_ratio, blk.overlap_ratio[k]);
      }
    }
    acc.totals.e_damp_j = e_damp;
    acc.totals.e_slip_j = e_slip;
    acc.totals.e_elastic_j = e_el;
    acc.totals.wall_power_w = wall_power;
    acc.totals.max_overlap_ratio = max_ratio;
    acc.totals.through_wall = through;
  });
}

size_t PairForce::MemoryBytes() const {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  size_t bytes = 0;
  for (const Member& a : members_)
    bytes += cap(a.force) + cap(a.torque) + cap(a.wall_force) + (a.block ? sizeof(PairBlock) : 0);
  return bytes;
}

}  // namespace triax::dem

#include "dem/integrator.h"

#include <cmath>

namespace triax::dem {
namespace {

// exp of a rotation vector theta [rad] as a unit quaternion.
Quat RotationQuat(const Vec3& theta) {
  const double angle = theta.norm();
  if (angle < 1e-14)
    return Quat(1.0, 0.5 * theta.x(), 0.5 * theta.y(), 0.5 * theta.z()).normalized();
  const double s = std::sin(0.5 * angle) / angle;
  return Quat(std::cos(0.5 * angle), s * theta.x(), s * theta.y(), s * theta.z());
}

}  // namespace

void IntegrateFirstHalf(ParticleData& pd, int b_begin, int b_end, double dt,
                        const std::vector<Vec3>& ref, double& max_disp2, const Vec3* near_ref,
                        double* max_near2) {
  const double half = 0.5 * dt;
  // Raw pointers: through the vectors, every store would make the compiler reload each
  // vector's data pointer (the same arithmetic either way).
  Vec3* vel = pd.vel.data();
  Vec3* angmom = pd.angmom.data();
  Vec3* pos = pd.pos.data();
  Vec3* angvel = pd.angvel.data();
  Vec3* vel_now = pd.vel_now.data();
  Vec3* angvel_now = pd.angvel_now.data();
  Quat* ori = pd.ori.data();
  const Vec3* force = pd.force.data();
  const Vec3* torque = pd.torque.data();
  const double* inv_mass = pd.inv_mass.data();
  const Vec3* inv_inertia = pd.inv_inertia.data();
  const auto* isotropic = pd.isotropic.data();
  for (int b = b_begin; b < b_end; ++b) {
    const Vec3 f = force[b], t = torque[b];
    const double im = inv_mass[b];
    const Vec3 ii = inv_inertia[b];
    vel[b] += f * (im * half);
    angmom[b] += t * half;
    pos[b] += vel[b] * dt;
    if (isotropic[b]) {
      angvel[b] = angmom[b] * ii.x();
      ori[b] = (RotationQuat(angvel[b] * dt) * ori[b]).normalized();
    } else {
      const Vec3 w0 = BodyOmegaFromL(ori[b], ii, angmom[b]);
      const Quat q_mid = (RotationQuat(w0 * half) * ori[b]).normalized();
      const Vec3 w_mid = BodyOmegaFromL(q_mid, ii, angmom[b]);
      ori[b] = (RotationQuat(w_mid * dt) * ori[b]).normalized();
      angvel[b] = BodyOmegaFromL(ori[b], ii, angmom[b]);
    }
    // Velocities predicted at t_{n+1} for the dashpots (contact_law.h).
    vel_now[b] = vel[b] + f * (im * half);
    const Vec3 l_now = angmom[b] + t * half;
    angvel_now[b] = isotropic[b] ? Vec3(l_now * ii.x()) : BodyOmegaFromL(ori[b], ii, l_now);
  }
  pd.UpdateSpheres(b_begin, b_end, ref, max_disp2, near_ref, max_near2);
}

bool IntegrateSecondHalf(ParticleData& pd, int b_begin, int b_end, double dt) {
  const double half = 0.5 * dt;
  Vec3* vel = pd.vel.data();
  Vec3* angmom = pd.angmom.data();
  const Vec3* pos = pd.pos.data();
  const Vec3* force = pd.force.data();
  const Vec3* torque = pd.torque.data();
  const double* inv_mass = pd.inv_mass.data();
  bool ok = true;
  for (int b = b_begin; b < b_end; ++b) {
    vel[b] += force[b] * (inv_mass[b] * half);
    angmom[b] += torque[b] * half;
    pd.UpdateOmega(b);
    const double probe = pos[b].sum() + vel[b].sum() + angmom[b].sum();
    ok = ok && std::isfinite(probe);
  }
  return ok;
}

}  // namespace triax::dem

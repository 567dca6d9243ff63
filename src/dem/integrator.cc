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

Vec3 OmegaFromL(const Quat& q, const Vec3& inv_i, const Vec3& l) {
  const Mat3 r = q.toRotationMatrix();
  return r * inv_i.cwiseProduct(r.transpose() * l);
}

}  // namespace

void IntegrateFirstHalf(ParticleData& pd, int b_begin, int b_end, double dt,
                        const std::vector<Vec3>& ref, double& max_disp2, const Vec3* near_ref,
                        double* max_near2) {
  const double half = 0.5 * dt;
  for (int b = b_begin; b < b_end; ++b) {
    pd.vel[b] += pd.force[b] * (pd.inv_mass[b] * half);
    pd.angmom[b] += pd.torque[b] * half;
    pd.pos[b] += pd.vel[b] * dt;
    if (pd.isotropic[b]) {
      pd.angvel[b] = pd.angmom[b] * pd.inv_inertia[b].x();
      pd.ori[b] = (RotationQuat(pd.angvel[b] * dt) * pd.ori[b]).normalized();
    } else {
      const Vec3 w0 = OmegaFromL(pd.ori[b], pd.inv_inertia[b], pd.angmom[b]);
      const Quat q_mid = (RotationQuat(w0 * half) * pd.ori[b]).normalized();
      const Vec3 w_mid = OmegaFromL(q_mid, pd.inv_inertia[b], pd.angmom[b]);
      pd.ori[b] = (RotationQuat(w_mid * dt) * pd.ori[b]).normalized();
      pd.angvel[b] = OmegaFromL(pd.ori[b], pd.inv_inertia[b], pd.angmom[b]);
    }
    // Velocities predicted at t_{n+1} for the dashpots (contact_law.h).
    pd.vel_now[b] = pd.vel[b] + pd.force[b] * (pd.inv_mass[b] * half);
    const Vec3 l_now = pd.angmom[b] + pd.torque[b] * half;
    pd.angvel_now[b] = pd.isotropic[b] ? Vec3(l_now * pd.inv_inertia[b].x())
                                       : OmegaFromL(pd.ori[b], pd.inv_inertia[b], l_now);
    pd.UpdateSpheres(b, b + 1, ref, max_disp2, near_ref, max_near2);
  }
}

bool IntegrateSecondHalf(ParticleData& pd, int b_begin, int b_end, double dt) {
  const double half = 0.5 * dt;
  bool ok = true;
  for (int b = b_begin; b < b_end; ++b) {
    pd.vel[b] += pd.force[b] * (pd.inv_mass[b] * half);
    pd.angmom[b] += pd.torque[b] * half;
    pd.UpdateOmega(b);
    const double probe = pd.pos[b].sum() + pd.vel[b].sum() + pd.angmom[b].sum();
    ok = ok && std::isfinite(probe);
  }
  return ok;
}

}  // namespace triax::dem

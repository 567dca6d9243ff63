#include "dem/pair_kernel.h"

#include <algorithm>
#include <cmath>

// Each kernel three times: AVX-512, AVX2 and the baseline, chosen by the loader (ifunc). All
// without FMA contraction (-ffp-contract=off for this library, src/CMakeLists.txt).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && \
    !defined(TRIAX_NO_TARGET_CLONES)
#define TRIAX_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define TRIAX_CLONES
#endif

namespace triax::dem {

TRIAX_CLONES void ContactGeometryKernel(PairBlock& b, int lanes) {
#pragma GCC ivdep
  for (int k = 0; k < lanes; ++k) {
    const double dist = std::sqrt(b.d2[k]);
    const double nx = b.dx[k] / dist, ny = b.dy[k] / dist, nz = b.dz[k] / dist;
    const double delta = b.rsum[k] - dist;
    const double s = b.br[k] - 0.5 * delta;
    const double cx = b.bx[k] + nx * s, cy = b.by[k] + ny * s, cz = b.bz[k] + nz * s;
    const double aax = cx - b.pax[k], aay = cy - b.pay[k], aaz = cz - b.paz[k];
    const double abx = cx - b.pbx[k], aby = cy - b.pby[k], abz = cz - b.pbz[k];
    // v_rel = v_A + w_A x arm_a - v_B - w_B x arm_b, left to right as Eigen evaluates it.
    b.vrx[k] = ((b.vax[k] + (b.way[k] * aaz - b.waz[k] * aay)) - b.vbx[k]) -
               (b.wby[k] * abz - b.wbz[k] * aby);
    b.vry[k] = ((b.vay[k] + (b.waz[k] * aax - b.wax[k] * aaz)) - b.vby[k]) -
               (b.wbz[k] * abx - b.wbx[k] * abz);
    b.vrz[k] = ((b.vaz[k] + (b.wax[k] * aay - b.way[k] * aax)) - b.vbz[k]) -
               (b.wbx[k] * aby - b.wby[k] * abx);
    const double ux = ((b.nvax[k] + (b.nway[k] * aaz - b.nwaz[k] * aay)) - b.nvbx[k]) -
                      (b.nwby[k] * abz - b.nwbz[k] * aby);
    const double uy = ((b.nvay[k] + (b.nwaz[k] * aax - b.nwax[k] * aaz)) - b.nvby[k]) -
                      (b.nwbz[k] * abx - b.nwbx[k] * abz);
    const double uz = ((b.nvaz[k] + (b.nwax[k] * aay - b.nway[k] * aax)) - b.nvbz[k]) -
                      (b.nwbx[k] * aby - b.nwby[k] * abx);
    b.vn_now[k] = (ux * nx + uy * ny) + uz * nz;
    const double sx = b.wax[k] + b.wbx[k], sy = b.way[k] + b.wby[k], sz = b.waz[k] + b.wbz[k];
    b.spin_n[k] = 0.5 * ((sx * nx + sy * ny) + sz * nz);
    b.nx[k] = nx;
    b.ny[k] = ny;
    b.nz[k] = nz;
    b.delta[k] = delta;
    b.overlap_ratio[k] = delta / std::min(b.ar[k], b.br[k]);
    b.aax[k] = aax;
    b.aay[k] = aay;
    b.aaz[k] = aaz;
    b.abx[k] = abx;
    b.aby[k] = aby;
    b.abz[k] = abz;
  }
}

TRIAX_CLONES void ContactGeometryKernelFloat(PairBlock& b, int lanes) {
  using F = float;
#pragma GCC ivdep
  for (int k = 0; k < lanes; ++k) {
    const F dist = std::sqrt(static_cast<F>(b.d2[k]));
    const F nx = static_cast<F>(b.dx[k]) / dist, ny = static_cast<F>(b.dy[k]) / dist,
            nz = static_cast<F>(b.dz[k]) / dist;
    const F delta = static_cast<F>(b.rsum[k]) - dist;
    const F s = static_cast<F>(b.br[k]) - F(0.5) * delta;
    // The contact point relative to each body: (x_b - p_A) + n s and (x_b - p_B) + n s, the
    // differences taken in double.
    const F aax = static_cast<F>(b.bx[k] - b.pax[k]) + nx * s;
    const F aay = static_cast<F>(b.by[k] - b.pay[k]) + ny * s;
    const F aaz = static_cast<F>(b.bz[k] - b.paz[k]) + nz * s;
    const F abx = static_cast<F>(b.bx[k] - b.pbx[k]) + nx * s;
    const F aby = static_cast<F>(b.by[k] - b.pby[k]) + ny * s;
    const F abz = static_cast<F>(b.bz[k] - b.pbz[k]) + nz * s;
    const F wax = static_cast<F>(b.wax[k]), way = static_cast<F>(b.way[k]),
            waz = static_cast<F>(b.waz[k]);
    const F wbx = static_cast<F>(b.wbx[k]), wby = static_cast<F>(b.wby[k]),
            wbz = static_cast<F>(b.wbz[k]);
    const F nwax = static_cast<F>(b.nwax[k]), nway = static_cast<F>(b.nway[k]),
            nwaz = static_cast<F>(b.nwaz[k]);
    const F nwbx = static_cast<F>(b.nwbx[k]), nwby = static_cast<F>(b.nwby[k]),
            nwbz = static_cast<F>(b.nwbz[k]);
    // The translational parts as differences in double (v_A - v_B), then float.
    const F dvx = static_cast<F>(b.vax[k] - b.vbx[k]), dvy = static_cast<F>(b.vay[k] - b.vby[k]),
            dvz = static_cast<F>(b.vaz[k] - b.vbz[k]);
    const F dux = static_cast<F>(b.nvax[k] - b.nvbx[k]),
            duy = static_cast<F>(b.nvay[k] - b.nvby[k]),
            duz = static_cast<F>(b.nvaz[k] - b.nvbz[k]);
    b.vrx[k] = (dvx + (way * aaz - waz * aay)) - (wby * abz - wbz * aby);
    b.vry[k] = (dvy + (waz * aax - wax * aaz)) - (wbz * abx - wbx * abz);
    b.vrz[k] = (dvz + (wax * aay - way * aax)) - (wbx * aby - wby * abx);
    const F ux = (dux + (nway * aaz - nwaz * aay)) - (nwby * abz - nwbz * aby);
    const F uy = (duy + (nwaz * aax - nwax * aaz)) - (nwbz * abx - nwbx * abz);
    const F uz = (duz + (nwax * aay - nway * aax)) - (nwbx * aby - nwby * abx);
    b.vn_now[k] = (ux * nx + uy * ny) + uz * nz;
    const F sx = wax + wbx, sy = way + wby, sz = waz + wbz;
    b.spin_n[k] = F(0.5) * ((sx * nx + sy * ny) + sz * nz);
    b.nx[k] = nx;
    b.ny[k] = ny;
    b.nz[k] = nz;
    b.delta[k] = delta;
    b.overlap_ratio[k] = delta / std::min(static_cast<F>(b.ar[k]), static_cast<F>(b.br[k]));
    b.aax[k] = aax;
    b.aay[k] = aay;
    b.aaz[k] = aaz;
    b.abx[k] = abx;
    b.aby[k] = aby;
    b.abz[k] = abz;
  }
}

TRIAX_CLONES void LinearContactKernel(PairBlock& b, int lanes, double k_n, double k_t, double dt) {
  const double kdt = k_t * dt;
  const bool dt_pos = !(dt <= 0.0);
  const bool kt_pos = k_t > 0.0;
  // Masks combine with & (not &&): no branches, so the loop vectorizes.
#pragma GCC ivdep
  for (int k = 0; k < lanes; ++k) {
    const double nx = b.nx[k], ny = b.ny[k], nz = b.nz[k], delta = b.delta[k];
    const double vn_now = b.vn_now[k];
    const double ftx0 = b.ftx[k], fty0 = b.fty[k], ftz0 = b.ftz[k];
    // The dashpot's onset correction (simulation.cc, OnsetDampingScale).
    const bool fresh = !(b.fn[k] > 0.0) & dt_pos & !(vn_now >= 0.0) & (ftx0 == 0.0) &
                       (fty0 == 0.0) & (ftz0 == 0.0);
    const double tau = delta / -vn_now;
    const double tau_over_dt = tau / dt;  // all arithmetic unconditional, then selects
    const double onset = tau < dt ? 0.5 + tau_over_dt : 1.0;
    const double scale = fresh ? onset : 1.0;
    const double c_n = b.c[k] * scale;
    // contact_law.h, EvaluateLinearContact.
    const double vn = (b.vrx[k] * nx + b.vry[k] * ny) + b.vrz[k] * nz;
    const double delta_dot = -vn_now;
    const double f_elastic = k_n * delta;
    double f_n = f_elastic + c_n * delta_dot;
    f_n = f_n < 0.0 ? 0.0 : f_n;
    b.e_damp[k] = ((f_n - f_elastic) * delta_dot) * dt;
    const double tan_phi = b.tan_phi[k];
    // Turn the history into the tangent plane, keeping its magnitude.
    const double ft2_old = (ftx0 * ftx0 + fty0 * fty0) + ftz0 * ftz0;
    const double ndf = (nx * ftx0 + ny * fty0) + nz * ftz0;
    double tx = ftx0 - nx * ndf, ty = fty0 - ny * ndf, tz = ftz0 - nz * ndf;
    const double crx = ny * tz - nz * ty, cry = nz * tx - nx * tz, crz = nx * ty - ny * tx;
    const double sdt = b.spin_n[k] * dt;
    tx = tx + sdt * crx;
    ty = ty + sdt * cry;
    tz = tz + sdt * crz;
    const double t2 = (tx * tx + ty * ty) + tz * tz;
    const double rs = std::sqrt(ft2_old / t2);
    const bool turn = ft2_old > 0.0;
    const bool keep = t2 > 0.0;
    const double txr = tx * rs, tyr = ty * rs, tzr = tz * rs;
    const double rx = keep ? txr : 0.0, ry = keep ? tyr : 0.0, rz = keep ? tzr : 0.0;
    double fx1 = turn ? rx : ftx0;
    double fy1 = turn ? ry : fty0;
    double fz1 = turn ? rz : ftz0;
    // Increment and Coulomb cap.
    fx1 = fx1 - kdt * (b.vrx[k] - vn * nx);
    fy1 = fy1 - kdt * (b.vry[k] - vn * ny);
    fz1 = fz1 - kdt * (b.vrz[k] - vn * nz);
    const double ft_max = tan_phi * f_n;
    const double ft2 = (fx1 * fx1 + fy1 * fy1) + fz1 * fz1;
    const bool slip = ft2 > ft_max * ft_max;
    const double mag = std::sqrt(ft2);
    const double cap = ft_max / mag;
    const double slip_work = ((mag - ft_max) * ft_max) / k_t;
    const double e_slip = (slip & kt_pos) ? slip_work : 0.0;
    const double fxc = fx1 * cap, fyc = fy1 * cap, fzc = fz1 * cap;
    fx1 = slip ? fxc : fx1;
    fy1 = slip ? fyc : fy1;
    fz1 = slip ? fzc : fz1;
    const double sq = (fx1 * fx1 + fy1 * fy1) + fz1 * fz1;
    const double e_t_all = (0.5 * sq) / k_t;
    const double e_t = kt_pos ? e_t_all : 0.0;
    const double e_n = (0.5 * f_elastic) * delta;
    const bool frictionless = tan_phi == 0.0;
    b.ftx[k] = frictionless ? 0.0 : fx1;
    b.fty[k] = frictionless ? 0.0 : fy1;
    b.ftz[k] = frictionless ? 0.0 : fz1;
    const double fnx = f_n * nx, fny = f_n * ny, fnz = f_n * nz;
    const double fxt = fnx + fx1, fyt = fny + fy1, fzt = fnz + fz1, e_all = e_n + e_t;
    b.fx[k] = frictionless ? fnx : fxt;
    b.fy[k] = frictionless ? fny : fyt;
    b.fz[k] = frictionless ? fnz : fzt;
    b.e_slip[k] = frictionless ? 0.0 : e_slip;
    b.e_el[k] = frictionless ? e_n : e_all;
    b.fn[k] = f_n;
  }
}

TRIAX_CLONES void TorqueKernel(PairBlock& b, int lanes) {
#pragma GCC ivdep
  for (int k = 0; k < lanes; ++k) {
    const double fx = b.fx[k], fy = b.fy[k], fz = b.fz[k];
    b.tax[k] = b.aay[k] * fz - b.aaz[k] * fy;
    b.tay[k] = b.aaz[k] * fx - b.aax[k] * fz;
    b.taz[k] = b.aax[k] * fy - b.aay[k] * fx;
    b.tbx[k] = b.aby[k] * fz - b.abz[k] * fy;
    b.tby[k] = b.abz[k] * fx - b.abx[k] * fz;
    b.tbz[k] = b.abx[k] * fy - b.aby[k] * fx;
  }
}

}  // namespace triax::dem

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

namespace {

// One law over the lanes of a block: the inline law of contact_law.h per lane, inlined into
// each clone below, so the loop vectorizes for the clone's instruction set.
template <bool kWalls, typename Law>
[[gnu::always_inline]] inline void RunLaw(const Law& law, PairBlock& b, int lanes, double dt) {
#pragma GCC ivdep
  for (int k = 0; k < lanes; ++k) {
    LawInput in;
    in.nx = b.nx[k];
    in.ny = b.ny[k];
    in.nz = b.nz[k];
    in.delta = b.delta[k];
    if constexpr (Law::kUsesRadius)
      in.r_eff = kWalls ? b.ar[k] : b.ar[k] * b.br[k] / b.rsum[k];
    else
      in.r_eff = 0.0;
    in.vrx = b.vrx[k];
    in.vry = b.vry[k];
    in.vrz = b.vrz[k];
    in.vn_now = b.vn_now[k];
    in.spin_n = b.spin_n[k];
    in.tan_phi = b.tan_phi[k];
    in.c = b.c[k];
    in.fn = b.fn[k];
    in.ftx = b.ftx[k];
    in.fty = b.fty[k];
    in.ftz = b.ftz[k];
    const LawOutput o = law.template Evaluate<kWalls>(in, dt);
    b.fx[k] = o.f.fx;
    b.fy[k] = o.f.fy;
    b.fz[k] = o.f.fz;
    b.ftx[k] = o.f.ftx;
    b.fty[k] = o.f.fty;
    b.ftz[k] = o.f.ftz;
    b.e_slip[k] = o.f.e_slip;
    b.e_el[k] = o.f.e_elastic;
    b.e_damp[k] = o.e_damp;
    b.fn[k] = o.f_n;
    if constexpr (kWalls) b.k1[k] = o.stiffness;
  }
}

}  // namespace

TRIAX_CLONES void LawKernel(const LinearLaw& law, PairBlock& b, int lanes, double dt,
                            LaneKind kind) {
  if (kind == LaneKind::kWalls)
    RunLaw<true>(law, b, lanes, dt);
  else
    RunLaw<false>(law, b, lanes, dt);
}

TRIAX_CLONES void LawKernel(const HertzLaw& law, PairBlock& b, int lanes, double dt,
                            LaneKind kind) {
  if (kind == LaneKind::kWalls)
    RunLaw<true>(law, b, lanes, dt);
  else
    RunLaw<false>(law, b, lanes, dt);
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

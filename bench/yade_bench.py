# YADE peer benchmark for triax: the same dense packing of tetrahedral clumps, timed in YADE.
#
#   yade -n -x bench/yade_bench.py PACKING STEPS [--warmup W] [--sphere-mass] [--verlet V]
#   yade -j2 -n -x bench/yade_bench.py PACKING STEPS          # 2 OpenMP threads
#   yade -n -x bench/yade_bench.py --collide [--law force|overlap] [--sphere-mass] [--en E]
#                                            [--speed V] [--dt DT]
#
# PACKING is the text written by `triax lab bench --export FILE` (comment lines start with '#':
# a header with N, density and dt; clump mass and inertia; then 3 lines "lo hi" of the box per
# axis; then one line per member sphere "clump_id x y z r"). Prints one JSON line.
#
# Contact law: ViscElMat + Ip2_ViscElMat_ViscElMat_ViscElPhys + Law2_ScGeom_ViscElPhys_Basic.
# The Ip2 combines the two materials' stiffnesses in series (k = k1 k2 / (k1 + k2)), takes
# kn_i = 2 young_i R (R the sphere radius, also for a wall) and ks_i = poisson_i kn_i, the mean
# of the two e_n, the smaller friction angle, and the damping c_n from e_n by YADE's own
# force-ended (Schwager & Poeschel) Newton solve, with m* = m1 m2 / (m1 + m2) of the two
# *interacting bodies*, i.e. the member spheres of clumps (a massless wall counts as the
# sphere's own mass). So the material values below are chosen to give the SPEC's contact
# values exactly: particle-particle K_n = 58250 N/m, K_t/K_n = 0.37, phi = 36 deg, e_n = 0.79;
# particle-wall K_n = 77666 N/m, K_t/K_n = 0.37, phi = 0, e_n = 0.76. By default the member
# spheres carry the whole clump's mass and the walls a huge mass, so m* is the SPEC's (whole
# clumps; wall infinite); --sphere-mass keeps YADE's member-sphere masses instead (walls
# massless, as utils.wall makes them).
import json
import math
import sys
import time

from yade import O, utils
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Wall_Aabb,
                          InteractionLoop, Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom,
                          Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic,
                          NewtonIntegrator, ViscElMat)
from yade.minieigenHP import Vector3, Quaternion
import yade

KN_PP, KN_PW = 58250.0, 77666.0      # contact stiffnesses [N/m]
KT_RATIO = 0.37
PHI_PP_DEG, PHI_PW_DEG = 36.0, 0.0
EN_PP, EN_PW = 0.79, 0.76
WALL_MASS = 1e6                      # "infinite" wall mass [kg] for the whole-clump m*


def parse_args(argv):
    opts = {"warmup": 50, "sphere_mass": False, "verlet": None, "collide": False, "law": "force",
            "en": EN_PP, "speed": 0.5, "dt": 1e-7}
    pos = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--warmup":
            opts["warmup"] = int(argv[i + 1]); i += 1
        elif a == "--sphere-mass":
            opts["sphere_mass"] = True
        elif a == "--verlet":
            opts["verlet"] = float(argv[i + 1]); i += 1
        elif a == "--collide":
            opts["collide"] = True
        elif a == "--law":
            opts["law"] = argv[i + 1]; i += 1
        elif a == "--en":
            opts["en"] = float(argv[i + 1]); i += 1
        elif a == "--speed":
            opts["speed"] = float(argv[i + 1]); i += 1
        elif a == "--dt":
            opts["dt"] = float(argv[i + 1]); i += 1
        else:
            pos.append(a)
        i += 1
    return opts, pos


def script_args():
    # yade -x script.py a b: sys.argv is [script.py, a, b] (some versions leave yade's own
    # options in front); keep what follows this script's name.
    argv = list(sys.argv)
    for k, a in enumerate(argv):
        if a.endswith("yade_bench.py"):
            return argv[k + 1:]
    return argv[1:]


def series_partner(k_total, k_one):
    """k2 such that k_one k2 / (k_one + k2) = k_total."""
    return 1.0 / (1.0 / k_total - 1.0 / k_one)


def materials(radius, density, en_pp=EN_PP, en_pw=EN_PW):
    kn_p = 2.0 * KN_PP                      # per-body stiffness: two in series give KN_PP
    kn_w = series_partner(KN_PW, kn_p)      # wall body stiffness: in series with kn_p gives KN_PW
    part = ViscElMat(young=kn_p / (2.0 * radius), poisson=KT_RATIO, en=en_pp, et=1.0,
                     frictionAngle=math.radians(PHI_PP_DEG), density=density, label="particle")
    wall = ViscElMat(young=kn_w / (2.0 * radius), poisson=KT_RATIO, en=2.0 * en_pw - en_pp, et=1.0,
                     frictionAngle=math.radians(PHI_PW_DEG), density=density, label="wall")
    return O.materials.append(part), O.materials.append(wall)


def engines(verlet):
    collider = InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()])
    if verlet is not None:
        collider.verletDist = verlet
    O.engines = [
        ForceResetter(),
        collider,
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                        [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                        [Law2_ScGeom_ViscElPhys_Basic()]),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
    ]


def add_clump(spheres_xyz, radius, mat, mass, inertia, sphere_mass):
    members = [utils.sphere(c, radius, material=mat) for c in spheres_xyz]
    cid, mids = O.bodies.appendClumped(members)
    b = O.bodies[cid]
    b.state.mass = mass
    b.state.inertia = Vector3(inertia, inertia, inertia)
    if not sphere_mass:
        for m in mids:
            O.bodies[m].state.mass = mass   # used only by the Ip2's m*; dynamics use the clump's
    return cid, mids


def version():
    for getter in (lambda: yade.config.version, lambda: yade.version, lambda: yade.config.revision):
        try:
            v = getter()
            if v:
                return str(v)
        except Exception:
            pass
    return "unknown"


def threads():
    try:
        return int(O.numThreads)
    except Exception:
        import os
        return int(os.environ.get("OMP_NUM_THREADS", "1"))


def read_packing(path):
    header = {}
    box = []
    spheres = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            if line.startswith("#"):
                w = line.replace(",", " ").split()
                if "clumps" in w:
                    header["clumps"] = int(w[w.index("clumps") - 1])
                    header["density"] = float(w[w.index("density") + 1])
                    header["dt"] = float(w[w.index("dt") + 1])
                if "mass" in w and "inertia" in w:
                    header["mass"] = float(w[w.index("mass") + 1])
                    header["inertia"] = float(w[w.index("inertia") + 1])
                continue
            v = line.split()
            if len(v) == 2 and len(box) < 3 and not spheres:
                box.append((float(v[0]), float(v[1])))
            elif len(v) == 5:
                spheres.append((int(v[0]), float(v[1]), float(v[2]), float(v[3]), float(v[4])))
    return header, box, spheres


def wall_report(walls, box):
    out = {}
    names = ["x-", "x+", "y-", "y+", "z-", "z+"]
    lengths = [hi - lo for lo, hi in box]
    for k, wid in enumerate(walls):
        ax = k // 2
        area = lengths[(ax + 1) % 3] * lengths[(ax + 2) % 3]
        f = abs(O.forces.f(wid)[ax])
        out[names[k]] = {"force_n": round(f, 3), "stress_pa": round(f / area, 1)}
    return out


def contact_stats():
    ss = sw = 0
    max_pen = 0.0
    for i in O.interactions:
        if not i.isReal:
            continue
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        if b1.isClumpMember and b2.isClumpMember:
            ss += 1
        else:
            sw += 1
        max_pen = max(max_pen, i.geom.penetrationDepth)
    return ss, sw, max_pen


def phys_sample():
    """kn, ks/kn, cn, tan(phi) of one particle-particle and one particle-wall contact."""
    out = {}
    for i in O.interactions:
        if not i.isReal:
            continue
        key = "pp" if O.bodies[i.id1].isClumpMember and O.bodies[i.id2].isClumpMember else "pw"
        if key not in out:
            p = i.phys
            out[key] = {"kn": round(p.kn, 3), "ks_over_kn": round(p.ks / p.kn, 4),
                        "cn": p.cn, "tan_phi": round(p.tangensOfFrictionAngle, 4)}
        if len(out) == 2:
            break
    return out


def bench(opts, pos):
    if len(pos) < 2:
        print("usage: yade -n -x bench/yade_bench.py PACKING STEPS [--warmup W] [--sphere-mass]",
              file=sys.stderr)
        sys.exit(2)
    path, steps = pos[0], int(pos[1])
    header, box, spheres = read_packing(path)
    radius = spheres[0][4]
    pmat, wmat = materials(radius, header["density"])
    engines(opts["verlet"])
    # Six walls at the box planes; each sees particles on the inside only.
    walls = []
    for ax in range(3):
        lo, hi = box[ax]
        for pos_w, sense in ((lo, 1), (hi, -1)):
            w = utils.wall(pos_w, axis=ax, sense=sense, material=wmat)
            if not opts["sphere_mass"]:
                w.state.mass = WALL_MASS
            walls.append(O.bodies.append(w))
    by_clump = {}
    for cid, x, y, z, r in spheres:
        by_clump.setdefault(cid, []).append(Vector3(x, y, z))
    t_build = time.time()
    for cid in sorted(by_clump):
        add_clump(by_clump[cid], radius, pmat, header["mass"], header["inertia"], opts["sphere_mass"])
    build_s = time.time() - t_build
    O.dt = header["dt"]
    O.run(opts["warmup"], True)
    ss, sw, max_pen = contact_stats()
    walls_after_warmup = wall_report(walls, box)
    uf_warm = utils.unbalancedForce()
    t0 = time.time()
    O.run(steps, True)
    wall_s = time.time() - t0
    ss2, sw2, max_pen2 = contact_stats()
    walls_end = wall_report(walls, box)
    mean_stress = sum(v["stress_pa"] for v in walls_end.values()) / 6.0
    n_sph = len(spheres)
    # Kinetic energy per clump vs the elastic energy scale: a sane packing stays near rest.
    vmax = max(O.bodies[b.id].state.vel.norm() for b in O.bodies if b.isClump)
    sane = 50e3 < mean_stress < 200e3 and max_pen2 < 0.2 * radius
    print(json.dumps({
        "peer": "yade", "version": version(), "threads": threads(),
        "clumps": len(by_clump), "spheres": n_sph, "steps": steps, "warmup_steps": opts["warmup"],
        "dt_s": O.dt, "wall_time_s": round(wall_s, 4),
        "sphere_steps_per_s": round(n_sph * steps / wall_s, 1),
        "time_per_step_s": wall_s / steps,
        "interactions": ss2 + sw2, "sphere_sphere_contacts": ss2, "sphere_wall_contacts": sw2,
        "contacts_per_sphere": round(2.0 * ss2 / n_sph, 4),
        "potential_interactions": len(O.interactions),
        "unbalanced_force": utils.unbalancedForce(), "unbalanced_force_after_warmup": uf_warm,
        "max_overlap_over_r": round(max_pen2 / radius, 5), "max_clump_speed_m_s": vmax,
        "walls_after_warmup": walls_after_warmup, "walls_end": walls_end,
        "mean_wall_stress_pa": round(mean_stress, 1), "sane": sane,
        "effective_mass": "sphere" if opts["sphere_mass"] else "clump",
        "contact_phys": phys_sample(), "build_s": round(build_s, 2)}), flush=True)
    if not sane:
        print("WARNING: packing not sane (mean wall stress %.0f Pa, max overlap/r %.3f)"
              % (mean_stress, max_pen2 / radius), file=sys.stderr)


def overlap_cn(en, m_eff, kn):
    ln = math.log(en)
    return -2.0 * ln * math.sqrt(m_eff * kn) / math.sqrt(math.pi ** 2 + ln ** 2)


def collide(opts):
    """Head-on collision of two tetrahedral clumps, vertex to vertex along x."""
    density, r_s = 1111.0, 3.101e-3
    mass, inertia = 3.6994355e-4, 2.86937189e-9          # union volume (triax lab clump)
    a = 5.0e-3 - r_s                                     # centre of mass to member-sphere centre
    s = a / math.sqrt(3.0)
    local = [Vector3(s, s, s), Vector3(s, -s, -s), Vector3(-s, s, -s), Vector3(-s, -s, s)]
    tip = Vector3(s, s, s).normalized()
    q = Quaternion()
    q.setFromTwoVectors(tip, Vector3(1, 0, 0))           # turn the tip to +x
    flip = Quaternion()
    flip.setFromTwoVectors(tip, Vector3(-1, 0, 0))       # and to -x for the other clump
    en = opts["en"]
    if opts["law"] == "overlap":
        # Explicit c_n from the closed (overlap-ended) form with the chosen m*; per-body values
        # are doubled so that two in series give the contact's.
        ms = 4.0 / 3.0 * math.pi * r_s ** 3 * density
        m_eff = 0.5 * (ms if opts["sphere_mass"] else mass)
        cn = overlap_cn(en, m_eff, KN_PP)
        mat = O.materials.append(ViscElMat(kn=2 * KN_PP, ks=2 * KT_RATIO * KN_PP, cn=2 * cn, cs=0.0,
                                           frictionAngle=math.radians(PHI_PP_DEG), density=density))
    else:
        mat = O.materials.append(ViscElMat(young=2 * KN_PP / (2 * r_s), poisson=KT_RATIO, en=en,
                                           et=1.0, frictionAngle=math.radians(PHI_PP_DEG),
                                           density=density))
    engines(None)
    gap = 0.05 * r_s
    reach = a + r_s
    v = opts["speed"]
    ids = []
    for sign, rot in ((-1, q), (1, flip)):
        c = Vector3(sign * (reach + 0.5 * gap), 0, 0)
        pts = [c + rot * p for p in local]
        cid, mids = add_clump(pts, r_s, mat, mass, inertia, opts["sphere_mass"])
        O.bodies[cid].state.vel = Vector3(-sign * 0.5 * v, 0, 0)
        ids.append(cid)
    O.dt = opts["dt"]
    A, B = O.bodies[ids[0]], O.bodies[ids[1]]
    v_before = A.state.vel[0] - B.state.vel[0]
    touched = False
    t_on = t_off = None
    max_pen = 0.0
    phys = None
    n_max = int(20 * gap / v / O.dt + 1e-3 / O.dt)
    for k in range(n_max):
        O.step()
        real = [i for i in O.interactions if i.isReal]
        pen = max([i.geom.penetrationDepth for i in real] + [0.0])
        f = sum(i.phys.normalForce.norm() for i in real)
        if f > 0 and not touched:
            touched, t_on = True, O.time
            phys = real[0].phys
        if touched:
            max_pen = max(max_pen, pen)
        if touched and f == 0.0:
            t_off = O.time
            break
    v_after = A.state.vel[0] - B.state.vel[0]
    ms = 4.0 / 3.0 * math.pi * r_s ** 3 * density
    print(json.dumps({
        "peer": "yade", "version": version(), "test": "collide clump-clump vertex to vertex",
        "law": "yade en->cn (force-ended Newton)" if opts["law"] == "force" else "explicit cn, overlap closed form",
        "effective_mass": "sphere" if opts["sphere_mass"] else "clump",
        "m_eff_used_for_cn_kg": 0.5 * (ms if opts["sphere_mass"] else mass),
        "en_target": en, "speed_m_s": v, "dt_s": O.dt,
        "en_measured": -v_after / v_before,
        "kn": phys.kn if phys else None, "cn": phys.cn if phys else None,
        "damping_ratio_dynamic": (phys.cn / (2 * math.sqrt(0.5 * mass * phys.kn))) if phys else None,
        "contact_time_s": (t_off - t_on) if t_off else None, "max_overlap_m": max_pen,
        "angvel_after": [O.bodies[i].state.angVel.norm() for i in ids]}), flush=True)


def main():
    opts, pos = parse_args(script_args())
    if opts["collide"]:
        collide(opts)
    else:
        bench(opts, pos)


main()

#!/usr/bin/python3
"""The study's campaign archives, read (bench/study.sh calls this; Debian's python3, no
third-party modules).

  study_catalog.py imports FILE...        the files to import into one database: one per
                                          campaign id (the one with most completed jobs)
  study_catalog.py groups FILE...         "GROUP JOB_ID" per line: the completed jobs of
                                          today's defaults, by analysis (s2, s1, speed-accuracy),
                                          a test run twice (same spec but for labels) once
  study_catalog.py costs FILE...          markdown: wall time and steps per P_c, per
                                          compaction default, per test and in total
  study_catalog.py status FILE...         what of the study has run and what is left

FILE is a campaign archive (`triax campaign export`, protobuf JSON `CampaignArchive`).

Today's defaults (since 2026-12-20): the compaction's steady-flow servo
(`compaction.servo_memory` 0.8, gain 1.0, cap 1 m/s, dead band on, the cloud unset so the
runner takes DefaultCloudFraction(N)) and the time-step factor 0.3. A spec resolved before
2026-12-20 has no `servo_memory` (the damped servo: gain 0.5, cap 0.5 m/s, cloud 0.2).
"""
import json
import os
import sys
from collections import OrderedDict, defaultdict

S2_PC = [400000, 200000, 100000, 40000, 10000, 2000, 250]
S2_PHI = 15  # phi_comp per P_c in the paper's S2


def load(path):
    with open(path) as f:
        a = json.load(f)
    a["_path"] = path
    return a


def state(job):
    return job["state"].replace("JOB_STATE_", "")


def compaction_default(spec):
    """'today' (the steady-flow servo of 2026-12-20 at its defaults), 'before 2026-12-20'
    (the damped servo, spec resolved before servo_memory existed) or 'changed'."""
    c = spec.get("compaction", {})
    if "servo_memory" not in c:
        return "before 2026-12-20"
    if (c.get("servo_memory") == 0.8 and c.get("servo_gain") == 1 and
            c.get("max_wall_speed_m_s") == 1 and c.get("servo_memory_dead_band") is True and
            "bounding_fraction" not in c):
        return "today"
    return "changed"


def protocol(spec):
    n = spec.get("numerics", {})
    sh = spec.get("shear", {})
    return {
        "n": spec.get("num_clumps"),
        "pc": spec.get("confining_pressure_pa"),
        "dtf": n.get("time_step_factor"),
        "in": sh.get("inertial_number"),
        "stop": sh.get("stop_strain"),
        "window": (round(sh.get("critical_strain_min", 0), 6), round(sh.get("critical_strain_max", 0), 6)),
        "target_e0": spec.get("compaction", {}).get("target_e0"),
        "precision": n.get("contact_precision", "DOUBLE"),
        "model": spec.get("material", {}).get("contact_model", "CONTACT_MODEL_UNSPECIFIED"),
        # anything beyond the study's fields (gravity, a size distribution, ...) is another scene
        "keys": set(spec.keys()),
    }


def physics_key(spec):
    """The spec without its labels: two jobs with equal keys are one computation."""
    s = json.loads(json.dumps(spec))
    for k in ("name", "priority", "campaign_id"):
        s.pop(k, None)
    s.get("numerics", {}).pop("threads", None)
    return json.dumps(s, sort_keys=True)


S2_KEYS = {"campaign_id", "compaction", "confining_pressure_pa", "limits", "material", "name",
           "num_clumps", "numerics", "priority", "sampling", "seed", "shear"}


def is_s2_protocol(p):
    return (p["keys"] <= S2_KEYS and p["n"] == 7500 and p["dtf"] == 0.3 and p["in"] == 0.0002 and p["stop"] == 0.8 and
            p["window"] == (0.6, 0.8) and p["target_e0"] is None and
            p["precision"] in ("DOUBLE", "CONTACT_PRECISION_DOUBLE", "CONTACT_PRECISION_UNSPECIFIED") and
            p["model"] in ("CONTACT_MODEL_UNSPECIFIED", "CONTACT_MODEL_LINEAR"))


def jobs_of(archives):
    for a in archives:
        c = a["campaign"]
        for entry in a.get("jobs", []):
            yield a, c, entry["job"]


def cmd_imports(paths):
    best = OrderedDict()
    for p in paths:
        a = load(p)
        cid = a["campaign"]["id"]
        done = sum(1 for e in a.get("jobs", []) if state(e["job"]) == "COMPLETED")
        if cid not in best or done > best[cid][1]:
            best[cid] = (p, done)
    for p, _ in best.values():
        print(p)


def cmd_groups(paths):
    archives = [load(p) for p in paths]
    seen = set()
    for a, c, j in jobs_of(archives):
        if state(j) != "COMPLETED":
            continue
        spec = j["spec"]
        if compaction_default(spec) == "before 2026-12-20":
            continue
        key = physics_key(spec)
        if key in seen:
            continue
        seen.add(key)
        p = protocol(spec)
        preset = c.get("request", {}).get("preset", "")
        if preset == "speed-accuracy":
            print("speed-accuracy", j["id"])
        elif compaction_default(spec) == "today" and p["target_e0"] is not None and p["keys"] <= S2_KEYS:
            print("s1", j["id"])
        elif compaction_default(spec) == "today" and is_s2_protocol(p):
            print("s2", j["id"])


def fmt_int(x):
    return "{:,}".format(int(round(x)))


def fmt_pc(pa):
    kpa = pa / 1000.0
    return ("%g" % kpa)


def cmd_costs(paths):
    archives = [load(p) for p in paths]
    rows = defaultdict(list)
    seen = set()
    for a, c, j in jobs_of(archives):
        if state(j) != "COMPLETED":
            continue
        if j["id"] in seen:
            continue
        seen.add(j["id"])
        spec = j["spec"]
        r = j.get("result", {})
        p = protocol(spec)
        key = (compaction_default(spec), p["n"], p["dtf"], p["in"], p["stop"], p["pc"])
        rows[key].append({
            "phi": spec.get("compaction", {}).get("friction_deg"),
            "csteps": int(r.get("compaction", {}).get("steps", 0)),
            "ssteps": int(r.get("shear", {}).get("steps", 0)),
            "wall": float(r.get("wall_time_s", 0.0)),
            "cwall": float(r.get("compaction", {}).get("wall_time_s", 0.0)),
            "archive": os.path.basename(a["_path"]),
        })
    print("| compaction | N | dt factor | I_n | to ε_ax | P_c [kPa] | tests | compaction steps, dense (0.01°) / other | shear steps | wall per test [s], mean (min–max) | wall, all tests [h] | archives |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    totals = defaultdict(lambda: [0, 0.0, 0])
    order = sorted(rows, key=lambda k: (k[0] != "today", k[1] or 0, -(k[2] or 0), k[3] or 0, k[4] or 0, -(k[5] or 0)))
    for k in order:
        js = rows[k]
        dense = [x["csteps"] for x in js if x["phi"] is not None and x["phi"] <= 0.01 + 1e-9]
        other = [x["csteps"] for x in js if not (x["phi"] is not None and x["phi"] <= 0.01 + 1e-9)]

        def rng(v):
            if not v:
                return "–"
            lo, hi = min(v), max(v)
            return fmt_int(lo) if lo == hi else "%s–%s" % (fmt_int(lo), fmt_int(hi))
        ss = sorted(set(x["ssteps"] for x in js))
        walls = [x["wall"] for x in js]
        mean = sum(walls) / len(walls)
        arch = ", ".join(sorted(set(x["archive"].replace(".json", "") for x in js)))
        print("| %s | %s | %g | %g | %g | %s | %d | %s / %s | %s | %s (%s–%s) | %.2f | %s |" % (
            k[0], fmt_int(k[1]), k[2], k[3], k[4], fmt_pc(k[5]), len(js), rng(dense), rng(other),
            "/".join(fmt_int(s) for s in ss), fmt_int(mean), fmt_int(min(walls)), fmt_int(max(walls)),
            sum(walls) / 3600.0, arch))
        t = totals[(k[0], k[1], k[2], k[3], k[4])]
        t[0] += len(js)
        t[1] += sum(walls)
        t[2] += sum(x["csteps"] + x["ssteps"] for x in js)
    print()
    print("| compaction | N | dt factor | I_n | to ε_ax | tests | steps, all tests | wall, all tests [h] |")
    print("|---|---|---|---|---|---|---|---|")
    for k in sorted(totals, key=lambda k: (k[0] != "today", k[1] or 0, -(k[2] or 0), k[3] or 0)):
        t = totals[k]
        print("| %s | %s | %g | %g | %g | %d | %s | %.2f |" % (k[0], fmt_int(k[1]), k[2], k[3], k[4], t[0], fmt_int(t[2]), t[1] / 3600.0))


def cmd_status(paths):
    archives = [load(p) for p in paths]
    print("%-16s %-34s %-18s %9s %7s %7s %7s %7s  %s" % ("campaign", "name", "compaction", "completed", "failed", "cancel", "running", "queued", "from"))
    cells_today = defaultdict(set)   # (pc, phi) -> seeds completed on today's defaults, S2 protocol
    pending_today = defaultdict(set)
    for a in archives:
        c = a["campaign"]
        counts = defaultdict(int)
        kinds = set()
        for e in a.get("jobs", []):
            j = e["job"]
            st = state(j)
            counts[st] += 1
            spec = j["spec"]
            kinds.add(compaction_default(spec))
            p = protocol(spec)
            if compaction_default(spec) == "today" and is_s2_protocol(p):
                cell = (p["pc"], round(spec.get("compaction", {}).get("friction_deg", 0.01), 4))
                seed = int(spec.get("seed", 1))
                if st == "COMPLETED":
                    cells_today[cell].add(seed)
                elif st in ("QUEUED", "RUNNING"):
                    pending_today[cell].add(seed)
        print("%-16s %-34s %-18s %9d %7d %7d %7d %7d  %s" % (
            c["id"], c["name"][:34], "/".join(sorted(kinds)), counts["COMPLETED"], counts["FAILED"],
            counts["CANCELLED"], counts["RUNNING"], counts["QUEUED"], a.get("_path")))
    print()
    print("S2 on today's defaults (N = 7,500, I_n 2e-4, to eps_ax 0.8, dt factor 0.3; 7 P_c x 15 phi_comp = 105 tests at seed 1,")
    print("the two ends also at seeds 2 and 3):")
    print("%-10s %-24s %-24s %-24s" % ("P_c [kPa]", "dense 0.01 deg: seeds", "loose 27 deg: seeds", "middle (13 phi_comp), seed 1"))
    done_total = 0
    for pc in S2_PC:
        def seeds(phi):
            d = sorted(cells_today.get((pc, phi), set()))
            q = sorted(pending_today.get((pc, phi), set()) - set(d))
            return "done %s%s" % (",".join(map(str, d)) or "-", ("; pending " + ",".join(map(str, q))) if q else "")
        mids = [k for k in cells_today if k[0] == pc and k[1] not in (0.01, 27.0)]
        midp = [k for k in pending_today if k[0] == pc and k[1] not in (0.01, 27.0) and k not in cells_today]
        done_total += sum(len(v) for k, v in cells_today.items() if k[0] == pc)
        print("%-10s %-24s %-24s %-24s" % (fmt_pc(pc), seeds(0.01), seeds(27.0), "done %d, pending %d of 13" % (len(mids), len(midp))))
    seed1 = sum(1 for k, v in cells_today.items() if 1 in v)
    print()
    print("S2 seed 1 on today's defaults: %d of %d tests; all S2 tests on today's defaults completed: %d of %d (105 + 28 seeds 2-3 of the ends)" % (
        seed1, len(S2_PC) * S2_PHI, done_total, len(S2_PC) * S2_PHI + 2 * 2 * len(S2_PC)))
    s1 = defaultdict(int)
    for a, c, j in jobs_of(archives):
        if protocol(j["spec"])["target_e0"] is not None and compaction_default(j["spec"]) == "today":
            s1[state(j)] += 1
    print("S1 (target e_0, N = 500 ... 20,000) on today's defaults: %d tests completed, %d running, %d queued%s" % (
        s1["COMPLETED"], s1["RUNNING"], s1["QUEUED"], "" if sum(s1.values()) else " (none in the campaigns read)"))


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    cmd, paths = sys.argv[1], sys.argv[2:]
    {"imports": cmd_imports, "groups": cmd_groups, "costs": cmd_costs, "status": cmd_status}[cmd](paths)


if __name__ == "__main__":
    main()

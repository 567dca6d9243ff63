#!/usr/bin/env python3
"""S2's makespan against the number of Slurm nodes, from the measured cost of its jobs.

S2 (the study's critical-state campaign, `triax campaign submit s2`): N = 7,500 clumps,
7 confining pressures x 15 compaction friction angles = 105 independent jobs, I_n = 2e-4,
shear to eps_ax = 0.8. Each job is one Slurm job (triaxd --executor slurm) on T cores.

What is measured and what is estimated (docs/slurm.md says the same):
  measured  one full S2 job (N 7500, P_c 100 kPa, phi_comp 0.01 deg, 1 thread):
            45,500 compaction + 263,947 shear steps in 1,179.6 s wall
            (docs/data/full7500_pc100k_result.json) -> 3.81 ms per step, everything included;
  measured  engine speed at N 7500: 3.51 ms/step (1 thread), 1.86 ms/step (2 threads)
            (docs/results.md, `triax lab bench`); the 2-thread job step is taken as
            3.81 * 1.86 / 3.51 = 2.02 ms (same overhead ratio);
  derived   shear steps at other P_c: the time step does not depend on P_c and the strain
            rate is I_n sqrt(P_c / (rho R^2)), so steps scale as sqrt(100 kPa / P_c);
  estimated compaction steps at other P_c: the 100 kPa count scaled by the wall-time ratios
            of Table 2's N = 1,000 compactions (docs/results.md); the same for every phi_comp
            (no measurement of phi_comp's effect at N = 7,500);
  assumed   the cost of a step does not depend on P_c (a loose low-P_c packing has fewer
            contacts, so this overestimates the low-pressure jobs), no slowdown from jobs
            sharing a node's memory bandwidth, Slurm overhead (about 1 s per job here) and
            checkpoint uploads (about 8 MB each) negligible against hours.

Schedule: longest processing time first (LPT) on k nodes x (cores per node / T) slots,
which is what Slurm's FIFO queue does with jobs submitted longest first, and within 4/3 of
the optimum. Usage:
  bench/s2_makespan.py [--cores-per-node 32] [--threads 1] [--nodes 1,2,4,...] [--plot out.png]
"""
import argparse
import heapq
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
RESULT = os.path.join(HERE, "..", "docs", "data", "full7500_pc100k_result.json")

PRESSURES_PA = [250, 2e3, 10e3, 40e3, 100e3, 200e3, 400e3]
N_FRICTION = 15
# Table 2 (docs/results.md), N = 1,000 compaction wall times [s] at each P_c.
TABLE2_WALL_S = {250: 143, 2e3: 202, 10e3: 85, 40e3: 94, 100e3: 41, 200e3: 24, 400e3: 28}
MS_PER_STEP_BENCH = {1: 3.51, 2: 1.86}
SPHERES = 4 * 7500


def job_costs(threads):
    r = json.load(open(RESULT))["result"]
    steps_comp = int(r["compaction"]["steps"])
    steps_shear = int(r["shear"]["steps"])
    wall = float(r["wall_time_s"])
    ms_job_1t = 1000.0 * wall / (steps_comp + steps_shear)
    ms = ms_job_1t * MS_PER_STEP_BENCH[threads] / MS_PER_STEP_BENCH[1]
    jobs = []
    for pc in PRESSURES_PA:
        shear = steps_shear * math.sqrt(100e3 / pc)
        comp = steps_comp * TABLE2_WALL_S[pc] / TABLE2_WALL_S[100e3]
        for _ in range(N_FRICTION):
            jobs.append((pc, comp, shear, (comp + shear) * ms / 1000.0))
    return jobs, ms_job_1t, ms


def lpt(durations, slots):
    heap = [0.0] * slots
    for d in sorted(durations, reverse=True):
        t = heapq.heappop(heap)
        heapq.heappush(heap, t + d)
    return max(heap)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cores-per-node", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1, choices=[1, 2],
                    help="engine threads per job (only 1 and 2 are measured)")
    ap.add_argument("--nodes", default="1,2,3,4,6,8,16,32,64")
    ap.add_argument("--plot", help="write makespan vs nodes to this PNG (gnuplot)")
    a = ap.parse_args()
    jobs, ms1, ms = job_costs(a.threads)
    total_steps = sum(c + s for _, c, s, _ in jobs)
    durations = [d for *_, d in jobs]
    print(f"S2: {len(jobs)} jobs, {total_steps:.3g} steps, {total_steps * SPHERES:.3g} sphere-steps; "
          f"{ms1:.2f} ms/step measured (1 thread), {ms:.2f} ms/step used ({a.threads} thread(s))")
    print(f"one machine core-serial: {sum(durations) / 3600:.0f} h; "
          f"longest job {max(durations) / 3600:.2f} h (P_c 0.25 kPa)\n")
    print("| P_c (kPa) | compaction steps (est.) | shear steps | one job (h) |")
    print("|---|---|---|---|")
    for pc in PRESSURES_PA:
        c, s, d = next((c, s, d) for p, c, s, d in jobs if p == pc)
        print(f"| {pc / 1e3:g} | {c:,.0f} | {s:,.0f} | {d / 3600:.2f} |")
    slots_per_node = a.cores_per_node // a.threads
    print(f"\nnodes of {a.cores_per_node} cores, {a.threads} thread(s) per job = "
          f"{slots_per_node} jobs per node at once:\n")
    print("| nodes | job slots | makespan (h) | speed-up | core utilisation |")
    print("|---|---|---|---|---|")
    rows = []
    base = None
    for k in [int(x) for x in a.nodes.split(",")]:
        slots = k * slots_per_node
        m = lpt(durations, slots)
        base = base or m
        util = sum(durations) / (m * slots)
        rows.append((k, m))
        print(f"| {k} | {slots} | {m / 3600:.2f} | {base / m:.2f} | {100 * util:.0f} % |")
    lower = max(durations)
    print(f"\nno number of nodes beats the longest job: {lower / 3600:.2f} h "
          f"({a.threads} thread(s) per job)")
    if a.plot:
        data = "\n".join(f"{k} {m / 3600:.4f}" for k, m in rows)
        script = (f"set terminal pngcairo size 800,500; set output '{a.plot}';"
                  "set logscale xy; set xlabel 'nodes'; set ylabel 'S2 makespan (h)';"
                  f"set title 'S2 (105 jobs, N = 7500) on {a.cores_per_node}-core nodes, "
                  f"{a.threads} thread(s) per job'; set grid;"
                  "plot '-' with linespoints lw 2 title 'LPT makespan', "
                  f"{lower / 3600:.4f} with lines dt 2 title 'longest job'\n{data}\ne\n")
        subprocess.run(["gnuplot"], input=script.encode(), check=True)
        print(f"wrote {a.plot}", file=sys.stderr)


if __name__ == "__main__":
    main()

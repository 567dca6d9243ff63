#!/usr/bin/python3
"""Worked example of the Python client: the critical state line of an S2-like campaign.

Submits a small S2 campaign (the study's pressure series, scaled down: N clumps per job, a
fast shear), waits for it, asks the daemon for the CSL analysis as a DataFrame and plots e_c
and e_WOR,c against log10(p_c) with the fitted lines (matplotlib), as the study's figure 6.
With --campaign it analyses an existing campaign instead (e.g. the real S2).

    PYTHONPATH=build/python /usr/bin/python3 docs/examples/s2_csl.py --server 127.0.0.1:50051 \
        -o out/s2_csl.png

(tests/python/example_test.py runs it with N = 200 against its own triaxd, so it cannot rot.)
"""
import argparse
import sys

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402

import triax  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", help="triaxd HOST:PORT (default $TRIAX_SERVER, 127.0.0.1:50051)")
    ap.add_argument("--token", help="the daemon's token (default $TRIAX_TOKEN)")
    ap.add_argument("--campaign", help="analyse this campaign instead of submitting one")
    ap.add_argument("--clumps", type=int, default=200, help="N per job (default 200)")
    ap.add_argument("--pressures", default="10kPa,20kPa,40kPa,100kPa,200kPa",
                    help="P_c values, with units (default: five from 10 to 200 kPa)")
    ap.add_argument("-o", "--output", default="s2_csl.png", help="the chart (.png or .svg)")
    args = ap.parse_args()

    client = triax.Client(server=args.server, token=args.token)
    cid = args.campaign
    if not cid:
        sub = client.submit_campaign(
            name="S2 CSL example (N = %d)" % args.clumps,
            base={"num_clumps": args.clumps,
                  "shear": {"inertial_number": 5e-3, "stop_strain": 0.3}},
            axes={"confining_pressure_pa": args.pressures.split(",")})
        cid = sub.id
        print("campaign %s: %d jobs" % (cid, len(sub.job_ids)), flush=True)
        done = client.wait_campaign(cid, timeout=600)
        print("ended: %d completed, %d failed" % (done.completed, done.failed), flush=True)

    # One row per completed job, columns named as in docs/analyses.md; units in attrs.
    pts = client.analyze("csl", campaigns=cid, table="critical_points")
    fits = pts.attrs["fits"]
    sym, unit = pts.attrs["symbols"], pts.attrs["units"]
    print(pts[["job", "p_c", "p_crit", "e_crit", "e_wor_crit"]].to_string(index=False))

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for col, colour in (("e_crit", "tab:blue"), ("e_wor_crit", "tab:red")):
        ax.plot(pts["log10_p_crit"], pts[col], "o", color=colour, label=sym[col])
        for f in fits:
            if f["y_column"] == col and f["ok"]:
                xs = [f["x_min"], f["x_max"]]
                ax.plot(xs, [f["slope"] * x + f["intercept"] for x in xs], "-", color=colour,
                        label="%s: slope %.4f ± %.4f" % (f["name"], f["slope"], f["slope_se"]))
                print("fit %s: slope %.5f ± %.5f, R² %.3f, %d points" %
                      (f["name"], f["slope"], f["slope_se"], f["r2"], f["n"]))
    ax.set_xlabel("%s [%s]" % (sym["log10_p_crit"], unit["log10_p_crit"]))
    ax.set_ylabel("critical void ratio [-]")
    ax.set_title("CSL, campaign %s" % cid)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(args.output)
    print("chart: %s" % args.output)
    return 0 if len(pts) > 0 else 1


if __name__ == "__main__":
    sys.exit(main())

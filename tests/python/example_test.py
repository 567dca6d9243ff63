#!/usr/bin/python3
"""docs/examples/s2_csl.py, run as a reader would, against its own triaxd on a free port:
a campaign of five N = 200 jobs (10 to 200 kPa), the CSL analysis, the chart.

  example_test.py --triaxd build/server/triaxd --example docs/examples/s2_csl.py
  (PYTHONPATH holds build/python)

Passes when the script exits 0, prints a row per job and both sides' fits of e and e_WOR,
and writes a PNG of a plausible size.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triaxd", required=True)
    ap.add_argument("--example", required=True)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="triax_example_")
    port_file = os.path.join(tmp, "port")
    log = open(os.path.join(tmp, "triaxd.log"), "w")
    d = subprocess.Popen([args.triaxd, "--listen", "127.0.0.1:0", "--port-file", port_file,
                          "--db", os.path.join(tmp, "triax.db"), "--workers", "2"],
                         stdout=subprocess.DEVNULL, stderr=log)
    try:
        end = time.time() + 30
        while time.time() < end and d.poll() is None and not (
                os.path.exists(port_file) and open(port_file).read().strip()):
            time.sleep(0.05)
        address = "127.0.0.1:" + open(port_file).read().strip()
        out = os.path.join(tmp, "s2_csl.png")
        t0 = time.time()
        r = subprocess.run([sys.executable, args.example, "--server", address, "-o", out],
                           capture_output=True, text=True, timeout=300)
        print(r.stdout + r.stderr)
        print("example_test: the example took %.1f s" % (time.time() - t0))
        if r.returncode != 0:
            return fail("the example exited %d" % r.returncode)
        if "5 jobs" not in r.stdout or "ended: 5 completed, 0 failed" not in r.stdout:
            return fail("the campaign did not complete its 5 jobs")
        for fit in ("fit e, P_c < 40 kPa", "fit e, P_c >= 40 kPa", "fit e_wor, P_c < 40 kPa",
                    "fit e_wor, P_c >= 40 kPa"):
            if fit not in r.stdout:
                return fail("no line '%s' in the output" % fit)
        if not os.path.exists(out):
            return fail("no chart written")
        with open(out, "rb") as f:
            head = f.read(8)
        if head != b"\x89PNG\r\n\x1a\n" or os.path.getsize(out) < 10000:
            return fail("the chart is not a PNG of plausible size (%d bytes)" %
                        os.path.getsize(out))
        print("example_test: PASS")
        return 0
    finally:
        d.terminate()
        try:
            d.wait(20)
        except subprocess.TimeoutExpired:
            d.kill()
        log.close()


def fail(msg):
    print("example_test: FAIL: " + msg)
    return 1


if __name__ == "__main__":
    sys.exit(main())

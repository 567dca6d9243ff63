#!/usr/bin/python3
"""The browser view of triaxd (server/http) in a real browser: headless Chromium driven by
Selenium (Debian chromium, chromium-driver, python3-selenium).

  browser_test.py --triaxd build/server/triaxd --triax build/client/triax
                  [--screenshots DIR] [--clumps N] [--campaign-clumps N]

1. Token rules: a daemon with --token-file on loopback answers 401 to /api without the
   token, sends pages to /login, refuses a wrong token, sets an HttpOnly cookie for the right
   one (then pages and feeds open), and takes "Authorization: Bearer"; triaxd refuses a
   non-loopback --http-listen without a token; the same over HTTPS (--tls-cert/--tls-key),
   whose cookie is also Secure.
2. The jobs page lists a submitted job named <script>alert(1)</script> as text (no alert, no
   script element made of it); its page shows the chart's point count growing while the job
   runs, and its progress bar and ETA moving, then COMPLETED with the result, no duplicate
   and no gap (counted on the page, not shown), as many points as stored;
   its feed asked with Last-Event-ID K resumes at K + 1 and ends; the jobs page's progress
   moves while it runs; three tabs that never read and twenty closed at once change nothing.
3. A campaign page lists its jobs and, once they complete, one CSL point per job and the
   daemon's CSL fits as lines (from /api/campaigns/ID/csl).
With --screenshots, saves browser_job.png, browser_jobs.png and browser_campaign.png there.
Exit 0 when every check passes; prints the first failure otherwise.
"""
import argparse
import json
import os
import shutil
import socket
import ssl
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request

from selenium import webdriver
from selenium.common.exceptions import NoAlertPresentException, StaleElementReferenceException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

EVIL = "<script>alert(1)</script>"


def fail(msg):
    print("browser_test: FAIL: " + msg, flush=True)
    sys.exit(1)


def log(msg):
    print("browser_test: " + msg, flush=True)


def wait_for(pred, timeout, what):
    end = time.time() + timeout
    while time.time() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.1)
    fail("timed out after %.0f s waiting for %s" % (timeout, what))


class Daemon:
    def __init__(self, triaxd, tmp, name, extra=()):
        self.dir = os.path.join(tmp, name)
        os.makedirs(self.dir)
        self.log = open(os.path.join(self.dir, "triaxd.log"), "w")
        args = [triaxd, "--listen", "127.0.0.1:0", "--port-file", self.path("port"),
                "--http-listen", "127.0.0.1:0", "--http-port-file", self.path("http"),
                "--db", self.path("triax.db"), "--workers", "2", "--log-level", "info"]
        self.proc = subprocess.Popen(args + list(extra), stdout=subprocess.DEVNULL,
                                     stderr=self.log)
        wait_for(lambda: os.path.exists(self.path("http")) or self.proc.poll() is not None, 30,
                 "triaxd to listen")
        if self.proc.poll() is not None:
            fail("triaxd exited with %d" % self.proc.returncode)
        self.grpc = "127.0.0.1:" + open(self.path("port")).read().strip()
        self.base = "http://127.0.0.1:" + open(self.path("http")).read().strip()

    def path(self, name):
        return os.path.join(self.dir, name)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


class NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *a, **k):
        return None


def http(url, headers=None, data=None):
    """(status, headers, body) without following redirects."""
    opener = urllib.request.build_opener(NoRedirect)
    req = urllib.request.Request(url, data=data, headers=headers or {})
    try:
        with opener.open(req, timeout=10) as r:
            return r.status, r.headers, r.read(4096)
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read(4096)


def check_tokens(args, tmp):
    token = "s3cret-token-for-the-test"
    tf = os.path.join(tmp, "token.txt")
    with open(tf, "w") as f:
        f.write(token + "\n")
    # Off loopback without a token: refused at start.
    r = subprocess.run([args.triaxd, "--listen", "127.0.0.1:0", "--http-listen", "0.0.0.0:0",
                        "--db", os.path.join(tmp, "refused.db")], capture_output=True, timeout=30)
    if r.returncode != 2 or b"without --token-file" not in r.stderr:
        fail("a non-loopback --http-listen without a token was not refused: rc %d, %r" %
             (r.returncode, r.stderr[-300:]))
    d = Daemon(args.triaxd, tmp, "token", ["--token-file", tf])
    try:
        st, _, _ = http(d.base + "/api/jobs")
        if st != 401:
            fail("/api/jobs without a token: %d, not 401" % st)
        st, h, _ = http(d.base + "/")
        if st != 303 or h.get("Location") != "/login":
            fail("/ without a token: %d to %r, not 303 to /login" % (st, h.get("Location")))
        st, _, body = http(d.base + "/login")
        if st != 200 or b'name="token"' not in body:
            fail("/login: %d" % st)
        st, h, _ = http(d.base + "/login", data=urllib.parse.urlencode({"token": "wrong"}).encode())
        if st != 303 or h.get("Set-Cookie"):
            fail("a wrong token was accepted (%d, %r)" % (st, h.get("Set-Cookie")))
        st, h, _ = http(d.base + "/login", data=urllib.parse.urlencode({"token": token}).encode())
        cookie = h.get("Set-Cookie") or ""
        if st != 303 or "HttpOnly" not in cookie or "SameSite=Strict" not in cookie:
            fail("the right token: %d, cookie %r" % (st, cookie))
        jar = cookie.split(";")[0]
        st, _, body = http(d.base + "/api/jobs", {"Cookie": jar})
        if st != 200 or not body.startswith(b"["):
            fail("/api/jobs with the cookie: %d" % st)
        st, _, _ = http(d.base + "/", {"Cookie": jar})
        if st != 200:
            fail("/ with the cookie: %d" % st)
        st, _, _ = http(d.base + "/api/jobs", {"Authorization": "Bearer " + token})
        if st != 200:
            fail("/api/jobs with the bearer header: %d" % st)
        st, _, _ = http(d.base + "/api/jobs?token=" + token)
        if st != 401:
            fail("a token in the URL was accepted: %d" % st)
        log("token rules: OK")
    finally:
        d.stop()
    # HTTPS with the daemon's --tls-cert/--tls-key: the same rules, and a Secure cookie.
    key, cert = os.path.join(tmp, "key.pem"), os.path.join(tmp, "cert.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                    "-subj", "/CN=localhost", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", key, "-out", cert], check=True, capture_output=True, timeout=60)
    d = Daemon(args.triaxd, tmp, "tls", ["--token-file", tf, "--tls-cert", cert, "--tls-key", key])
    try:
        base = d.base.replace("http://", "https://")
        ctx = ssl.create_default_context(cafile=cert)
        opener = urllib.request.build_opener(NoRedirect, urllib.request.HTTPSHandler(context=ctx))
        def get(url, headers=None, data=None):
            try:
                with opener.open(urllib.request.Request(url, data=data, headers=headers or {}),
                                 timeout=10) as r:
                    return r.status, r.headers
            except urllib.error.HTTPError as e:
                return e.code, e.headers
        st, _ = get(base + "/api/jobs")
        if st != 401:
            fail("https /api/jobs without a token: %d" % st)
        st, h = get(base + "/login", data=urllib.parse.urlencode({"token": token}).encode())
        cookie = h.get("Set-Cookie") or ""
        if st != 303 or "Secure" not in cookie or "HttpOnly" not in cookie:
            fail("https login: %d, cookie %r" % (st, cookie))
        st, _ = get(base + "/api/jobs", {"Cookie": cookie.split(";")[0]})
        if st != 200:
            fail("https /api/jobs with the cookie: %d" % st)
        log("HTTPS (--tls-cert/--tls-key): token rules and a Secure cookie: OK")
    finally:
        d.stop()


def browser():
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1240,1200", "--force-device-scale-factor=1"):
        o.add_argument(a)
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


def text(drv, id_):
    els = drv.find_elements(By.ID, id_)
    return els[0].text if els else ""


def no_alert(drv):
    try:
        a = drv.switch_to.alert
        fail("an alert opened: %r" % a.text)
    except NoAlertPresentException:
        pass
    if drv.execute_script(
            "return [...document.scripts].some(s => s.textContent.includes('alert(1)'))"):
        fail("the job name became a script element")


def job_spec(n, name, stop_strain=0.3):
    return {"name": name, "num_clumps": n, "confining_pressure_pa": 50000,
            # the damped servo in the cloud of 0.2 (the defaults before 2026-12-20): a
            # compaction slow enough to watch (YADE's servo is done in a second or two)
            "compaction": {"friction_deg": 5, "max_wall_speed_m_s": 1.0, "servo_memory": 0,
                           "bounding_fraction": 0.2},
            "shear": {"inertial_number": 2e-4, "stop_strain": stop_strain,
                      "critical_strain_min": 0.5 * stop_strain},
            "sampling": {"strain_interval": 0.002, "compaction_interval_steps": 200},
            # factor 0.1, not the default 0.3: ~10 s of running, long enough to watch it grow
            "numerics": {"time_step_factor": 0.1},
            "seed": 3}


def check_pages(args, tmp):
    d = Daemon(args.triaxd, tmp, "open")
    drv = None
    try:
        spec = os.path.join(tmp, "job.json")
        with open(spec, "w") as f:
            json.dump(job_spec(args.clumps, EVIL, args.stop_strain), f)
        jid = subprocess.check_output([args.triax, "--server", d.grpc, "submit", spec],
                                      timeout=30).decode().strip()
        log("submitted " + jid)
        # Tabs that never read their feed, and tabs closed at once, cost the daemon nothing
        # the others notice: the job runs and the pages below stay live.
        stalled = []
        for _ in range(3):
            c = socket.create_connection(("127.0.0.1", int(d.base.rsplit(":", 1)[1])))
            c.sendall(("GET /api/jobs/%s/events HTTP/1.1\r\nHost: x\r\n\r\n" % jid).encode())
            stalled.append(c)
        for _ in range(20):
            c = socket.create_connection(("127.0.0.1", int(d.base.rsplit(":", 1)[1])))
            c.sendall(b"GET /api/events/jobs HTTP/1.1\r\nHost: x\r\n\r\n")
            c.close()
        drv = browser()
        drv.get(d.base + "/")
        wait_for(lambda: drv.find_elements(By.CSS_SELECTOR, 'tr[data-id="%s"]' % jid), 20,
                 "the job's row on the jobs page")
        # Rows are replaced as the job progresses: read the name in one script call.
        name = drv.execute_script(
            "return document.querySelector('tr[data-id=\"%s\"] td.name').textContent" % jid)
        if name != EVIL:
            fail("the job name shows as %r, not as the text %r" % (name, EVIL))
        no_alert(drv)
        log("jobs page: the row, the name as text: OK")
        # The row follows the job live: its progress changes while it runs.
        cells = "return [...document.querySelectorAll('tr[data-id=\"%s\"] td')].map(c => c.textContent)" % jid
        progress = set()
        end = time.time() + 30
        while time.time() < end and len(progress) < 3:
            row = drv.execute_script(cells)
            if row and row[3] == "RUNNING":
                progress.add(row[6])
            time.sleep(0.1)
        if len(progress) < 3:
            fail("the jobs page's progress did not move while running: %r" % sorted(progress))
        log("jobs page: progress seen moving: %s" % sorted(progress))
        for _ in range(20):  # the row may be replaced between finding and clicking it
            try:
                drv.find_element(By.LINK_TEXT, jid).click()
                break
            except StaleElementReferenceException:
                time.sleep(0.05)
        wait_for(lambda: text(drv, "job-id") == jid, 10, "the job page")
        if text(drv, "job-name") != EVIL:
            fail("job page: the name shows as %r" % text(drv, "job-name"))
        no_alert(drv)
        # The point count grows while the job runs, and so do the bar and the ETA (they used
        # to change on state events only: empty from start to end).
        seen, bars, etas = [], [], set()
        bar = "return document.getElementById('job-bar').style.width"
        end = time.time() + 300  # sanitizer builds run the job ~10x slower
        while time.time() < end:
            state, pts = text(drv, "job-state"), text(drv, "points")
            if state == "RUNNING" and pts.isdigit():
                if not seen or int(pts) != seen[-1]:
                    seen.append(int(pts))
                w = drv.execute_script(bar) or ""
                if w.endswith("%") and (not bars or w != bars[-1]):
                    bars.append(w)
                if text(drv, "job-eta"):
                    etas.add(text(drv, "job-eta"))
            if state in ("COMPLETED", "FAILED", "CANCELLED"):
                break
            time.sleep(0.1)
        if text(drv, "job-state") != "COMPLETED":
            fail("the job ended %r: %s" % (text(drv, "job-state"), text(drv, "job-error")))
        if len(seen) < 3 or seen != sorted(seen):
            fail("the point count did not grow while running: %r" % seen)
        log("job page: point counts seen while running: %s" % seen[:12])
        widths = [float(w[:-1]) for w in bars]
        if len(widths) < 3 or widths != sorted(widths) or widths[-1] <= widths[0]:
            fail("the job page's bar did not move while running: %r" % bars)
        if not etas:
            fail("the job page showed no ETA while running")
        log("job page: bar widths seen while running: %s, ETAs %s" % (bars[:12], sorted(etas)[:6]))
        wait_for(lambda: text(drv, "status") == "ended", 10, "the feed's end")
        stored = json.loads(subprocess.check_output(
            [args.triax, "--server", d.grpc, "show", jid, "--json"], timeout=30))
        if text(drv, "points") != str(stored["num_samples"]):
            fail("the page holds %s points, the store %s" % (text(drv, "points"),
                                                             stored["num_samples"]))
        # The feed's health is counted on the page but not shown to its reader.
        health = drv.execute_script(
            "const p = document.getElementById('points');"
            "return [p.dataset.dups, p.dataset.gaps, document.body.innerText]")
        if health[0] != "0" or health[1] != "0":
            fail("duplicates %s, gaps %s" % (health[0], health[1]))
        if "duplicates" in health[2] or "gaps" in health[2]:
            fail("the job page shows the feed's test counters to its reader")
        rows = drv.find_elements(By.CSS_SELECTOR, "#result tbody tr")
        if len(rows) < 10:
            fail("the result table has %d rows" % len(rows))
        canvases = drv.find_elements(By.CSS_SELECTOR, ".charts canvas")
        if len(canvases) < 4:
            fail("%d chart canvases" % len(canvases))
        log("job page: COMPLETED, %s points, no duplicate, no gap, result shown: OK" %
            text(drv, "points"))
        # A reconnecting EventSource sends Last-Event-ID (the last sample's seq): the feed
        # resumes right after it, to the end, with no gap.
        req = urllib.request.Request(d.base + "/api/jobs/%s/events" % jid,
                                     headers={"Last-Event-ID": "10"})
        with urllib.request.urlopen(req, timeout=30) as r:
            feed = r.read().decode()
        ids = [int(l[4:]) for l in feed.splitlines() if l.startswith("id: ")]
        if not ids or ids != list(range(11, int(stored["num_samples"]))):
            fail("the feed after Last-Event-ID 10 gave seqs %r..." % ids[:5])
        if "event: end" not in feed:
            fail("the feed of a finished job did not end")
        log("resume after Last-Event-ID: seqs 11..%d, then end: OK" % ids[-1])
        if args.screenshots:
            drv.execute_script("window.scrollTo(0, 0)")
            drv.save_screenshot(os.path.join(args.screenshots, "browser_job.png"))

        # A campaign of three small jobs.
        base = job_spec(args.campaign_clumps, "csl")
        base["shear"]["inertial_number"] = 1e-3
        base["shear"]["stop_strain"] = 0.04
        base["shear"]["critical_strain_min"] = 0.02
        creq = os.path.join(tmp, "campaign.json")
        with open(creq, "w") as f:
            json.dump({"name": "CSL " + EVIL, "base": base,
                       "axes": [{"field": "confining_pressure_pa",
                                 "values": [10000, 40000, 160000]}]}, f)
        out = subprocess.check_output([args.triax, "--server", d.grpc, "campaign", "submit", creq],
                                      timeout=30).decode()
        cid = out.split()[1]
        log("submitted campaign " + cid)
        if args.screenshots:  # the jobs page while the campaign runs
            drv.get(d.base + "/")
            wait_for(lambda: text(drv, "status") == "live", 10, "the jobs page")
            time.sleep(1.0)
            drv.save_screenshot(os.path.join(args.screenshots, "browser_jobs.png"))
        drv.get(d.base + "/campaigns/" + cid)
        wait_for(lambda: len(drv.find_elements(By.CSS_SELECTOR, "#jobs tbody tr")) == 3, 20,
                 "the campaign's three jobs")
        if text(drv, "c-name") != "CSL " + EVIL:
            fail("campaign name shows as %r" % text(drv, "c-name"))
        no_alert(drv)
        wait_for(lambda: text(drv, "c-state") == "DONE", 240, "the campaign to end")
        wait_for(lambda: text(drv, "csl-points") == "3", 10, "three CSL points")
        # With the daemon's CSL fits as lines: at 10, 40 and 160 kPa, split at 40 kPa, the
        # range from 40 kPa has two P_c: e and e_WOR fitted there (10 kPa alone is not).
        wait_for(lambda: text(drv, "csl-fits") == "2", 10, "the two CSL fit lines")
        legend = drv.execute_script(
            "return [...document.querySelectorAll('#chart-csl .u-legend .u-label')]"
            ".map(l => l.textContent)")
        if sum(1 for l in legend if l.startswith("fit ")) != 2:
            fail("the CSL chart's legend has no two fit lines: %r" % legend)
        with urllib.request.urlopen(d.base + "/api/campaigns/%s/csl" % cid, timeout=30) as r:
            fitted = [f for f in json.loads(r.read()).get("fits", []) if f.get("ok")]
        if len(fitted) != 2:
            fail("/api/campaigns/ID/csl: %d fits ok, not 2" % len(fitted))
        if text(drv, "c-completed") != "3":
            fail("campaign: %s completed" % text(drv, "c-completed"))
        log("campaign page: 3 jobs, DONE, 3 CSL points, 2 fit lines: OK")
        if args.screenshots:
            drv.save_screenshot(os.path.join(args.screenshots, "browser_campaign.png"))
        st, _, _ = http(d.base + "/api/jobs")
        if st != 200:
            fail("/api/jobs after the stalled tabs: %d" % st)
        for c in stalled:
            c.close()
    finally:
        if drv:
            drv.quit()
        d.stop()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triaxd", required=True)
    ap.add_argument("--triax", required=True)
    ap.add_argument("--screenshots", default="")
    # ~15 s of running: enough to see it grow (150 clumps became too few once the near list
    # made the engine ~25 % faster: the job ended before the page saw its points grow twice)
    ap.add_argument("--clumps", type=int, default=250)
    ap.add_argument("--stop-strain", type=float, default=0.5)  # ~15 s here, a margin elsewhere
    ap.add_argument("--campaign-clumps", type=int, default=30)
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="triax_browser_")
    try:
        check_tokens(args, tmp)
        check_pages(args, tmp)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            log("kept " + tmp)
    log("all checks passed")


main()

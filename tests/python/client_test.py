#!/usr/bin/python3
"""The Python client (client/python/triax) against a real triaxd on a free loopback port.

  client_test.py --triaxd build/server/triaxd --triax build/client/triax
  (PYTHONPATH holds build/python: the package with the stubs generated at build time)

Checks: a submitted job watched to the end (every sample once, in order, then the final
COMPLETED job), a watch resumed from a seq, samples() equal to `triax export --format csv`
read by pandas (every value, every dtype), units in attrs; a bad field raising
InvalidArgument with its name (by the daemon and by the client's own check), unknown ids
NotFound, no daemon Unavailable with the address; the job table filtered by state, campaign
and spec fields; a campaign submitted with units in its axis, analysed whole and as a
selection of its jobs; short id prefixes (an ambiguous one refused); a daemon with a token
refusing a client without it or with another, and serving one with it (or $TRIAX_TOKEN).
"""
import argparse
import io
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

import grpc
import pandas as pd

import triax

ARGS = None
TINY = {"num_clumps": 60, "shear": {"inertial_number": 5e-3, "stop_strain": 0.05}}


class Daemon:
    """A triaxd on 127.0.0.1:0 with its own database; the port read from --port-file."""

    def __init__(self, tmp, name, extra=()):
        self.dir = os.path.join(tmp, name)
        os.makedirs(self.dir)
        self.log = open(os.path.join(self.dir, "triaxd.log"), "w")
        port_file = os.path.join(self.dir, "port")
        self.proc = subprocess.Popen(
            [ARGS.triaxd, "--listen", "127.0.0.1:0", "--port-file", port_file, "--db",
             os.path.join(self.dir, "triax.db"), "--workers", "2"] + list(extra),
            stdout=subprocess.DEVNULL, stderr=self.log)
        end = time.time() + 30
        port = ""
        while time.time() < end and self.proc.poll() is None and not port:
            if os.path.exists(port_file):
                with open(port_file) as f:
                    port = f.read().strip()
            time.sleep(0.05)
        if self.proc.poll() is not None or not port:
            raise RuntimeError("triaxd did not start (see %s)" % self.log.name)
        self.address = "127.0.0.1:" + port

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="triax_py_")
        cls.daemon = Daemon(cls.tmp, "plain")
        cls.client = triax.Client(server=cls.daemon.address)
        # One job for the tests that read a finished job: submitted, watched to the end.
        cls.job_id = cls.client.submit(TINY, name="python client test")
        cls.watched = []
        gen = cls.client.watch(cls.job_id)
        while True:
            try:
                cls.watched.append(next(gen))
            except StopIteration as stop:
                cls.final = stop.value
                break

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        cls.daemon.stop()

    def cli(self, *args):
        r = subprocess.run([ARGS.triax, "--server", self.daemon.address] + list(args),
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        return r.stdout

    def test_watch_to_the_end(self):
        self.assertIsNotNone(self.final)
        self.assertEqual(triax.state_name(self.final), "COMPLETED", self.final.error)
        seqs = [s.seq for s in self.watched]
        self.assertGreater(len(seqs), 5)
        self.assertEqual(seqs, list(range(len(seqs))))
        self.assertEqual(len(seqs), self.client.job(self.job_id).num_samples)
        phases = {triax.triax_pb2.Phase.Name(s.phase) for s in self.watched}
        self.assertEqual(phases, {"PHASE_COMPACTION", "PHASE_SHEAR"})
        self.assertGreaterEqual(self.watched[-1].eps_ax, 0.05 - 1e-9)

    def test_watch_resumes_from_a_seq(self):
        k = len(self.watched) // 2
        resumed = list(self.client.watch(self.job_id, from_seq=k))
        self.assertEqual([s.seq for s in resumed], list(range(k, len(self.watched))))
        self.assertEqual(resumed[0], self.watched[k])

    def test_samples_equal_the_cli_csv(self):
        df = self.client.samples(self.job_id)
        csv = pd.read_csv(io.StringIO(self.cli("export", self.job_id, "--format", "csv")),
                          float_precision="round_trip")
        self.assertEqual(list(df.columns), list(csv.columns))
        self.assertEqual(len(df), len(self.watched))
        pd.testing.assert_frame_equal(df, csv, check_exact=True)
        self.assertEqual(df.attrs["units"]["q_pa"], "Pa")
        self.assertEqual(df.attrs["units"]["wall_time_s"], "s")
        self.assertEqual(df.attrs["units"]["eps_ax"], "-")
        # e_wor is NaN exactly where the message leaves it unset.
        unset = [not s.HasField("e_wor") for s in self.watched]
        self.assertEqual(list(df["e_wor"].isna()), unset)
        # From a seq: the tail.
        tail = self.client.samples(self.job_id, from_seq=3)
        self.assertEqual(int(tail["seq"].iloc[0]), 3)
        self.assertEqual(len(tail), len(df) - 3)

    def test_bad_field_raises_with_its_name(self):
        # The daemon's validation, two fields at once.
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.submit({"confining_pressure_pa": -5e3, "shear": {"stop_strain": 7}})
        self.assertIn("confining_pressure_pa", cm.exception.fields)
        self.assertIn("shear.stop_strain", cm.exception.fields)
        self.assertIsInstance(cm.exception, ValueError)
        # The client's own check: an unknown field (with a suggestion), a pressure string
        # without a unit, a wrong type; nothing submitted.
        before = len(self.client.jobs())
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.submit({"num_clump": 60, "confining_pressure_pa": "100",
                                "compaction": {"friction_deg": "ten"}})
        v = {x.field: x.description for x in cm.exception.violations}
        self.assertIn("num_clumps", v["num_clump"])
        self.assertIn("unit", v["confining_pressure_pa"])
        self.assertIn("compaction.friction_deg", v)
        self.assertEqual(len(self.client.jobs()), before)
        # Pressures: the command line's rule (a bare number is Pa only from 1 kPa).
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.submit(TINY, confining_pressure_pa=100)
        self.assertIn("write '100kPa', or '100Pa'", cm.exception.violations[0].description)
        self.assertEqual(len(self.client.jobs()), before)
        spec = triax.to_message({"confining_pressure_pa": "250Pa",
                                 "material.particle_wall.youngs_modulus_pa": 2e8},
                                triax.triax_pb2.JobSpec)
        self.assertEqual(spec.confining_pressure_pa, 250.0)
        self.assertEqual(spec.material.particle_wall.youngs_modulus_pa, 2e8)

    def test_violations_come_from_the_status_details(self):
        # The daemon's INVALID_ARGUMENT carries a google.rpc.Status with a BadRequest in the
        # grpc-status-details-bin trailer; the violations are read from it, never from the
        # message's text.
        from google.rpc import error_details_pb2, status_pb2
        req = triax.triax_pb2.SubmitJobRequest()
        req.spec.num_clumps = 0
        req.spec.shear.stop_strain = 7
        with self.assertRaises(grpc.RpcError) as cm:
            self.client._stub.SubmitJob(req, metadata=self.client._metadata, timeout=30)
        err = cm.exception
        self.assertEqual(err.code(), grpc.StatusCode.INVALID_ARGUMENT)
        details = dict(err.trailing_metadata() or ())["grpc-status-details-bin"]
        st = status_pb2.Status.FromString(details)
        self.assertEqual(st.code, grpc.StatusCode.INVALID_ARGUMENT.value[0])
        self.assertEqual(len(st.details), 1)
        bad = error_details_pb2.BadRequest()
        self.assertTrue(st.details[0].Unpack(bad))
        want = [("num_clumps", "0 is outside [1, 200000]"),
                ("shear.stop_strain", "7 is outside (0, 1.5]")]
        self.assertEqual([(v.field, v.description) for v in bad.field_violations], want)
        e = triax.errors.from_rpc_error(err, self.client.server)
        self.assertIsInstance(e, triax.InvalidArgument)
        self.assertEqual([tuple(v) for v in e.violations], want)
        self.assertEqual(e.fields, ["num_clumps", "shear.stop_strain"])
        self.assertEqual(e.message, err.details())  # the human text, unchanged

        # A message that reads like violations but comes without details names no field.
        class Bare(grpc.RpcError):
            def code(self):
                return grpc.StatusCode.INVALID_ARGUMENT

            def details(self):
                return "num_clumps: 0 is outside [1, 200000]; seed: bad"

            def trailing_metadata(self):
                return ()
        e = triax.errors.from_rpc_error(Bare(), self.client.server)
        self.assertIsInstance(e, triax.InvalidArgument)
        self.assertEqual(e.violations, [])

    def test_short_id_prefixes(self):
        if len(self.client.jobs()) < 2:
            self.client.submit(TINY)  # so that "j-" is ambiguous
        ids = list(self.client.jobs()["id"])
        n = 3
        while sum(i.startswith(self.job_id[:n]) for i in ids) > 1:
            n += 1
        self.assertEqual(self.client.job(self.job_id[:n]).id, self.job_id)
        self.assertEqual(self.client.job(self.job_id[2:n]).id, self.job_id)  # without j-
        self.assertEqual(len(self.client.samples(self.job_id[:n])), len(self.watched))
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.job("j-")
        self.assertIn("is ambiguous: %d jobs start with it" % len(ids), str(cm.exception))
        with self.assertRaises(triax.NotFound):
            self.client.job("j-zzzz")

    def test_not_found_and_no_daemon(self):
        with self.assertRaises(triax.NotFound):
            self.client.job("j-000000000000")
        with self.assertRaises(triax.NotFound):
            self.client.samples("j-000000000000")
        with triax.Client(server="127.0.0.1:1", timeout=5) as c:
            with self.assertRaises(triax.Unavailable) as cm:
                c.info()
        self.assertIn("cannot reach triaxd at 127.0.0.1:1", str(cm.exception))
        self.assertIsInstance(cm.exception, ConnectionError)

    def test_jobs_table_and_filters(self):
        df = self.client.jobs()
        row = df[df["id"] == self.job_id].iloc[0]
        self.assertEqual(row["state"], "JOB_STATE_COMPLETED")
        self.assertEqual(row["num_clumps"], 60)
        self.assertEqual(row["confining_pressure_pa"], 100e3)  # the resolved default
        self.assertEqual(row["shear.stop_strain"], 0.05)
        self.assertEqual(row["name"], "python client test")
        job = self.client.job(self.job_id)
        self.assertEqual(row["result.e_crit"], job.result.e_crit)
        self.assertEqual(df.attrs["units"]["confining_pressure_pa"], "Pa")
        self.assertEqual(df.attrs["units"]["result.q_crit_pa"], "Pa")
        self.assertIn(self.job_id, list(self.client.jobs(state="completed")["id"]))
        self.assertNotIn(self.job_id, list(self.client.jobs(state="queued")["id"]))
        self.assertIn(self.job_id, list(self.client.jobs(num_clumps=60,
                                                         confining_pressure_pa="100kPa")["id"]))
        self.assertNotIn(self.job_id, list(self.client.jobs(shear__stop_strain=0.1)["id"]))
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.jobs(num_clump=60)
        self.assertEqual(cm.exception.fields, ["num_clump"])
        with self.assertRaises(triax.InvalidArgument):
            self.client.jobs(state="finished")

    def test_campaign_and_analyses_over_any_selection(self):
        sub = self.client.submit_campaign(
            name="py campaign", base=TINY,
            axes={"confining_pressure_pa": ["20kPa", "100kPa"]})
        self.assertEqual(len(sub.job_ids), 2)
        done = self.client.wait_campaign(sub.id, timeout=300)
        self.assertEqual(done.completed, 2, self.client.jobs(campaign=sub.id)[["id", "error"]])
        self.assertEqual(self.client.campaign(sub.id).total, 2)
        jobs = self.client.jobs(campaign=sub.id)
        self.assertEqual(sorted(jobs["confining_pressure_pa"]), [20e3, 100e3])
        self.assertIn(sub.id, list(self.client.campaigns()["id"]))
        # The whole campaign.
        pts = self.client.analyze("csl", campaigns=sub.id)
        self.assertEqual(pts.attrs["table"], "critical_points")
        self.assertEqual(sorted(pts["job"]), sorted(sub.job_ids))
        self.assertEqual(pts.attrs["units"]["p_crit"], "kPa")
        self.assertEqual(pts.attrs["symbols"]["e_wor_crit"], "e_WOR,crit")
        # Any selection: the campaign's 20 kPa job and the lone job, by a jobs() filter.
        sel = self.client.jobs(state="completed", confining_pressure_pa=["20kPa"])
        sel = pd.concat([sel, self.client.jobs(name="python client test")])
        self.assertEqual(len(sel), 2)
        pts = self.client.analyze("csl", jobs=sel)
        self.assertEqual(sorted(pts["job"]), sorted(sel["id"]))
        self.assertEqual(sorted(pts["p_c"]), [20.0, 100.0])
        a = self.client.analysis("stability", sub.id, jobs=[self.job_id])
        self.assertIn("selected by id", a.title)
        with self.assertRaises(triax.NotFound) as cm:
            self.client.analyze("csl", jobs=["j-000000000000"])
        self.assertIn("job_ids[0]", cm.exception.message)
        with self.assertRaises(triax.InvalidArgument) as cm:
            self.client.analyze("csl")
        self.assertIn("campaign_id", cm.exception.fields)
        with self.assertRaises(triax.InvalidArgument):
            self.client.analyze("cls", campaigns=sub.id)


class TokenTest(unittest.TestCase):
    def test_token(self):
        tmp = tempfile.mkdtemp(prefix="triax_py_token_")
        tf = os.path.join(tmp, "token.txt")
        with open(tf, "w") as f:
            f.write("py-s3cret\n")
        d = Daemon(tmp, "token", ["--token-file", tf])
        try:
            with triax.Client(server=d.address) as c:
                with self.assertRaises(triax.Unauthenticated):
                    c.info()
            with triax.Client(server=d.address, token="wrong") as c:
                with self.assertRaises(triax.Unauthenticated):
                    c.submit(TINY)
            with triax.Client(server=d.address, token="py-s3cret") as c:
                self.assertEqual(c.info().workers, 2)
                jid = c.submit(TINY)
                self.assertEqual(triax.state_name(c.wait(jid, timeout=120)), "COMPLETED")
                self.assertGreater(len(c.samples(jid)), 5)
            old = os.environ.get("TRIAX_TOKEN")
            os.environ["TRIAX_TOKEN"] = "py-s3cret"
            try:
                with triax.Client(server=d.address) as c:  # $TRIAX_TOKEN
                    self.assertEqual(c.job(jid).id, jid)
            finally:
                if old is None:
                    del os.environ["TRIAX_TOKEN"]
                else:
                    os.environ["TRIAX_TOKEN"] = old
        finally:
            d.stop()


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--triaxd", required=True)
    ap.add_argument("--triax", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)

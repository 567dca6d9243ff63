"""triax.Client: drive a triaxd from Python and get its data as pandas DataFrames.

The messages are the API's own (``triax.v1.triax_pb2``, generated from proto/ at build time);
tables are DataFrames whose columns are the proto field names, with their units in
``df.attrs['units']`` (and, for analyses, the symbol and description of each column).
"""
import difflib
import math
import os

import grpc
import pandas as pd

from . import errors
from .errors import FieldViolation, InvalidArgument
from .spec import (enum_short, enum_value, field_paths, field_value, parse_pressure, to_message,
                   unit_of)
from .v1 import analysis_pb2, triax_pb2, triax_pb2_grpc

DEFAULT_SERVER = "127.0.0.1:50051"
_PAGE = 1000
_SAMPLE_PAGE = 100000

# The column order of the samples frame: the Sample message's fields (as `triax export`'s CSV).
SAMPLE_COLUMNS = [f.name for f in triax_pb2.Sample.DESCRIPTOR.fields]


def _units(names_fields):
    return {name: unit_of(name, f) for name, f in names_fields}


def samples_frame(samples):
    """A DataFrame of Sample messages: one column per Sample field, in the proto's order (the
    columns of `triax export --format csv`); phase by its proto name; e_wor and z_m NaN where
    undefined; 64-bit integers as int64. Units in ``df.attrs['units']``."""
    fields = triax_pb2.Sample.DESCRIPTOR.fields
    cols = {}
    for f in fields:
        if f.cpp_type == f.CPPTYPE_ENUM:
            names = f.enum_type.values_by_number
            cols[f.name] = pd.Series([names[getattr(s, f.name)].name for s in samples],
                                     dtype=object)
        elif f.has_presence:
            cols[f.name] = pd.Series([getattr(s, f.name) if s.HasField(f.name) else math.nan
                                      for s in samples], dtype="float64")
        elif f.cpp_type in (f.CPPTYPE_INT64, f.CPPTYPE_INT32):
            cols[f.name] = pd.Series([getattr(s, f.name) for s in samples], dtype="int64")
        else:
            cols[f.name] = pd.Series([getattr(s, f.name) for s in samples], dtype="float64")
    df = pd.DataFrame(cols, columns=SAMPLE_COLUMNS)
    df.attrs["units"] = _units((f.name, f) for f in fields)
    df.attrs["message"] = "triax.v1.Sample"
    return df


_JOB_TOP = ["id", "state", "name", "campaign_id", "failure_reason", "error", "created_unix_ms",
            "started_unix_ms", "finished_unix_ms", "num_samples", "progress", "eta_s"]
_SPEC_PATHS = [(p, f) for p, f in field_paths(triax_pb2.JobSpec.DESCRIPTOR)
               if p not in ("name", "campaign_id")]
_RESULT_PATHS = [("result." + p, f) for p, f in field_paths(triax_pb2.JobResult.DESCRIPTOR)]


def _get_path(msg, path):
    parts = path.split(".")
    for p in parts[:-1]:
        msg = getattr(msg, p)
    return field_value(msg, msg.DESCRIPTOR.fields_by_name[parts[-1]])


def jobs_frame(jobs):
    """A DataFrame of Job messages, one row each: the Job's own fields (id, state by its proto
    name, name, campaign_id, ...), then every field of the resolved spec by its dotted path
    ('num_clumps', 'confining_pressure_pa', 'compaction.friction_deg', 'shear.inertial_number',
    ...; the paths of `campaign submit --set`), then the result's ('result.e0',
    'result.e_crit', ..., NaN unless COMPLETED). Units in ``df.attrs['units']``."""
    jd = triax_pb2.Job.DESCRIPTOR
    rows = []
    for j in jobs:
        row = {}
        for name in _JOB_TOP:
            if name in ("name", "campaign_id"):
                row[name] = getattr(j.spec, name)
            else:
                row[name] = field_value(j, jd.fields_by_name[name])
        for p, _ in _SPEC_PATHS:
            row[p] = _get_path(j.spec, p)
        done = j.state == triax_pb2.JOB_STATE_COMPLETED and j.HasField("result")
        for p, _ in _RESULT_PATHS:
            row[p] = _get_path(j, p) if done else None
        rows.append(row)
    cols = _JOB_TOP + [p for p, _ in _SPEC_PATHS] + [p for p, _ in _RESULT_PATHS]
    df = pd.DataFrame(rows, columns=cols)
    for p, f in _SPEC_PATHS + _RESULT_PATHS:
        if f.cpp_type in (f.CPPTYPE_DOUBLE, f.CPPTYPE_FLOAT):
            df[p] = df[p].astype("float64")
        elif f.cpp_type in (f.CPPTYPE_INT64, f.CPPTYPE_INT32, f.CPPTYPE_UINT64, f.CPPTYPE_UINT32):
            if df[p].notna().all():
                df[p] = df[p].astype("int64")
            else:
                df[p] = df[p].astype("Int64")
    units = _units((n, jd.fields_by_name[n] if n in jd.fields_by_name else
                    triax_pb2.JobSpec.DESCRIPTOR.fields_by_name[n]) for n in _JOB_TOP)
    units.update(_units(_SPEC_PATHS + _RESULT_PATHS))
    df.attrs["units"] = units
    df.attrs["message"] = "triax.v1.Job"
    return df


def _cell(v):
    k = v.WhichOneof("kind")
    if k == "number":
        return v.number
    if k == "text":
        return v.text
    return None


def table_frame(table, report=None):
    """One AnalysisTable as a DataFrame: its columns by name (numbers float64, NaN where
    missing; text columns, those without a unit, as objects), with ``attrs`` 'units',
    'symbols', 'descriptions', 'table', 'title' (and the report's 'notes')."""
    names = [c.name for c in table.columns]
    data = {}
    for i, c in enumerate(table.columns):
        vals = [_cell(r.cells[i]) if i < len(r.cells) else None for r in table.rows]
        if c.unit:
            data[c.name] = pd.Series([math.nan if v is None or isinstance(v, str) else v
                                      for v in vals], dtype="float64")
        else:
            data[c.name] = pd.Series(vals, dtype=object)
    df = pd.DataFrame(data, columns=names)
    df.attrs["table"] = table.name
    df.attrs["title"] = table.title
    df.attrs["units"] = {c.name: c.unit for c in table.columns}
    df.attrs["symbols"] = {c.name: c.symbol or c.name for c in table.columns}
    df.attrs["descriptions"] = {c.name: c.description for c in table.columns}
    if report is not None:
        df.attrs["notes"] = list(report.notes)
        df.attrs["report_title"] = report.title
    return df


class Analysis:
    """A whole AnalysisReport: ``tables`` (name -> DataFrame, in the report's order), ``fits``
    (a DataFrame, one row per AnalysisFit), ``notes``, ``title`` and the ``report`` message."""

    def __init__(self, report):
        self.report = report
        self.title = report.title
        self.notes = list(report.notes)
        self.tables = {t.name: table_frame(t, report) for t in report.tables}
        fit_fields = [f.name for f in analysis_pb2.AnalysisFit.DESCRIPTOR.fields]
        self.fits = pd.DataFrame([{n: getattr(f, n) for n in fit_fields} for f in report.fits],
                                 columns=fit_fields)

    def __repr__(self):
        return "<Analysis %r: tables %s, %d fits>" % (self.title, list(self.tables),
                                                      len(self.fits))


def _ids(jobs):
    """Job ids from a list/tuple/set of ids, a str, a Series or a DataFrame with an 'id' column."""
    if jobs is None:
        return []
    if isinstance(jobs, str):
        return [jobs]
    if isinstance(jobs, pd.DataFrame):
        if "id" not in jobs.columns:
            raise InvalidArgument("job_ids: the DataFrame has no 'id' column",
                                  [FieldViolation("job_ids", "the DataFrame has no 'id' column")])
        jobs = jobs["id"]
    return [str(j) for j in jobs]


def _state(value):
    try:
        return enum_value(triax_pb2.JobState.DESCRIPTOR, value)
    except ValueError as e:
        raise InvalidArgument("state: %s" % e) from None


class Client:
    """A connection to one triaxd.

    ``server`` HOST:PORT (default $TRIAX_SERVER, else 127.0.0.1:50051); ``token`` the daemon's
    token (default $TRIAX_TOKEN), sent as "authorization: Bearer TOKEN"; ``ca_file`` PEM roots
    for TLS; ``timeout`` seconds per unary call. Usable as a context manager (closes the
    channel). Every failed call raises a :class:`triax.errors.TriaxError` subclass.
    """

    def __init__(self, server=None, token=None, ca_file=None, timeout=30.0):
        self.server = server or os.environ.get("TRIAX_SERVER") or DEFAULT_SERVER
        token = os.environ.get("TRIAX_TOKEN", "") if token is None else token
        self._metadata = (("authorization", "Bearer " + token),) if token else ()
        self.timeout = timeout
        options = [("grpc.max_receive_message_length", 256 << 20)]
        if ca_file:
            with open(ca_file, "rb") as f:
                creds = grpc.ssl_channel_credentials(root_certificates=f.read())
            self._channel = grpc.secure_channel(self.server, creds, options)
        else:
            self._channel = grpc.insecure_channel(self.server, options)
        self._stub = triax_pb2_grpc.TriaxStub(self._channel)

    # ---- plumbing
    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request, timeout=None):
        try:
            return getattr(self._stub, method)(request, metadata=self._metadata,
                                               timeout=timeout or self.timeout)
        except grpc.RpcError as e:
            raise errors.from_rpc_error(e, self.server) from None

    # ---- short ids (as the CLI, as git takes a short hash)
    def resolve_job_id(self, prefix):
        """The one job id that starts with ``prefix`` ('j-3236' or '3236'); a whole id as it
        is. NotFound when none does, InvalidArgument naming the candidates when several do."""
        return self._resolve(prefix, "j", lambda: [j.id for j in self.job_messages()], "job")

    def resolve_campaign_id(self, prefix):
        """As resolve_job_id, over campaigns ('c-...')."""
        return self._resolve(prefix, "c", lambda: list(self.campaigns()["id"]), "campaign")

    @staticmethod
    def _whole(i, kind):
        return (isinstance(i, str) and len(i) == 14 and i.startswith(kind + "-") and
                all(c in "0123456789abcdefABCDEF" for c in i[2:]))

    def _resolve(self, prefix, kind, all_ids, what):
        if not isinstance(prefix, str) or not prefix or self._whole(prefix, kind):
            return prefix
        p = prefix if prefix.startswith(kind + "-") else kind + "-" + prefix
        found = [i for i in all_ids() if i.startswith(p)]
        if len(found) == 1:
            return found[0]
        if not found:
            raise errors.NotFound("NOT_FOUND", "no %s id starts with %s" % (what, prefix))
        raise InvalidArgument("%s is ambiguous: %d %ss start with it (%s); give more of the id"
                              % (prefix, len(found), what, ", ".join(found[:5])), [])

    # ---- jobs
    def info(self):
        """The daemon's ServerInfo (version, workers, queue)."""
        return self._call("GetServerInfo", triax_pb2.GetServerInfoRequest())

    def submit(self, spec=None, **fields):
        """Stores and queues one job; returns its id. ``spec``: a JobSpec or a dict of its
        fields (see triax.spec: nested or dotted paths, pressures with units); ``fields`` are
        more fields on top, with '__' for '.' (``shear__stop_strain=0.1``)."""
        msg = to_message(spec, triax_pb2.JobSpec)
        if fields:
            msg.MergeFrom(to_message({k.replace("__", "."): v for k, v in fields.items()},
                                     triax_pb2.JobSpec))
        return self._call("SubmitJob", triax_pb2.SubmitJobRequest(spec=msg)).id

    def job(self, job_id):
        """The Job message (state, resolved spec, result, progress)."""
        return self._call("GetJob", triax_pb2.GetJobRequest(id=self.resolve_job_id(job_id)))

    def cancel(self, job_id):
        """Cancels a queued job or asks a running one to stop; returns the Job as answered."""
        return self._call("CancelJob", triax_pb2.CancelJobRequest(id=self.resolve_job_id(job_id)))

    def watch(self, job_id, from_seq=0, timeout=None):
        """A generator of the job's Sample messages: the stored ones from ``from_seq``, then live
        ones, until the job ends. To resume after an interruption, call it again with
        ``from_seq = last.seq + 1``: no sample is missed or repeated. The generator's return
        value (``StopIteration.value``, or ``yield from``) is the final Job; ``job(id)`` gives
        it too. ``timeout``: seconds for the whole stream (default none)."""
        job_id = self.resolve_job_id(job_id)
        req = triax_pb2.WatchJobRequest(id=job_id, from_seq=from_seq)
        call = self._stub.WatchJob(req, metadata=self._metadata, timeout=timeout)
        final = None
        try:
            for ev in call:
                kind = ev.WhichOneof("event")
                if kind == "sample":
                    yield ev.sample
                elif kind == "job":
                    final = ev.job
        except grpc.RpcError as e:
            raise errors.from_rpc_error(e, self.server) from None
        finally:
            call.cancel()
        return final

    def wait(self, job_id, timeout=None):
        """Blocks until the job has ended; returns its final Job (live samples not kept)."""
        start = self.job(job_id).num_samples
        gen = self.watch(job_id, from_seq=start, timeout=timeout)
        while True:
            try:
                next(gen)
            except StopIteration as stop:
                return stop.value if stop.value is not None else self.job(job_id)

    def samples(self, job_id, from_seq=0):
        """Every stored sample of the job from ``from_seq`` as a DataFrame: the columns and
        values of `triax export ID --format csv` (see samples_frame), units in attrs."""
        job_id = self.resolve_job_id(job_id)
        out = []
        while True:
            page = self._call("GetSamples", triax_pb2.GetSamplesRequest(
                id=job_id, from_seq=from_seq + len(out), limit=_SAMPLE_PAGE), timeout=120)
            out.extend(page.samples)
            if len(page.samples) < _SAMPLE_PAGE:
                break
        df = samples_frame(out)
        df.attrs["job_id"] = job_id
        return df

    def job_messages(self, state=None, campaign=None):
        """Every Job message (oldest first), optionally of one state and/or campaign."""
        req = triax_pb2.ListJobsRequest(page_size=_PAGE)
        if state is not None:
            req.state = _state(state)
        if campaign:
            req.campaign_id = campaign
        out = []
        while True:
            resp = self._call("ListJobs", req)
            out.extend(resp.jobs)
            if not resp.next_page_token:
                return out
            req.page_token = resp.next_page_token

    def jobs(self, state=None, campaign=None, **spec_filters):
        """The job table as a DataFrame (see jobs_frame for the columns), oldest first.

        ``state``: 'completed', 'COMPLETED' or 'JOB_STATE_COMPLETED' (or a list of them);
        ``campaign``: a campaign id; any other keyword is a column of the table: a field of
        the resolved spec by its path, '__' for '.' (``num_clumps=200``,
        ``compaction__friction_deg=27``, ``confining_pressure_pa='40kPa'``), the job's own
        (``name='...'``) or the result's (``result__e0=...``), matched by equality or, given
        a list, membership. An unknown column raises InvalidArgument naming it.
        """
        states = None
        if isinstance(state, (list, tuple, set)):
            states = {_state(s) for s in state}
            state = None
        msgs = self.job_messages(state=state, campaign=campaign)
        if states is not None:
            msgs = [j for j in msgs if j.state in states]
        df = jobs_frame(msgs)
        cols = {p: f for p, f in _SPEC_PATHS + _RESULT_PATHS}
        jd = triax_pb2.Job.DESCRIPTOR
        for n in _JOB_TOP:
            cols[n] = jd.fields_by_name.get(n) or triax_pb2.JobSpec.DESCRIPTOR.fields_by_name[n]
        bad = []
        for key, want in spec_filters.items():
            path = key.replace("__", ".")
            f = cols.get(path)
            if f is None:
                close = difflib.get_close_matches(path, list(cols), n=1, cutoff=0.6)
                bad.append(FieldViolation(path, "no such column (a JobSpec field by its path, "
                                          "a Job field, or result.*)" +
                                          ("; did you mean %s?" % close[0] if close else "")))
                continue
            wants = list(want) if isinstance(want, (list, tuple, set)) else [want]
            try:
                if path.endswith("_pa"):
                    wants = [parse_pressure(w) for w in wants]
                elif f.cpp_type == f.CPPTYPE_ENUM:
                    wants = [f.enum_type.values_by_number[enum_value(f.enum_type, w)].name
                             for w in wants]
            except ValueError as e:
                bad.append(FieldViolation(path, str(e)))
                continue
            df = df[df[path].isin(wants)]
        if bad:
            raise InvalidArgument("; ".join("%s: %s" % v for v in bad), bad)
        attrs = df.attrs
        df = df.reset_index(drop=True)
        df.attrs = attrs
        return df

    # ---- campaigns
    def submit_campaign(self, preset=None, *, base=None, axes=None, mode=None, scale=None,
                        name=None, request=None):
        """Stores and queues a campaign in one transaction; returns the SubmitCampaignResponse
        (``.id``, ``.job_ids``, ``.description``).

        ``preset``: 's1', 's2', 'speed-accuracy', 'stability' (or None: base + axes);
        ``base``: a JobSpec or dict (a preset's base overridden by the fields set);
        ``axes``: {field: [values]} (pressures may carry units) or a list of
        {'field': ..., 'values': [...]}; ``mode``: 'cross' or 'one-at-a-time' (or the proto
        name); ``scale`` (0, 1] for a preset; or ``request``: a whole SubmitCampaignRequest
        (message or dict), the others then left out."""
        if request is not None:
            req = to_message(request, triax_pb2.SubmitCampaignRequest)
        else:
            d = {"name": name, "preset": preset, "scale": scale, "base": base}
            if axes is not None:
                if isinstance(axes, dict):
                    d["axes"] = [{"field": k, "values": list(v)} for k, v in axes.items()]
                else:
                    d["axes"] = list(axes)
            if mode is not None:
                d["mode"] = {"cross": "SWEEP_MODE_CROSS_PRODUCT"}.get(mode, mode)
            d = {k: v for k, v in d.items() if v is not None}
            axes_in = d.pop("axes", None)
            req = to_message(d, triax_pb2.SubmitCampaignRequest)
            bad = []
            for i, a in enumerate(axes_in or []):
                if isinstance(a, triax_pb2.SweepAxis):
                    req.axes.add().CopyFrom(a)
                    continue
                if not isinstance(a, dict) or "field" not in a:
                    bad.append(FieldViolation("axes[%d]" % i, "%r is not {'field', 'values'}" %
                                              (a,)))
                    continue
                ax = req.axes.add(field=str(a["field"]))
                for k, v in enumerate(a.get("values", [])):
                    try:
                        ax.values.append(parse_pressure(v) if ax.field.replace("-", "_").endswith(
                            "pressure_pa") or ax.field in ("pressure", "pc") else float(v))
                    except (ValueError, TypeError) as e:
                        bad.append(FieldViolation("axes[%d].values[%d]" % (i, k), str(e)))
            if bad:
                raise InvalidArgument("; ".join("%s: %s" % v for v in bad), bad)
        return self._call("SubmitCampaign", req, timeout=max(self.timeout, 120))

    def campaign(self, campaign_id):
        """The Campaign message: what was submitted, its jobs counted by state, progress, ETA.
        Its jobs as a DataFrame: ``jobs(campaign=id)``."""
        return self._call("GetCampaign",
                          triax_pb2.GetCampaignRequest(id=self.resolve_campaign_id(campaign_id)))

    def campaigns(self):
        """Every campaign as a DataFrame (the Campaign fields but the request, oldest first)."""
        req = triax_pb2.ListCampaignsRequest(page_size=_PAGE)
        out = []
        while True:
            resp = self._call("ListCampaigns", req)
            out.extend(resp.campaigns)
            if not resp.next_page_token:
                break
            req.page_token = resp.next_page_token
        fields = [f for f in triax_pb2.Campaign.DESCRIPTOR.fields if f.name != "request"]
        df = pd.DataFrame([{f.name: field_value(c, f) for f in fields} for c in out],
                          columns=[f.name for f in fields])
        df.attrs["units"] = _units((f.name, f) for f in fields)
        return df

    def wait_campaign(self, campaign_id, timeout=None):
        """Blocks until every job of the campaign has ended; returns the final Campaign."""
        campaign_id = self.resolve_campaign_id(campaign_id)
        call = self._stub.WatchCampaign(triax_pb2.WatchCampaignRequest(id=campaign_id),
                                        metadata=self._metadata, timeout=timeout)
        last = None
        try:
            for ev in call:
                last = ev.campaign
        except grpc.RpcError as e:
            raise errors.from_rpc_error(e, self.server) from None
        return self.campaign(campaign_id) if last is None else last

    # ---- analyses
    def analysis(self, kind, campaigns=None, jobs=None, *, reference=None, grid_step=0.0,
                 grid_eps_max=0.0, split_pressure=None, max_curve_points=0):
        """One of the study's analyses (docs/analyses.md), by the daemon, as an
        :class:`Analysis` (every table as a DataFrame, the fits, the notes).

        ``kind``: 'compaction', 'csl', 'rattlers', 'rve', 'speed-accuracy', 'stability';
        ``campaigns``: an id or a list of ids (analysed together); ``jobs``: job ids (a list,
        a Series, or a DataFrame from ``jobs()``, e.g. filtered), with the campaigns' or
        alone: any selection of jobs. ``split_pressure`` (csl, rattlers): Pa or '40kPa'."""
        try:
            k = enum_value(analysis_pb2.AnalysisKind.DESCRIPTOR, kind)
        except ValueError as e:
            raise InvalidArgument("kind: %s" % e) from None
        cids = [campaigns] if isinstance(campaigns, str) else list(campaigns or [])
        cids = [self.resolve_campaign_id(c) for c in cids]
        req = analysis_pb2.AnalyzeRequest(kind=k, job_ids=[self.resolve_job_id(j) for j in _ids(jobs)],
                                          grid_step=grid_step, grid_eps_max=grid_eps_max,
                                          max_curve_points=max_curve_points)
        if cids:
            req.campaign_id = cids[0]
            req.more_campaign_ids.extend(cids[1:])
        if reference:
            req.reference_job_id = self.resolve_job_id(reference)
        if split_pressure is not None:
            try:
                req.split_pressure_pa = parse_pressure(split_pressure)
            except ValueError as e:
                raise InvalidArgument("split_pressure_pa: %s" % e) from None
        return Analysis(self._call("Analyze", req, timeout=max(self.timeout, 300)))

    def analyze(self, kind, campaigns=None, jobs=None, *, table=None, **options):
        """The analysis's main table (its first; or ``table`` by name) as a DataFrame, with
        units, symbols and descriptions in ``df.attrs``; the fits as ``df.attrs['fits']`` (a
        list of dicts). The arguments are analysis()'s."""
        a = self.analysis(kind, campaigns, jobs, **options)
        if not a.tables:
            raise errors.TriaxError("NOT_FOUND", "the %s analysis returned no table" % kind)
        name = table or next(iter(a.tables))
        if name not in a.tables:
            raise InvalidArgument("table: no table %r in the %s analysis (it has %s)" %
                                  (name, kind, ", ".join(a.tables)))
        df = a.tables[name]
        df.attrs["fits"] = a.fits.to_dict("records")
        return df

    def __repr__(self):
        return "triax.Client(server=%r)" % self.server


def state_name(job):
    """'COMPLETED' for a Job (or JobState number)."""
    n = job.state if hasattr(job, "state") else job
    return enum_short(triax_pb2.JobState.DESCRIPTOR, n)

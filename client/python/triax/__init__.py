"""triax: the Python client of triaxd (DEM triaxial tests as a service).

    import triax
    c = triax.Client()                      # $TRIAX_SERVER / $TRIAX_TOKEN, else 127.0.0.1:50051
    jid = c.submit({"num_clumps": 200, "confining_pressure_pa": "40kPa",
                    "shear": {"inertial_number": 5e-3, "stop_strain": 0.1}})
    for s in c.watch(jid):                  # Sample messages, live, until the job ends
        print(s.eps_ax, s.q_pa)
    df = c.samples(jid)                     # DataFrame: the columns of `triax export` (CSV)
    c.jobs(state="completed", num_clumps=200)      # the job table, filtered by any spec field
    c.analyze("csl", campaigns="c-...")    # an analysis table, units in df.attrs["units"]

Built on Debian's python3-grpcio, python3-protobuf and python3-pandas; the messages are
generated from proto/ at build time (``triax.v1.triax_pb2``). Errors raise
:class:`triax.errors.TriaxError` subclasses; an INVALID_ARGUMENT carries ``violations``.
"""
from . import errors
from .client import Analysis, Client, jobs_frame, samples_frame, state_name, table_frame
from .errors import (FailedPrecondition, FieldViolation, InvalidArgument, NotFound,
                     ResourceExhausted, TriaxError, Unauthenticated, Unavailable)
from .spec import parse_pressure, to_message
from .v1 import analysis_pb2, triax_pb2

__all__ = [
    "Analysis", "Client", "FailedPrecondition", "FieldViolation", "InvalidArgument", "NotFound",
    "ResourceExhausted", "TriaxError", "Unauthenticated", "Unavailable", "analysis_pb2",
    "errors", "jobs_frame", "parse_pressure", "samples_frame", "state_name", "table_frame",
    "to_message", "triax_pb2",
]

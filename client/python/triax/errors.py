"""The client's exceptions: one per gRPC status a caller handles differently, each carrying
the daemon's message and, for INVALID_ARGUMENT, the field violations it names.

The daemon names every bad field as ``path: what is wrong`` and joins several with ``; ``
(e.g. ``confining_pressure_pa: -5 is outside (0, 1e+08]; num_clumps: 0 is outside [1,
200000]``); :attr:`InvalidArgument.violations` is that list, parsed, and the client's own
checks of a spec dict (an unknown field, a wrong type, a pressure without a unit) raise the
same exception before anything is sent.
"""
import collections
import re

import grpc

FieldViolation = collections.namedtuple("FieldViolation", ["field", "description"])
FieldViolation.__doc__ = "One bad field: its proto path (e.g. 'shear.stop_strain') and why."

_VIOLATION = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.\[\]-]*): (.+)$", re.S)


def parse_violations(message):
    """The ``field: description`` parts of a daemon message joined by '; ' (others: field '')."""
    out = []
    for part in message.split("; "):
        m = _VIOLATION.match(part)
        if m:
            out.append(FieldViolation(m.group(1), m.group(2).strip()))
        elif part.strip():
            out.append(FieldViolation("", part.strip()))
    return out


class TriaxError(Exception):
    """Any failed call. ``code`` is the gRPC status name ('NOT_FOUND', ...), ``message`` the
    daemon's text."""

    def __init__(self, code, message):
        super().__init__("%s: %s" % (code, message))
        self.code = code
        self.message = message


class InvalidArgument(TriaxError, ValueError):
    """A request the daemon (or the client's own check) refused; ``violations`` lists the
    fields named, as :class:`FieldViolation` (field, description)."""

    def __init__(self, message, violations=None):
        super().__init__("INVALID_ARGUMENT", message)
        self.violations = list(violations) if violations is not None else parse_violations(message)

    @property
    def fields(self):
        """The names of the bad fields, in the order given."""
        return [v.field for v in self.violations if v.field]


class NotFound(TriaxError, LookupError):
    """An unknown job, campaign or snapshot."""


class Unauthenticated(TriaxError, PermissionError):
    """The daemon has a token and the call carried none or another one."""


class Unavailable(TriaxError, ConnectionError):
    """The daemon cannot be reached (not running, wrong address, TLS mismatch)."""


class FailedPrecondition(TriaxError):
    """E.g. cancelling a job that has already ended; an analysis without its reference."""


class ResourceExhausted(TriaxError):
    """The daemon's queue is full."""


_BY_CODE = {
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.PERMISSION_DENIED: Unauthenticated,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
}


# gRPC's own connection failures (as the CLI's IsUnreachable), not the daemon's UNAVAILABLE
# answers ("the daemon is shutting down"), which keep their message.
_UNREACHABLE = ("failed to connect", "Failed to connect", "Connection refused",
                "DNS resolution failed", "connections to all backends failing", "Socket closed",
                "Connection reset", "Name or service not known", "No route to host")


def from_rpc_error(err, server):
    """The exception for a grpc.RpcError raised by a call to ``server``."""
    code = err.code() if hasattr(err, "code") else grpc.StatusCode.UNKNOWN
    details = (err.details() if hasattr(err, "details") else None) or str(err)
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        return InvalidArgument(details)
    if code == grpc.StatusCode.UNAVAILABLE and any(p in details for p in _UNREACHABLE):
        return Unavailable("UNAVAILABLE",
                           "cannot reach triaxd at %s \u2014 is it running? (`triaxd &`)" % server)
    cls = _BY_CODE.get(code, TriaxError)
    return cls(code.name if code is not None else "UNKNOWN", details)

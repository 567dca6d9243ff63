"""The client's exceptions: one per gRPC status a caller handles differently, each carrying
the daemon's message and, for INVALID_ARGUMENT, the field violations it names.

The daemon sends every bad field as data: the status details (the ``grpc-status-details-bin``
trailer) hold a serialized ``google.rpc.Status`` whose details carry a ``google.rpc.BadRequest``
with one ``FieldViolation`` (field path, description) per bad field.
:attr:`InvalidArgument.violations` is that list, read from the details, never from the message
(which is for humans: the same violations as ``path: what is wrong`` joined by ``; ``). The
client's own checks of a spec dict (an unknown field, a wrong type, a pressure without a unit)
raise the same exception, with their violations, before anything is sent.
"""
import collections

import grpc

FieldViolation = collections.namedtuple("FieldViolation", ["field", "description"])
FieldViolation.__doc__ = "One bad field: its proto path (e.g. 'shear.stop_strain') and why."

_DETAILS_KEY = "grpc-status-details-bin"
_BAD_REQUEST_URL = "type.googleapis.com/google.rpc.BadRequest"


def violations_from_details(details_bin):
    """The field violations of a serialized google.rpc.Status (the bytes of the
    ``grpc-status-details-bin`` trailer): those of each google.rpc.BadRequest in its details,
    in order; [] when there is none."""
    if not details_bin:
        return []
    # Generated at build time from proto/google/rpc (wire-compatible copies of googleapis').
    from google.rpc import error_details_pb2, status_pb2
    st = status_pb2.Status()
    st.ParseFromString(details_bin)
    out = []
    for any_msg in st.details:
        if any_msg.type_url != _BAD_REQUEST_URL:
            continue
        br = error_details_pb2.BadRequest()
        br.ParseFromString(any_msg.value)
        out.extend(FieldViolation(v.field, v.description) for v in br.field_violations)
    return out


def _details_bin(err):
    """The ``grpc-status-details-bin`` trailer of a grpc.RpcError, or None."""
    try:
        md = err.trailing_metadata() if hasattr(err, "trailing_metadata") else None
    except Exception:  # noqa: BLE001 - an error without a call behind it
        md = None
    for key, value in md or ():
        if key == _DETAILS_KEY:
            return value
    return None


class TriaxError(Exception):
    """Any failed call. ``code`` is the gRPC status name ('NOT_FOUND', ...), ``message`` the
    daemon's text."""

    def __init__(self, code, message):
        super().__init__("%s: %s" % (code, message))
        self.code = code
        self.message = message


class InvalidArgument(TriaxError, ValueError):
    """A request the daemon (or the client's own check) refused; ``violations`` lists the
    fields named, as :class:`FieldViolation` (field, description): from the status details
    for the daemon's refusals, [] when it named no field."""

    def __init__(self, message, violations=None):
        super().__init__("INVALID_ARGUMENT", message)
        self.violations = list(violations) if violations is not None else []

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
        return InvalidArgument(details, violations_from_details(_details_bin(err)))
    if code == grpc.StatusCode.UNAVAILABLE and any(p in details for p in _UNREACHABLE):
        return Unavailable("UNAVAILABLE",
                           "cannot reach triaxd at %s \u2014 is it running? (`triaxd &`)" % server)
    cls = _BY_CODE.get(code, TriaxError)
    return cls(code.name if code is not None else "UNKNOWN", details)

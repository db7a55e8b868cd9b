"""ferret's errors as Python exceptions: every failed call raises a FerretError (or one of its
subclasses, one per status code a client acts on) with the gRPC status code and message."""

import re

import grpc


class FerretError(Exception):
    """A call the server (or the transport) refused; `code` is a grpc.StatusCode."""

    def __init__(self, code, message):
        super().__init__(f"{code.name}: {message}")
        self.code = code
        self.message = message


class InvalidArgument(FerretError):
    """The request is wrong and resending it cannot help (a NaN pose, a malformed image)."""


class NotFound(FerretError):
    """No such session (or it was evicted after its close)."""


class FailedPrecondition(FerretError):
    """The session cannot take this now: paused, done, closed or failed to restore."""


class OutOfOrder(FerretError):
    """ABORTED: the sequence number is not the one the server expects (`expected_sequence`)."""

    def __init__(self, code, message, expected_sequence=0):
        super().__init__(code, message)
        self.expected_sequence = expected_sequence


class ResourceExhausted(FerretError):
    """A server limit was reached (sessions, queued steps, message size)."""


class Unavailable(FerretError):
    """Nothing changed on the server; resend (RobotSession does, after reconnecting)."""


class Unauthenticated(FerretError):
    """No token, or one the server does not know."""


class PermissionDenied(FerretError):
    """The token may not touch this session."""


class DeadlineExceeded(FerretError):
    """The call's deadline passed."""


_BY_CODE = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.ABORTED: OutOfOrder,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDenied,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
}
_CODE_BY_NUMBER = {c.value[0]: c for c in grpc.StatusCode}


def error_for(code, message, expected_sequence=0):
    """The exception for status `code` (a grpc.StatusCode or its number)."""
    if not isinstance(code, grpc.StatusCode):
        code = _CODE_BY_NUMBER.get(int(code), grpc.StatusCode.UNKNOWN)
    cls = _BY_CODE.get(code, FerretError)
    if cls is OutOfOrder:
        if not expected_sequence:
            m = re.search(r"expected (?:sequence )?(\d+)", message)
            expected_sequence = int(m.group(1)) if m else 0
        return OutOfOrder(code, message, expected_sequence)
    return cls(code, message)


def from_rpc_error(e):
    """The FerretError of a grpc.RpcError (a unary call's failure)."""
    return error_for(e.code(), e.details() or "")


def from_step_error(error):
    """The FerretError of a StepError from the Connect stream."""
    return error_for(error.code, error.message, error.expected_sequence)

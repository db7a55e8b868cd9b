"""Client: one connection to a ferretd, its unary RPCs with errors as exceptions
(ferret.errors), and RobotSession: the robot's side of one session over the Connect stream,
with the C++ client's semantics.

    client = ferret.Client("127.0.0.1:50051")            # token=..., tls_ca=... as needed
    session = client.create_session(config)              # or client.attach(session_id)
    reply = session.step(observation)                    # sequence numbers kept here
    execute(reply.action)                                # then echo reply.action.action_id

When the stream breaks (a server restart, the network, no answer within the step timeout),
step reconnects with backoff, re-attaches and resends the same sequence number: the server
answers a resend from its stored reply, so a step is never taken twice. One step at a time
per session (not thread-safe); a Client may be shared by threads.
"""

import itertools
import queue
import threading
import time
import uuid

import grpc
import numpy as np

from ferret import errors
from ferret._proto import action_pb2, service_pb2, service_pb2_grpc, session_pb2

_CLOSE = object()
# The metadata header a proxy in front of ferretd replicas routes by (docker/haproxy.cfg).
SESSION_HEADER = "x-ferret-session"
# What a stream break looks like: the server or network went away, or our own timeout fired;
# a proxy in front of replicas that cuts a stream ends it without a status (UNKNOWN) or with
# an HTTP/2 reset (INTERNAL).
_TRANSPORT = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED)
_STREAM_BREAKS = (grpc.StatusCode.UNKNOWN, grpc.StatusCode.INTERNAL)


def _stream_error(e):
    """The FerretError of a Connect stream that ended before its answer: a break (resent) for
    the codes a cut leaves, else what the server said."""
    if e.code() in _STREAM_BREAKS:
        return errors.Unavailable(grpc.StatusCode.UNAVAILABLE,
                                  f"the stream broke ({e.details()})")
    return _from_rpc_error(e)


class Client:
    """A channel to one ferretd. `token`: a bearer token (the server's --token-file);
    `tls_ca`: the PEM of the CA that signed the server's certificate (turns on TLS)."""

    def __init__(self, address, token=None, tls_ca=None, timeout=30.0):
        options = [("grpc.max_receive_message_length", 64 << 20),
                   ("grpc.max_send_message_length", 64 << 20),
                   ("grpc.keepalive_time_ms", 30000),
                   # gRPC's reconnect backoff grows to 120 s; capped so that the channel is
                   # back within 2 s of a restarted server (as the C++ client's)
                   ("grpc.initial_reconnect_backoff_ms", 250),
                   ("grpc.max_reconnect_backoff_ms", 2000)]
        if tls_ca is not None:
            with open(tls_ca, "rb") as f:
                credentials = grpc.ssl_channel_credentials(root_certificates=f.read())
            self.channel = grpc.secure_channel(address, credentials, options=options)
        else:
            self.channel = grpc.insecure_channel(address, options=options)
        self.stub = service_pb2_grpc.FerretStub(self.channel)
        self.metadata = (("authorization", "Bearer " + token),) if token else ()
        self.timeout = timeout

    def close(self):
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def call(self, method, request, timeout=None, route=None):
        """Calls unary RPC `method` ("GetSession", ...); a FerretError on failure. `route`:
        the session id (or a CreateSession's request id) a proxy in front of replicas routes
        by; by default the request's session_id, when it has one."""
        if route is None:
            route = getattr(request, "session_id", "")
        metadata = self.metadata + (((SESSION_HEADER, route),) if route else ())
        try:
            return getattr(self.stub, method)(request, metadata=metadata,
                                              timeout=timeout or self.timeout)
        except grpc.RpcError as e:
            raise _from_rpc_error(e) from None

    # --- sessions ---
    def create_session(self, config, request_id="", **session_options):
        """Creates a session from a SessionConfig and attaches a RobotSession to it, resending
        the create after a break (UNAVAILABLE) as a step would. `request_id` makes a retry
        return the same session; without one a random one is sent, for the resends."""
        request_id = request_id or "robot-" + uuid.uuid4().hex[:24]
        request = session_pb2.CreateSessionRequest(config=config, request_id=request_id)
        backoff = session_options.get("backoff", 0.1)
        for attempt in itertools.count():
            try:
                created = self.call("CreateSession", request, route=request_id)
                break
            except errors.FerretError as e:
                if e.code not in _TRANSPORT or attempt >= session_options.get("max_reconnects", 16):
                    raise
                time.sleep(backoff)
                backoff = min(backoff * 2.0, 5.0)
        return RobotSession(self, created.id, **session_options)

    def attach(self, session_id, **session_options):
        """A RobotSession continuing an existing session at its next sequence number."""
        return RobotSession(self, session_id, **session_options)

    def get_session(self, session_id):
        return self.call("GetSession", session_pb2.GetSessionRequest(session_id=session_id))

    def list_sessions(self, include_closed=False):
        """Every session this token may see, oldest first (all pages)."""
        out, token = [], ""
        while True:
            page = self.call("ListSessions", session_pb2.ListSessionsRequest(
                include_closed=include_closed, page_token=token))
            out.extend(page.sessions)
            token = page.next_page_token
            if not token:
                return out

    def close_session(self, session_id):
        return self.call("CloseSession", session_pb2.CloseSessionRequest(session_id=session_id))

    def stats(self):
        return self.call("GetServerStats", service_pb2.GetServerStatsRequest())

    def belief(self, session_id, png=False):
        """The session's belief as numpy arrays (Belief)."""
        reply = self.call("GetBelief", service_pb2.GetBeliefRequest(
            session_id=session_id, include_png=png, include_log_odds=True))
        return Belief(reply)

    def step(self, session_id, sequence, observation, budget=None):
        """One unary Step (without the stream): the caller keeps the sequence numbers."""
        request = service_pb2.StepRequest(session_id=session_id, sequence=sequence,
                                          observation=observation)
        if budget is not None:
            request.budget.CopyFrom(budget)
        return self.call("Step", request, timeout=self.timeout + _budget_seconds(budget))


class Belief:
    """A GetBelief answer as arrays: `probabilities` (rows x cols, P(target over the cell)),
    `log_odds` (same shape), `levels` [(height, probabilities)] per support level, the grid's
    `origin` (x, y) and `resolution` (m), `objects` [ObjectBelief] and the raw `proto`. Row r
    lies along +y from the origin, column c along +x."""

    def __init__(self, proto):
        self.proto = proto
        g = proto.grid
        shape = (g.rows, g.cols)
        self.resolution = g.resolution
        self.origin = (g.origin.x, g.origin.y)
        self.probabilities = _grid(g.probabilities, shape)
        self.log_odds = _grid(g.log_odds, shape)
        self.levels = [(lv.height, _grid(lv.probabilities, shape)) for lv in g.levels]
        self.objects = list(proto.objects)
        self.png = g.png

    def cell_centre(self, row, col):
        """The map (x, y) of a cell's centre."""
        return (self.origin[0] + (col + 0.5) * self.resolution,
                self.origin[1] + (row + 0.5) * self.resolution)


def _grid(data, shape):
    if not data:
        return np.zeros(shape, dtype=np.float32)
    return np.frombuffer(data, dtype="<f4").reshape(shape).copy()


def _budget_seconds(budget):
    return budget.seconds if budget is not None and budget.seconds > 0 else 1.0


class _Stream:
    """One Connect stream: messages go in through a queue, answers come back in order."""

    def __init__(self, client, session_id):
        self._requests = queue.Queue()
        self._call = client.stub.Connect(iter(self._requests.get, _CLOSE),
                                         metadata=client.metadata + ((SESSION_HEADER, session_id),))
        self.timed_out = False

    def exchange(self, message, timeout):
        """The next ServerMessage after sending `message`; grpc.RpcError when the stream broke
        (CANCELLED when `timeout` passed first)."""
        self.timed_out = False

        def expire():
            self.timed_out = True
            self._call.cancel()

        timer = threading.Timer(timeout, expire)
        timer.daemon = True
        timer.start()
        try:
            self._requests.put(message)
            return next(self._call)
        except StopIteration:
            raise errors.Unavailable(grpc.StatusCode.UNAVAILABLE,
                                     "the server closed the stream") from None
        finally:
            timer.cancel()

    def close(self):
        self._requests.put(_CLOSE)
        self._call.cancel()


class RobotSession:
    """The robot's side of one session (see the module comment). `step_timeout`: seconds a
    step may take before it is cancelled and resent on a new stream (default: the budget's
    seconds plus 30); `max_reconnects` per step (16: ~56 s of waiting in all, enough to ride
    out a server restart); `backoff`: the first wait, doubled per attempt up to 5 s."""

    def __init__(self, client, session_id, step_timeout=0.0, max_reconnects=16, backoff=0.1):
        self.client = client
        self.id = session_id
        self.step_timeout = step_timeout
        self.max_reconnects = max_reconnects
        self.backoff = backoff
        self.reconnects = 0
        self._stream = None
        self.session = None
        self._open()
        self.next_sequence = self.session.next_sequence

    def _open(self):
        self._drop()
        stream = _Stream(self.client, self.id)
        try:
            reply = stream.exchange(service_pb2.RobotMessage(
                attach=service_pb2.Attach(session_id=self.id)), self.client.timeout)
        except grpc.RpcError as e:
            stream.close()
            raise _stream_error(e) from None
        except errors.FerretError:
            stream.close()
            raise
        if not reply.HasField("attached"):
            stream.close()
            raise errors.FerretError(grpc.StatusCode.INTERNAL,
                                     "the server did not confirm the attach")
        self.session = reply.attached.session
        self._stream = stream

    def _drop(self):
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def close(self, close_session=False):
        """Ends the stream; with `close_session` also closes the session on the server."""
        self._drop()
        if close_session:
            self.client.close_session(self.id)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _exchange(self, message, timeout):
        if self._stream is None:
            self._open()
        try:
            reply = self._stream.exchange(message, timeout)
        except grpc.RpcError as e:
            timed_out = self._stream.timed_out
            self._drop()
            if timed_out:
                raise errors.Unavailable(grpc.StatusCode.UNAVAILABLE,
                                         f"no answer within {timeout:.1f} s") from None
            raise _stream_error(e) from None
        except errors.FerretError:
            self._drop()
            raise
        if not reply.HasField("step"):
            raise errors.FerretError(grpc.StatusCode.INTERNAL, "unexpected message on the stream")
        if reply.step.HasField("error"):
            raise errors.from_step_error(reply.step.error)
        return reply.step

    def step(self, observation, budget=None):
        """Sends `observation` with the next sequence number; returns the StepReply. `budget`:
        a PlanningBudget, or None for the session's default."""
        message = service_pb2.RobotMessage(observation=service_pb2.ObservationMessage(
            sequence=self.next_sequence, observation=observation))
        if budget is not None:
            message.observation.budget.CopyFrom(budget)
        seconds = budget.seconds if budget is not None and budget.seconds > 0 else \
            self.session.config.default_budget.seconds
        timeout = self.step_timeout if self.step_timeout > 0 else seconds + 30.0
        backoff = self.backoff
        attempt = 0
        while True:
            try:
                reply = self._exchange(message, timeout)
                self.next_sequence = reply.sequence + 1
                return reply
            except errors.FerretError as e:
                if e.code not in _TRANSPORT or attempt >= self.max_reconnects:
                    raise
            attempt += 1
            self.reconnects += 1
            time.sleep(backoff)
            backoff = min(backoff * 2.0, 5.0)

    def send_and_drop(self, observation, budget=None):
        """Test hook for lost answers: sends the next observation, waits for the answer,
        throws it away and drops the stream (a cut just before the answer arrived). The next
        step resends the same sequence number."""
        message = service_pb2.RobotMessage(observation=service_pb2.ObservationMessage(
            sequence=self.next_sequence, observation=observation))
        if budget is not None:
            message.observation.budget.CopyFrom(budget)
        if self._stream is None:
            self._open()
        self._stream.exchange(message, self.client.timeout + _budget_seconds(budget))
        self._drop()

    def belief(self, png=False):
        return self.client.belief(self.id, png=png)

    def describe(self):
        return self.client.get_session(self.id)


def _from_rpc_error(e):
    """A unary call's failure; an ABORTED Step carries its StepError in the status details."""
    expected = 0
    if e.code() == grpc.StatusCode.ABORTED:
        for key, value in (e.trailing_metadata() or ()):
            if key == "grpc-status-details-bin":
                details = service_pb2.StepError()
                try:
                    details.ParseFromString(value)
                    expected = details.expected_sequence
                except Exception:  # not a StepError: the message still says it
                    pass
    return errors.error_for(e.code(), e.details() or "", expected)


def budget(seconds=0.0, simulations=0):
    """A PlanningBudget: planning seconds per step, or a simulation count."""
    return action_pb2.PlanningBudget(seconds=seconds, simulations=simulations)

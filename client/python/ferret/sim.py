"""World: a simulated robot's world for Python clients, served by the C++ simulator
(`ferret-world`, one process per episode, JSON lines over a pipe). The search itself goes
through ferretd with this package's own gRPC client, so an episode exercises exactly what a
Python robot program would.

    with ferret.sim.World("scenes/table_4.yaml") as world:
        session = client.create_session(world.config())
        while world.running:
            reply = session.step(world.observe())
            world.execute(reply.action, session.session.config.planner_options)
"""

import json
import os
import shutil
import subprocess

from google.protobuf import json_format

from ferret._proto import observation_pb2, session_pb2


def _find_world_program():
    for candidate in (os.environ.get("FERRET_WORLD"), shutil.which("ferret-world"),
                      os.path.join("build", "release", "client", "ferret-world")):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    raise FileNotFoundError("ferret-world not found: build the repository or set FERRET_WORLD "
                            "to its path")


class World:
    """One episode of `scene` (a scene YAML file). `mode`: "measurement" (object
    measurements) or "sensor" (rendered 640x480 RGB-D frames for the server's perception)."""

    def __init__(self, scene, mode="measurement", seed=1, program=None):
        args = [program or _find_world_program(), "--scene", scene, "--mode", mode,
                "--seed", str(seed)]
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True, bufsize=1)
        self.running = True
        self.outcome = "running"
        self.steps = 0
        self.discounted_reward = 0.0
        self.actions = []
        self._config = None

    def _ask(self, request):
        self._proc.stdin.write(json.dumps(request) + "\n")
        self._proc.stdin.flush()
        line = self._proc.stdout.readline()
        if not line:
            raise RuntimeError("ferret-world stopped: " + self._proc.stderr.read().strip())
        reply = json.loads(line)
        if "error" in reply:
            raise ValueError("ferret-world: " + reply["error"])
        return reply

    def config(self):
        """The scene's SessionConfig (workspace, robot, target); set planner and seed on it."""
        if self._config is None:
            self._config = json_format.ParseDict(self._ask({"op": "config"})["config"],
                                                 session_pb2.SessionConfig())
        out = session_pb2.SessionConfig()
        out.CopyFrom(self._config)
        return out

    def observe(self):
        """What the robot senses now (the same Observation until execute)."""
        return json_format.ParseDict(self._ask({"op": "observe"})["observation"],
                                     observation_pb2.Observation())

    def execute(self, action, planner_options):
        """Executes the server's Action; `planner_options`: the session's completed ones
        (RobotSession.session.config.planner_options), for the reward. Returns `running`."""
        reply = self._ask({"op": "execute",
                           "action": json_format.MessageToDict(action,
                                                               preserving_proto_field_name=True),
                           "planner_options": json_format.MessageToDict(
                               planner_options, preserving_proto_field_name=True)})
        self.running = reply["running"]
        self.outcome = reply["outcome"]
        self.steps = reply["steps"]
        self.discounted_reward = reply["discounted_reward"]
        if "action" in reply:
            self.actions.append(reply["action"])
        return self.running

    def close(self):
        if self._proc.poll() is None:
            self._proc.stdin.close()
            self._proc.wait(timeout=10)
        self._proc.stdout.close()
        self._proc.stderr.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

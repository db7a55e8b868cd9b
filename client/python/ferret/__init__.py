"""ferret: the Python client of ferretd, the robot object-search planning server.

    import ferret
    client = ferret.Client("127.0.0.1:50051")
    session = client.create_session(config)
    reply = session.step(observation)

Client and RobotSession (ferret.client), errors as exceptions with their status code
(ferret.errors), numpy packing of clouds, images and poses (ferret.frames), ferret-bench
results (ferret.results) and a simulated world for episodes without a robot (ferret.sim).
"""

# The generated stubs (ferret.v1) may live in another directory of the path than these sources
# (a build tree: build/release/python); pip installs put them side by side.
__path__ = __import__("pkgutil").extend_path(__path__, __name__)

from ferret import errors, frames, results  # noqa: E402
from ferret.client import Belief, Client, RobotSession, budget  # noqa: E402
from ferret.errors import FerretError  # noqa: E402

__all__ = ["Belief", "Client", "FerretError", "RobotSession", "budget", "errors", "frames",
           "results"]
__version__ = "0.1.0"

"""A real ferretd on loopback for the Python client's tests: FERRETD names the binary
(ctest sets it, with FERRET_WORLD and FERRET_SOURCE_DIR); each server gets its own store in
a temporary directory and a port chosen up front, so that a restarted server comes back on
the same address."""

import os
import socket
import subprocess
import time

import pytest

SOURCE = os.environ.get("FERRET_SOURCE_DIR",
                        os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..")))


def scene(name):
    return os.path.join(SOURCE, "scenes", name + ".yaml")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Ferretd:
    def __init__(self, directory, extra=()):
        self.dir = str(directory)
        self.port = _free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.extra = list(extra)
        self.proc = None

    def start(self):
        binary = os.environ.get("FERRETD", os.path.join(SOURCE, "build", "release", "server",
                                                        "ferretd"))
        port_file = os.path.join(self.dir, "port")
        if os.path.exists(port_file):
            os.remove(port_file)
        self.log = open(os.path.join(self.dir, "ferretd.log"), "a")
        self.proc = subprocess.Popen(
            [binary, "--listen", self.address, "--store", os.path.join(self.dir, "ferret.db"),
             "--port-file", port_file, "--workers", "2"] + self.extra,
            stdout=self.log, stderr=subprocess.STDOUT)
        for _ in range(400):
            if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
                return self
            if self.proc.poll() is not None:
                break
            time.sleep(0.025)
        raise RuntimeError("ferretd did not start: " + open(self.log.name).read())

    def kill(self):
        self.proc.kill()
        self.proc.wait()

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=30)
        self.log.close()


@pytest.fixture
def ferretd(tmp_path):
    server = Ferretd(tmp_path).start()
    yield server
    server.stop()


@pytest.fixture
def make_ferretd(tmp_path):
    made = []

    def make(extra=()):
        d = tmp_path / f"server{len(made)}"
        d.mkdir()
        server = Ferretd(d, extra)
        made.append(server)
        return server

    yield make
    for server in made:
        server.stop()

"""pip install client/python: the ferret package with its protobuf and gRPC stubs generated
from the repository's proto/ by grpc_tools at build time (Debian: python3-grpc-tools); the
stubs are never committed. Offline, with Debian's packages only:

    pip install --no-build-isolation client/python      # in a venv: python3 -m venv
                                                         #   --system-site-packages
"""

import glob
import os

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
PROTO = os.path.normpath(os.path.join(HERE, "..", "..", "proto"))


def generate_stubs(out_dir):
    from grpc_tools import protoc  # python3-grpc-tools

    sources = sorted(glob.glob(os.path.join(PROTO, "ferret", "v1", "*.proto")))
    if not sources:
        raise SystemExit(f"ferret: no .proto files under {PROTO}")
    os.makedirs(os.path.join(out_dir, "ferret", "v1"), exist_ok=True)
    args = ["grpc_tools.protoc", f"-I{PROTO}", f"--python_out={out_dir}",
            f"--grpc_python_out={out_dir}"] + sources
    if protoc.main(args) != 0:
        raise SystemExit("ferret: protoc failed on " + " ".join(sources))
    open(os.path.join(out_dir, "ferret", "v1", "__init__.py"), "a").close()


class BuildWithStubs(build_py):
    def run(self):
        super().run()
        generate_stubs(self.build_lib)


setup(
    name="ferret",
    version="0.1.0",
    description="Python client of ferretd, the robot object-search planning server",
    packages=["ferret"],
    python_requires=">=3.9",
    install_requires=["grpcio", "protobuf", "numpy"],
    cmdclass={"build_py": BuildWithStubs},
)

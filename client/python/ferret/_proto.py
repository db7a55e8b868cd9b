"""The generated protobuf and gRPC modules (ferret.v1), built from proto/ at install or build
time, never committed. A clear error when they were not generated."""

try:
    from ferret.v1 import action_pb2, belief_pb2, geometry_pb2, observation_pb2  # noqa: F401
    from ferret.v1 import scene_pb2, service_pb2, service_pb2_grpc, session_pb2  # noqa: F401
except ImportError as e:  # pragma: no cover - what a user sees without the stubs
    raise ImportError(
        "ferret's generated stubs (ferret.v1) are missing: install the package with "
        "`pip install client/python`, or build the repository (cmake --build --preset release) "
        "and put build/release/python on PYTHONPATH") from e

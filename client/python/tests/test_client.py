"""The Python client against a real ferretd on loopback: episodes at the measurement and the
sensor level, resends after a lost answer and after a killed server, errors as exceptions
with their status codes, the belief as arrays."""

import math

import grpc
import numpy as np
import pytest

import ferret
from ferret import errors
from ferret._proto import observation_pb2
from ferret.sim import World

from conftest import scene


def run_episode(client, world, seed=3, sims=400, max_steps=40):
    config = world.config()
    config.seed = seed
    session = client.create_session(config)
    rewards = session.session.config.planner_options
    budget = ferret.budget(simulations=sims)
    replies = []
    while world.running and len(replies) < max_steps:
        reply = session.step(world.observe(), budget)
        replies.append(reply)
        world.execute(reply.action, rewards)
    return session, replies


def test_measurement_episode_finds_the_target(ferretd):
    with ferret.Client(ferretd.address) as client, World(scene("table_4"), seed=3) as world:
        session, replies = run_episode(client, world)
        assert world.outcome == "found", world.actions
        assert [r.sequence for r in replies] == list(range(1, len(replies) + 1))
        assert all(not r.replayed for r in replies)
        described = session.describe()
        assert described.steps == len(replies)
        assert described.state == ferret.v1.session_pb2.SESSION_STATE_DONE
        # A finished session refuses another observation, with its code.
        with pytest.raises(errors.FailedPrecondition) as e:
            session.step(world.observe())
        assert e.value.code == grpc.StatusCode.FAILED_PRECONDITION


def test_a_python_episode_ends_as_the_simulators_own_run(ferretd, tmp_path):
    """The same scene and seeds through the Python client and through ferret-bench's C++
    client reach the same outcome in the same number of steps."""
    import json
    import os
    import subprocess
    bench = os.environ.get("FERRET_BENCH")
    if not bench:
        pytest.skip("FERRET_BENCH not set (ctest sets it)")
    results = tmp_path / "trials.jsonl"
    subprocess.run([bench, "--servers", ferretd.address, "--mode", "measurement", "--scenes",
                    scene("table_4"), "--planners", "gpomcp", "--budget-sims", "400",
                    "--trials", "1", "--seed", "3", "--results", str(results)],
                   check=True, capture_output=True)
    trial = [json.loads(line) for line in open(results)][0]
    session_seed = ferret.Client(ferretd.address).get_session(trial["session_id"]).seed
    with ferret.Client(ferretd.address) as client, \
            World(scene("table_4"), seed=trial["trial"] + 3) as world:
        # ferret-bench's trial k uses world seed = session seed = base seed + k (bench_trials).
        _, replies = run_episode(client, world, seed=session_seed)
    assert (world.outcome, world.steps) == (trial["outcome"], trial["steps"])


def test_sensor_level_steps_run_perception(ferretd):
    with ferret.Client(ferretd.address) as client, \
            World(scene("table_4"), mode="sensor", seed=2) as world:
        config = world.config()
        assert len(config.target.images) > 0
        session = client.create_session(config)
        observation = world.observe()
        assert observation.HasField("sensor_frame")
        cloud = ferret.frames.unpack_cloud(observation.sensor_frame.cloud)
        assert cloud.shape == (480, 640, 3)
        reply = session.step(observation, ferret.budget(simulations=200))
        assert reply.stats.perception_seconds > 0.0
        assert reply.belief.objects > 0
        world.execute(reply.action, session.session.config.planner_options)
        reply = session.step(world.observe(), ferret.budget(simulations=200))
        assert reply.sequence == 2


def test_a_frame_packed_from_numpy_is_accepted(ferretd):
    """Robot code's own arrays: a flat wall of points in front of the camera, grey pixels."""
    with ferret.Client(ferretd.address) as client, World(scene("table_4")) as world:
        session = client.create_session(world.config())
        h, w = 48, 64
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        depth = np.full((h, w), 1.2, dtype=np.float32)
        points = np.dstack([(u - w / 2) / 50 * depth, (v - h / 2) / 50 * depth, depth])
        pixels = np.full((h, w, 3), 128, dtype=np.uint8)
        camera = np.eye(4)
        camera[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # optical frame: z forward
        camera[:3, 3] = [0.1, 0.0, 1.1]
        frame = ferret.frames.sensor_frame(points, pixels, 50, 50, w / 2, h / 2, camera)
        robot = world.observe().robot
        obs = ferret.frames.observation((robot.base_pose.x, robot.base_pose.y,
                                         robot.base_pose.yaw), robot.head_pan, robot.head_tilt,
                                        robot.lift_height, frame)
        reply = session.step(obs, ferret.budget(simulations=100))
        assert reply.sequence == 1
        # The same frame with a NaN pose is refused and changes nothing.
        obs.robot.base_pose.x = math.nan
        with pytest.raises(errors.InvalidArgument):
            session.step(obs)
        assert session.describe().steps == 1


def test_a_depth_image_frame_is_accepted_and_a_mismatched_one_refused(ferretd):
    """A depth camera's 16-bit millimetre image instead of the cloud: a wall 1.2 m away."""
    with ferret.Client(ferretd.address) as client, World(scene("table_4")) as world:
        session = client.create_session(world.config())
        h, w = 48, 64
        depth = np.full((h, w), 1200, dtype=np.uint16)
        depth[:4, :4] = 0  # no reading
        pixels = np.full((h, w, 3), 128, dtype=np.uint8)
        camera = np.eye(4)
        camera[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
        camera[:3, 3] = [0.1, 0.0, 1.1]
        robot = world.observe().robot
        pose = (robot.base_pose.x, robot.base_pose.y, robot.base_pose.yaw)

        def observe(frame):
            return ferret.frames.observation(pose, robot.head_pan, robot.head_tilt,
                                             robot.lift_height, frame)

        bad = ferret.frames.depth_frame(depth, pixels, 50, 50, w / 2, h / 2, camera)
        bad.intrinsics.width = w + 1  # the depth image is not on the intrinsics' grid
        with pytest.raises(errors.InvalidArgument, match="sensor_frame"):
            session.step(observe(bad))
        assert session.describe().steps == 0
        frame = ferret.frames.depth_frame(depth, pixels, 50, 50, w / 2, h / 2, camera)
        reply = session.step(observe(frame), ferret.budget(simulations=100))
        assert reply.sequence == 1
        assert reply.stats.perception_seconds > 0.0
        metres = ferret.frames.pack_depth(depth.astype(np.float32) / 1000.0, units="m")
        assert metres.encoding == observation_pb2.DepthImage.ENCODING_F32_M
        assert len(metres.data) == 2 * len(frame.depth.data)


def test_a_lost_answer_is_resent_and_answered_from_the_store(ferretd):
    with ferret.Client(ferretd.address) as client, World(scene("table_4"), seed=5) as world:
        session = client.create_session(world.config())
        observation = world.observe()
        session.send_and_drop(observation, ferret.budget(simulations=200))
        reply = session.step(observation, ferret.budget(simulations=200))
        assert reply.replayed
        assert reply.sequence == 1
        assert session.describe().steps == 1
        assert session.next_sequence == 2


def test_the_episode_continues_across_a_killed_server(make_ferretd):
    server = make_ferretd().start()
    with ferret.Client(server.address) as client, World(scene("table_4"), seed=3) as world:
        config = world.config()
        config.seed = 3
        session = client.create_session(config, step_timeout=10.0, backoff=0.2)
        rewards = session.session.config.planner_options
        reply = session.step(world.observe(), ferret.budget(simulations=300))
        world.execute(reply.action, rewards)
        server.kill()
        server.start()  # same port and store: the session is restored
        while world.running and world.steps < 40:
            reply = session.step(world.observe(), ferret.budget(simulations=300))
            world.execute(reply.action, rewards)
        assert session.reconnects >= 1
        assert world.outcome == "found"
        assert session.describe().steps == world.steps


def test_errors_are_exceptions_with_their_status_codes(ferretd):
    with ferret.Client(ferretd.address) as client, World(scene("table_4")) as world:
        with pytest.raises(errors.NotFound) as e:
            client.get_session("s-no-such-session")
        assert e.value.code == grpc.StatusCode.NOT_FOUND
        assert isinstance(e.value, ferret.FerretError)
        bad = world.config()
        bad.workspace.ClearField("base_poses")
        with pytest.raises(errors.InvalidArgument):
            client.create_session(bad)
        session = client.create_session(world.config())
        observation = world.observe()
        # A unary Step out of order: ABORTED, with the sequence the server expects.
        with pytest.raises(errors.OutOfOrder) as e:
            client.step(session.id, 7, observation)
        assert e.value.expected_sequence == 1
        client.close_session(session.id)
        with pytest.raises(errors.FailedPrecondition):
            session.step(observation)


def test_tokens_are_sent_and_a_wrong_one_is_refused(make_ferretd, tmp_path):
    tokens = tmp_path / "tokens.txt"
    tokens.write_text("robot robot-a tok-a\n")
    server = make_ferretd(["--token-file", str(tokens)]).start()
    with World(scene("table_4")) as world:
        with pytest.raises(errors.Unauthenticated):
            ferret.Client(server.address, token="nope").create_session(world.config())
        session = ferret.Client(server.address, token="tok-a").create_session(world.config())
        assert session.describe().owner == "robot-a"


def test_the_belief_comes_back_as_arrays(ferretd):
    with ferret.Client(ferretd.address) as client, World(scene("table_4"), seed=3) as world:
        session, _ = run_episode(client, world, max_steps=2)
        belief = session.belief(png=True)
        g = belief.proto.grid
        assert belief.probabilities.shape == (g.rows, g.cols)
        assert belief.probabilities.sum() == pytest.approx(1.0, abs=1e-3)
        assert belief.log_odds.shape == belief.probabilities.shape
        assert len(belief.objects) > 0
        assert belief.png[:8] == b"\x89PNG\r\n\x1a\n"
        # What the planner holds: the root's particles, the tree, the histories kept for replay.
        st = belief.proto.stats
        assert st.particles > 0
        assert st.tree_nodes > 0 and st.root_visits > 0
        assert st.tree_bytes > st.tree_nodes  # more than a byte per node
        assert st.stored_histories > 0
        x, y = belief.cell_centre(0, 0)
        assert x == pytest.approx(g.origin.x + g.resolution / 2)
        assert y == pytest.approx(g.origin.y + g.resolution / 2)


def test_the_readme_example_finds_the_target(ferretd):
    import os
    import subprocess
    import sys
    example = os.path.join(os.path.dirname(__file__), "..", "examples", "find_target.py")
    from conftest import SOURCE
    out = subprocess.run([sys.executable, example, ferretd.address], cwd=SOURCE, check=True,
                         capture_output=True, text=True, timeout=120).stdout
    assert out.strip().splitlines()[-1].startswith("found after"), out


def test_a_real_sensors_cloud_forms_are_taken(ferretd):
    """The rendered frame as a real driver might send it: without the image grid, in
    millimetres, with the colour in the cloud and no image; each finds the same objects as the
    frame as rendered. What cannot be used is refused with why."""
    with ferret.Client(ferretd.address) as client, \
            World(scene("table_4"), mode="sensor", seed=2) as world:
        frame = world.observe()
        cloud = ferret.frames.unpack_cloud(frame.sensor_frame.cloud)
        bgr = np.frombuffer(frame.sensor_frame.image.data, np.uint8).reshape(cloud.shape)

        def objects(change):
            o = ferret.v1.observation_pb2.Observation()
            o.CopyFrom(frame)
            change(o.sensor_frame)
            session = client.create_session(world.config())
            return session.step(o, ferret.budget(simulations=100)).belief.objects

        def unorganized(f):
            points = cloud.reshape(-1, 3)
            f.cloud.CopyFrom(ferret.frames.pack_cloud(points[~np.isnan(points).any(axis=1)]))

        def millimetres(f):
            f.cloud.CopyFrom(ferret.frames.pack_cloud(cloud * 1000.0))

        def colour_in_the_cloud(f):
            f.cloud.CopyFrom(ferret.frames.pack_cloud(cloud, bgr[..., ::-1]))
            f.ClearField("image")

        def unorganized_millimetres_no_image(f):
            unorganized(f)
            f.cloud.CopyFrom(ferret.frames.pack_cloud(
                ferret.frames.unpack_cloud(f.cloud) * 1000.0))
            f.ClearField("image")

        rendered = objects(lambda f: None)
        assert rendered >= 2
        for change in (unorganized, millimetres, colour_in_the_cloud,
                       unorganized_millimetres_no_image):
            assert objects(change) == rendered, change.__name__

        def behind(f):
            points = cloud.reshape(-1, 3).copy()
            points[:, 2] *= -1.0
            f.cloud.CopyFrom(ferret.frames.pack_cloud(points[~np.isnan(points).any(axis=1)]))
            f.ClearField("image")

        for change, why in ((behind, "optical frame"),
                            (lambda f: f.ClearField("camera_pose"), "camera_pose")):
            with pytest.raises(errors.InvalidArgument) as e:
                objects(change)
            assert why in e.value.message


def test_an_unorganized_clouds_grid_is_bounded(ferretd):
    """The intrinsics an unorganized cloud is projected with cannot ask for a huge grid."""
    with ferret.Client(ferretd.address) as client, \
            World(scene("table_4"), mode="sensor", seed=2) as world:
        o = world.observe()
        o.sensor_frame.cloud.CopyFrom(ferret.frames.pack_cloud(np.array([[0.0, 0.0, 1.0]])))
        o.sensor_frame.ClearField("image")
        o.sensor_frame.intrinsics.width = 4_000_000_000
        o.sensor_frame.intrinsics.height = 4_000_000_000
        session = client.create_session(world.config())
        with pytest.raises(errors.InvalidArgument) as e:
            session.step(o)
        assert "image grid" in e.value.message
        assert session.describe().steps == 0

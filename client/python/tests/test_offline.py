"""What needs no server: packing numpy arrays, the results loader, the error mapping."""

import json

import grpc
import numpy as np
import pytest

import ferret
from ferret import errors, frames, results


def test_clouds_round_trip_organized_and_with_colour():
    pts = np.random.default_rng(1).normal(size=(4, 5, 3)).astype(np.float32)
    pts[0, 0] = np.nan
    cloud = frames.pack_cloud(pts)
    assert (cloud.width, cloud.height) == (5, 4)
    assert len(cloud.data) == 4 * 5 * 12
    back = frames.unpack_cloud(cloud)
    assert np.array_equal(np.isnan(back), np.isnan(pts))
    assert np.allclose(back[1:], pts[1:])
    rgb = np.zeros((4, 5, 3), dtype=np.uint8)
    rgb[..., 0] = 255
    coloured = frames.pack_cloud(pts, rgb)
    assert len(coloured.data) == 4 * 5 * 16
    word = np.frombuffer(coloured.data, dtype="<u4").reshape(-1, 4)[:, 3]
    assert np.all(word == 0x00FF0000)
    with pytest.raises(ValueError):
        frames.pack_cloud(np.zeros((3, 2)))


def test_poses_from_matrices_keep_the_rotation():
    for angle, axis in [(0.0, 2), (1.0, 2), (3.1, 0), (-2.0, 1)]:
        c, s = np.cos(angle), np.sin(angle)
        r = np.eye(3)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
        m = np.eye(4)
        m[:3, :3] = r
        m[:3, 3] = [1, 2, 3]
        q = frames.pose_from_matrix(m).orientation
        w, x, y, z = q.w, q.x, q.y, q.z
        rebuilt = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(rebuilt, r, atol=1e-9)


def test_a_frame_whose_image_and_cloud_differ_is_refused_before_sending():
    with pytest.raises(ValueError):
        frames.sensor_frame(np.zeros((4, 5, 3)), np.zeros((4, 6, 3), np.uint8), 1, 1, 0, 0,
                            np.eye(4))


def test_step_errors_map_to_their_exceptions():
    e = errors.from_step_error(ferret.v1.service_pb2.StepError(
        code=10, message="sequence 5 out of order", expected_sequence=3))
    assert isinstance(e, errors.OutOfOrder) and e.expected_sequence == 3
    assert e.code == grpc.StatusCode.ABORTED
    assert isinstance(errors.error_for(3, "bad"), errors.InvalidArgument)
    assert type(errors.error_for(13, "boom")) is errors.FerretError


def test_results_load_trials_skipping_a_cut_line_and_summarize_by_scene(tmp_path):
    path = tmp_path / "trials.jsonl"
    rows = [{"scene": "a", "planner": "gpomcp", "steps": s, "discounted_reward": 10.0 * s,
             "outcome": o, "planning_seconds_total": 0.5 * s}
            for s, o in [(4, "found"), (6, "found"), (10, "out_of_steps")]]
    rows.append({"scene": "b", "planner": "gpomcp", "steps": 3, "discounted_reward": 1.0,
                 "outcome": "found", "planning_seconds_total": 0.3})
    path.write_text("\n".join(json.dumps(r) for r in rows) + '\n{"scene": "a", "pla')
    trials = results.load(str(path))
    assert len(trials) == 4
    summary = results.summarize(trials)
    a = summary[("a", "gpomcp")]
    assert a["trials"] == 3
    assert a["success"] == pytest.approx(2 / 3)
    assert a["steps_mean"] == pytest.approx(20 / 3)
    assert a["planning_seconds_per_step"] == pytest.approx(0.5)
    assert summary[("b", "gpomcp")]["steps_ci95"] != summary[("b", "gpomcp")]["steps_ci95"]  # nan
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"rows": [1, 2]}))
    assert results.load(str(report)) == {"rows": [1, 2]}

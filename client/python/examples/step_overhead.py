"""The Python client's step overhead against the C++ client's, on one ferretd: episodes of a
scene through ferret.RobotSession and through ferret-bench (the C++ RobotSession), each
step's round trip seen by the client minus the server's queue, perception, belief update,
replay and planning time.
    python3 client/python/examples/step_overhead.py HOST:PORT [--episodes 10] [--bench PATH]
"""
import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time

import ferret
from ferret.sim import World


def server_seconds(st):
    return (st.queue_seconds + st.perception_seconds + st.belief_update_seconds
            + st.replay_seconds + st.planning_seconds)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("server")
    p.add_argument("--scene", default="scenes/table_4.yaml")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--sims", type=int, default=200)
    p.add_argument("--mode", default="measurement")
    p.add_argument("--bench", default=os.path.join("build", "release", "client", "ferret-bench"))
    a = p.parse_args()
    client = ferret.Client(a.server)
    py = []
    for seed in range(1, a.episodes + 1):
        with World(a.scene, mode=a.mode, seed=seed) as world:
            config = world.config()
            config.seed = seed
            session = client.create_session(config)
            rewards = session.session.config.planner_options
            while world.running:
                observation = world.observe()
                start = time.perf_counter()
                reply = session.step(observation, ferret.budget(simulations=a.sims))
                py.append(time.perf_counter() - start - server_seconds(reply.stats))
                world.execute(reply.action, rewards)
            session.close(close_session=True)
    with tempfile.TemporaryDirectory() as tmp:
        results = os.path.join(tmp, "trials.jsonl")
        subprocess.run([a.bench, "--servers", a.server, "--mode", a.mode, "--scenes", a.scene,
                        "--planners", "gpomcp", "--budget-sims", str(a.sims), "--concurrency", "1", "--trials",
                        str(a.episodes), "--seed", "1", "--results", results],
                       check=True, capture_output=True)
        trials = [json.loads(line) for line in open(results)]
    cpp_steps = sum(t["steps"] for t in trials)
    cpp = sum(t["step_seconds_total"] - t["planning_seconds_total"] - t["queue_seconds_total"]
              - t["update_seconds_total"] - t["perception_seconds_total"] for t in trials)
    print(f"{a.mode}, {a.scene}, {a.sims} simulations per step")
    print(f"python: {len(py)} steps, overhead mean {1000 * statistics.mean(py):.2f} ms, "
          f"p50 {1000 * statistics.median(py):.2f} ms")
    print(f"c++:    {cpp_steps} steps, overhead mean {1000 * cpp / cpp_steps:.2f} ms")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""The ROS bridge against the direct client, episode by episode (README "ROS").

For each scene and seed: the direct client's sensor-level episode (ferret-sim, no localization
noise, a fixed simulation count), the same episode through ROS (ferret_sim_robot as the robot
and its executive, ferret_ros_bridge, ferret_find_object; recorded as a bag), and that bag
played back with `rosbag play` to a fresh bridge. Prints whether each reached the direct
client's outcome with its actions, and the per-step latency the node adds.

  scripts/bench-ros-bridge.py [--build build/release] [--quick]
                              [--scenes hidden_1,table_8] [--seeds 1,2] [--sims 400]

Starts its own ferretd (SQLite store) and ROS master in a temporary directory. Exits 1 when an
episode through ROS or from its bag differs from the direct one.
"""

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, seconds):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def start(args, log, env=None):
    return subprocess.Popen(args, stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)


def stop(p):
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def ferretd(build, d):
    os.makedirs(d, exist_ok=True)
    port_file = os.path.join(d, "port")
    p = start([os.path.join(build, "server/ferretd"), "--listen", "127.0.0.1:0", "--port-file",
               port_file, "--store", os.path.join(d, "ferret.db")], os.path.join(d, "log"))
    if not wait_for(lambda: os.path.exists(port_file) and open(port_file).read().strip(), 20):
        sys.exit("bench-ros-bridge: ferretd did not start; see " + os.path.join(d, "log"))
    return p, "127.0.0.1:" + open(port_file).read().strip()


def find_object(build, images, out, env):
    args = [os.path.join(build, "client/ros/ferret_find_object"), "--json", "--timeout", "300"]
    args += sorted(os.path.join(images, f) for f in os.listdir(images))
    return subprocess.Popen(args, stdout=open(out + ".json", "w"), stderr=open(out + ".log", "w"),
                            env=env)


def read_json(path):
    try:
        return json.load(open(path))
    except (OSError, ValueError):
        return None


def bridge_args(build, server, scene, seed, sims):
    return [os.path.join(build, "client/ros/ferret_ros_bridge"), "_server:=" + server,
            "_scene:=" + scene, "_budget_simulations:=%d" % sims, "_seed:=%d" % seed]


def episode(build, tmp, env, name, seed, sims):
    scene = os.path.join(ROOT, "scenes", name + ".yaml")
    d = os.path.join(tmp, "%s_%d" % (name, seed))
    os.makedirs(os.path.join(d, "images"))
    server, address = ferretd(build, os.path.join(d, "ferretd"))
    try:
        direct = subprocess.run(
            [os.path.join(build, "client/ferret-sim"), "--server", address, "--scene", scene,
             "--mode", "sensor", "--budget-sims", str(sims), "--seed", str(seed),
             "--localization-sd", "0", "--localization-yaw-sd", "0", "--json", "--quiet"],
            capture_output=True, text=True).stdout.strip().splitlines()
        direct = json.loads(direct[-1]) if direct else {"outcome": "?", "actions": None}

        robot = start([os.path.join(build, "client/ros/ferret_sim_robot"), "_scene:=" + scene,
                       "_world_seed:=%d" % seed, "_target_images_dir:=" + d + "/images",
                       "_bag:=" + d + "/episode.bag"], d + "/robot.log", env)
        bridge = start(bridge_args(build, address, scene, seed, sims), d + "/bridge.log", env)
        wait_for(lambda: os.path.exists(d + "/images/target_0.png"), 30)
        time.sleep(0.2)
        find_object(build, d + "/images", d + "/live", env).wait()
        robot.wait(30)
        stop(robot)
        stop(bridge)
        live = read_json(d + "/live.json") or {}

        stop(server)
        server, address = ferretd(build, os.path.join(d, "ferretd_replay"))
        bridge = start(bridge_args(build, address, scene, seed, sims), d + "/replay_bridge.log",
                       env)
        client = find_object(build, d + "/images", d + "/replay", env)
        wait_for(lambda: "goal active" in open(d + "/replay.log").read(), 60)
        play = start(["rosbag", "play", "-q", "-r", "0.5", d + "/episode.bag", "--topics", "/tf",
                      "/joint_states", "/points", "/image", "/camera_info", "/action_done"],
                     d + "/play.log", env)
        client.wait()
        stop(play)
        stop(bridge)
        replay = read_json(d + "/replay.json") or {}
    finally:
        stop(server)
    return direct, live, replay


def quantile(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build/release"))
    ap.add_argument("--quick", action="store_true", help="hidden_1, seed 1")
    ap.add_argument("--scenes",
                    default="hidden_1,hidden_2,table_4,table_8,table_12,shelf_2,shelf_3,counter_l")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--sims", type=int, default=400)
    a = ap.parse_args()
    scenes = ["hidden_1"] if a.quick else a.scenes.split(",")
    seeds = [1] if a.quick else [int(s) for s in a.seeds.split(",")]
    build = os.path.abspath(a.build)
    if not os.path.exists(os.path.join(build, "client/ros/ferret_ros_bridge")):
        sys.exit("bench-ros-bridge: no ferret_ros_bridge in %s (is ROS installed?)" % build)

    tmp = tempfile.mkdtemp(prefix="ferret-ros-bench-")
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1",
               ROS_HOME=tmp + "/ros", ROS_LOG_DIR=tmp + "/ros/log")
    master = start(["rosmaster", "--core", "-p", str(port)], tmp + "/master.log", env)
    ok = True
    try:
        def listening():
            with socket.socket() as s:
                return s.connect_ex(("127.0.0.1", port)) == 0
        if not wait_for(listening, 20):
            sys.exit("bench-ros-bridge: rosmaster did not start; see " + tmp + "/master.log")
        print("| scene | seed | direct | steps | through ROS | same actions | bag replay | "
              "same actions |")
        print("|---|---|---|---|---|---|---|---|")
        node, beyond_server, round_trip = [], [], []
        for name in scenes:
            for seed in seeds:
                direct, live, replay = episode(build, tmp, env, name, seed, a.sims)
                same_live = live.get("actions") == direct.get("actions")
                same_replay = replay.get("actions") == direct.get("actions")
                ok = ok and same_live and same_replay
                print("| %s | %d | %s | %s | %s | %s | %s | %s |" % (
                    name, seed, direct.get("outcome"), direct.get("steps"), live.get("status"),
                    "yes" if same_live else "NO", replay.get("status"),
                    "yes" if same_replay else "NO"), flush=True)
                # The first step waits for the robot's first frame and warms the buffers.
                node += live.get("bridge_seconds", [])[1:]
                beyond_server += [x - y for x, y in zip(live.get("latency_seconds", [])[1:],
                                                        live.get("server_seconds", [])[1:])]
                round_trip += [x - y for x, y in zip(live.get("step_seconds", [])[1:],
                                                     live.get("server_seconds", [])[1:])]
        print()
        for label, v in [("node (frame in hand -> action published, minus the round trip)", node),
                         ("frame in hand -> action published, minus ferretd's step", beyond_server),
                         ("round trip minus ferretd's step (any client pays it)", round_trip)]:
            if v:
                print("%s: %d steps, p50 %.2f ms, p90 %.2f ms, max %.2f ms, mean %.2f ms" % (
                    label, len(v), 1e3 * quantile(v, 0.5), 1e3 * quantile(v, 0.9), 1e3 * max(v),
                    1e3 * statistics.mean(v)))
    finally:
        stop(master)
    print("logs: " + tmp)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

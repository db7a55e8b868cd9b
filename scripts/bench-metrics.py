#!/usr/bin/env python3
"""What ferretd's Prometheus endpoint costs: paired ferret-loadbench runs against a ferretd
without --metrics-listen and one with it while a scraper reads /metrics every --interval
seconds, alternating which goes first; prints each pair's step overhead and the scrapes' time.

    scripts/bench-metrics.py                 # 64 sessions, 3 pairs of 30 s, a scrape per second
    scripts/bench-metrics.py --quick         # 4 sessions, 1 pair of 3 s (a smoke run)

Run from the repository root after `cmake --build --preset release`.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

BUILD = os.path.join("build", "release")


def start_ferretd(tmp, name, metrics):
    port_file = os.path.join(tmp, name + ".port")
    args = [os.path.join(BUILD, "server", "ferretd"), "--listen", "127.0.0.1:0",
            "--store", os.path.join(tmp, name + ".db"), "--port-file", port_file]
    metrics_file = os.path.join(tmp, name + ".metrics-port")
    if metrics:
        args += ["--metrics-listen", "127.0.0.1:0", "--metrics-port-file", metrics_file]
    log = open(os.path.join(tmp, name + ".log"), "w")
    proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)
    for _ in range(200):
        if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
            break
        time.sleep(0.05)
    else:
        proc.kill()
        sys.exit(f"bench-metrics: ferretd did not start (see {log.name})")
    port = int(open(port_file).read())
    metrics_port = int(open(metrics_file).read()) if metrics else 0
    return proc, port, metrics_port


def loadbench(port, args):
    out = subprocess.run(
        [os.path.join(BUILD, "client", "ferret-loadbench"), "--server", f"127.0.0.1:{port}",
         "--scene", args.scene, "--sessions", str(args.sessions), "--budget-seconds",
         str(args.budget_seconds), "--duration", str(args.duration), "--json"],
        check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def scraper(metrics_port, interval, stop, times, sizes):
    url = f"http://127.0.0.1:{metrics_port}/metrics"
    while not stop.wait(interval):
        start = time.perf_counter()
        with urllib.request.urlopen(url, timeout=10) as reply:
            body = reply.read()
        times.append(time.perf_counter() - start)
        sizes.append(len(body))


def run(tmp, name, metrics, args):
    proc, port, metrics_port = start_ferretd(tmp, name, metrics)
    times, sizes = [], []
    stop = threading.Event()
    thread = None
    try:
        if metrics:
            thread = threading.Thread(target=scraper,
                                      args=(metrics_port, args.interval, stop, times, sizes))
            thread.start()
        result = loadbench(port, args)
    finally:
        stop.set()
        if thread:
            thread.join()
        proc.terminate()
        proc.wait()
    return result, times, sizes


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="scenes/table_16.yaml")
    p.add_argument("--sessions", type=int, default=64)
    p.add_argument("--budget-seconds", type=float, default=0.05)
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--pairs", type=int, default=3)
    p.add_argument("--interval", type=float, default=1.0, help="seconds between scrapes")
    p.add_argument("--quick", action="store_true")
    args = p.parse_args()
    if args.quick:
        args.sessions, args.duration, args.pairs = 4, 3.0, 1
    all_times, all_sizes = [], []
    with tempfile.TemporaryDirectory(prefix="ferret-bench-metrics-") as tmp:
        print(f"{args.sessions} sessions of {args.scene}, {args.budget_seconds} s budgets, "
              f"{args.duration} s per run, a scrape every {args.interval} s")
        print("pair | order | overhead p50 off / on ms | p99 off / on ms | steps/s off / on")
        for i in range(args.pairs):
            order = ["off", "on"] if i % 2 == 0 else ["on", "off"]
            res = {}
            for which in order:
                res[which], times, sizes = run(tmp, f"{which}{i}", which == "on", args)
                all_times += times
                all_sizes += sizes
            off, on = res["off"], res["on"]
            print(f"{i + 1} | {'-'.join(order)} | {off['overhead_p50_ms']:.3f} / "
                  f"{on['overhead_p50_ms']:.3f} | {off['overhead_p99_ms']:.3f} / "
                  f"{on['overhead_p99_ms']:.3f} | {off['steps_per_second']:.1f} / "
                  f"{on['steps_per_second']:.1f}")
    if not all_times:
        sys.exit("bench-metrics: no scrape finished")
    ms = sorted(t * 1000 for t in all_times)
    print(f"scrapes: {len(ms)}, ms per scrape p50 {statistics.median(ms):.2f}, "
          f"p99 {ms[min(len(ms) - 1, int(0.99 * len(ms)))]:.2f}, max {ms[-1]:.2f}; "
          f"{statistics.median(all_sizes) / 1024:.1f} KiB each")


if __name__ == "__main__":
    main()

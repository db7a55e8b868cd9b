"""Loading ferret-bench's results into plain Python structures (or pandas, when installed):
the trial records of --results (JSON lines, one finished trial each) and the report of --json.

    trials = ferret.results.load("ferret-bench-results.jsonl")
    for (scene, planner), g in ferret.results.summarize(trials).items():
        print(scene, planner, g["success"], g["steps_mean"], "+-", g["steps_ci95"])
"""

import json
import math


def load(path):
    """A .jsonl file's trial records (list of dicts, in file order; a line cut short by a
    killed run is skipped), or a .json report (its dict)."""
    with open(path) as f:
        text = f.read()
    stripped = text.lstrip()
    if stripped.startswith("{") and "\n{" not in stripped.rstrip():
        try:
            return json.loads(stripped)
        except json.JSONDecodeError:
            pass
    trials = []
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            trials.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # the last line of an interrupted run
    return trials


def _mean_ci(values):
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    mean = sum(values) / n
    if n < 2:
        return mean, float("nan")
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, 1.96 * math.sqrt(var / n)


def summarize(trials, by=("scene", "planner")):
    """Per group of `by` keys: trials, success (share found), steps and discounted reward
    means with 95 % confidence half-widths (normal approximation), planning seconds per step.
    Groups are kept apart on purpose: a pooled figure hides the scene that fails."""
    groups = {}
    for t in trials:
        groups.setdefault(tuple(t.get(k) for k in by), []).append(t)
    out = {}
    for key, g in sorted(groups.items(), key=lambda kv: tuple(str(k) for k in kv[0])):
        steps = [t["steps"] for t in g]
        reward = [t["discounted_reward"] for t in g]
        total_steps = sum(steps)
        s_mean, s_ci = _mean_ci(steps)
        r_mean, r_ci = _mean_ci(reward)
        out[key] = {
            "trials": len(g),
            "success": sum(t.get("outcome") == "found" for t in g) / len(g),
            "steps_mean": s_mean, "steps_ci95": s_ci,
            "reward_mean": r_mean, "reward_ci95": r_ci,
            "planning_seconds_per_step":
                sum(t.get("planning_seconds_total", 0.0) for t in g) / max(1, total_steps),
        }
    return out


def to_pandas(trials):
    """The trial records as a pandas DataFrame (ImportError naming the package without it)."""
    try:
        import pandas
    except ImportError as e:
        raise ImportError("to_pandas needs pandas (Debian: python3-pandas); load() and "
                          "summarize() work without it") from e
    return pandas.DataFrame.from_records(trials)

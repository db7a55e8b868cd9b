"""One search episode of scenes/table_4.yaml through ferretd from Python (README, "Python").
    python3 client/python/examples/find_target.py [HOST:PORT]"""
import sys

import ferret
from ferret.sim import World

client = ferret.Client(sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1:50051")
with World("scenes/table_4.yaml", seed=3) as world:
    session = client.create_session(world.config())
    rewards = session.session.config.planner_options  # the rewards the episode is scored with
    while world.running:
        reply = session.step(world.observe(), ferret.budget(seconds=0.2))
        world.execute(reply.action, rewards)
        print(f"step {reply.sequence}: {world.actions[-1]}, "
              f"best P(target) {reply.belief.best_target_probability:.2f}")
    print(f"{world.outcome} after {world.steps} steps")
    session.close(close_session=True)

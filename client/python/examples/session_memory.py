"""Where one session's memory goes, step by step: the server's RSS and what the planner holds
(tree and recorded histories, from GetBelief's stats), for an episode of scenes/hidden_1.yaml.
    python3 client/python/examples/session_memory.py HOST:PORT [sensor|measurement] [SECONDS]
Run against a ferretd with no other sessions: the RSS is the whole server's."""
import sys

import ferret
from ferret.sim import World

client = ferret.Client(sys.argv[1])
mode = sys.argv[2] if len(sys.argv) > 2 else "sensor"
seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
print(f"before: RSS {client.stats().resident_bytes / 2**20:.0f} MB")
with World("scenes/hidden_1.yaml", mode=mode, seed=1) as world:
    session = client.create_session(world.config())
    rewards = session.session.config.planner_options
    while world.running:
        reply = session.step(world.observe(), ferret.budget(seconds=seconds))
        world.execute(reply.action, rewards)
        st = client.belief(session.id).proto.stats
        print(f"step {reply.sequence}: RSS {client.stats().resident_bytes / 2**20:.0f} MB, "
              f"tree+histories {st.tree_bytes / 2**20:.0f} MB ({st.tree_nodes} nodes, "
              f"{st.stored_histories} histories, {st.particles} particles)")
    print(f"{world.outcome} after {world.steps} steps")
    session.close(close_session=True)

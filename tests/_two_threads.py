"""Helper of tests/test_reliability.py: step one env from two threads (run in a subprocess)."""

import json
import threading

import numpy as np

from oculomotor_env.envs import SaccadeEnv

env = SaccadeEnv()
env.reset(seed=0)
errors = []


def run():
    try:
        for _ in range(3000):
            _, _, term, trunc, _ = env.step(np.full(8, 0.3, np.float32))
            if term or trunc:
                env.reset()
    except RuntimeError as e:
        errors.append(str(e))


threads = [threading.Thread(target=run) for _ in range(2)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(json.dumps({"errors": len(errors), "message": errors[0] if errors else "",
                  "finite": bool(np.isfinite(env.plant.get_state()).all())}))

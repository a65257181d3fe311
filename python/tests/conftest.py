import numpy as np
import pytest

import maglev_gym  # noqa: F401  (registers Maglev-v0)


def rollout(env, seed, actions=None, n=None, action_seed=0):
    """(observations, rewards, terminations, infos) of one episode with random actions."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    out_obs, out_rew, out_info = [obs], [], [info]
    steps = 0
    while True:
        a = env.action_space.sample() if actions is None else actions(steps)
        obs, r, term, trunc, info = env.step(a)
        out_obs.append(obs)
        out_rew.append(r)
        out_info.append(info)
        steps += 1
        if term or trunc or (n is not None and steps >= n):
            break
    return np.array(out_obs), np.array(out_rew), out_info


@pytest.fixture
def small_config():
    """A short, cheap configuration: 3 vehicles."""
    return {"train.count": 3}

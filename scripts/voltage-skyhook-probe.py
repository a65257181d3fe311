"""How much the `voltage` action mode can do at all: a hand-coded linear feedback on the new
observation channels, a_k = clip(g_v * car_body_velocity_k + g_s * suspension_stroke_k
+ g_m * magnet_velocity_k, -1, 1) (volts: a_k * VOLTAGE_LIMIT, added to the `ems` law's output),
one deterministic passage at 360 km/h, smooth guideway, a_rst = 0.10, resonance preset.

Usage: python scripts/voltage-skyhook-probe.py VOLTAGE_LIMIT g_v,g_s,g_m [g_v,g_s,g_m ...]
(results/rl/README.md lists what it printed).
"""
import sys

import numpy as np

from maglev_gym.experiments import evaluate_policy


class Linear:
    def __init__(self, gains):
        self.gains = np.asarray(gains, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        n = (obs.shape[1] - 5) // 7
        o = obs[:, 5:].reshape(obs.shape[0], n, 7)[:, :, 4:7]  # y2', y2 - y1, y1'
        return np.clip(o @ self.gains, -1.0, 1.0).astype(np.float32), None


def main(argv):
    limit = float(argv[0])
    kw = dict(preset="resonance", speed_kmh=[100, 600], a_rst=[0.05, 0.2],
              action_mode="voltage", voltage_limit=limit)
    for text in argv[1:]:
        gains = [float(x) for x in text.split(",")]
        row = evaluate_policy(Linear(gains), kw, [360.0], [0.1])[0]
        print(f"V {limit:g}, gains {gains}: {row['status']}, a_v_max {row['a_v_max']:.4f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

#!/usr/bin/env python3
"""The true knee of a recorded walk against Winter's normative knee, in time.

Each stride from one true heel strike to the next (sim/truth, after 2 s) is normalised to
0-100 % and compared with config/gait/winter_gait_angles.csv: RMS over the stride and over
swing (60-100 %), the fastest true knee extension, and the knee at every true heel strike.

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install mcap numpy
    ./target/release/stance compare config/sim.toml --controllers pd --seeds 1 --duration 12 --record out/rec
    /tmp/venv/bin/python3 scripts/knee-vs-winter.py out/rec/pd-seed1.mcap

An analysis helper, not part of the tests (it needs the mcap and numpy packages).
"""
import csv
import json
import os
import sys

import numpy as np
from mcap.reader import make_reader

here = os.path.dirname(os.path.abspath(__file__))
rows = [r for r in csv.reader(
    l for l in open(os.path.join(here, "..", "config", "gait", "winter_gait_angles.csv"))
    if not l.startswith("#"))]
header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
percent, knee = data[:, 0], data[:, header.index("knee_deg")]

truth = {}
with open(sys.argv[1], "rb") as f:
    for _, channel, message in make_reader(f).iter_messages(topics=["sim/truth"]):
        d = json.loads(message.data)
        truth[d["header"]["seq"]] = d
ks = sorted(truth)
strikes = [k for a, k in zip(ks, ks[1:])
           if truth[a]["domain"] == 2 and truth[k]["domain"] == 1 and k > 2000]
stride_rms, swing_rms, fastest = [], [], []
for a, b in zip(strikes, strikes[1:]):
    t = np.arange(a, b)
    p = 100.0 * (t - a) / (b - a)
    q = np.degrees([truth[k]["q"][3] for k in t])
    w = np.interp(p, percent, knee)
    stride_rms.append(np.sqrt(np.mean((q - w) ** 2)))
    swing_rms.append(np.sqrt(np.mean((q[p >= 60] - w[p >= 60]) ** 2)))
    fastest.append(min(truth[k]["qd"][3] for k in t))
print(f"{len(stride_rms)} strides: true knee against Winter's RMS {np.mean(stride_rms):.1f}° "
      f"over the stride, {np.mean(swing_rms):.1f}° over swing; fastest extension "
      f"{np.mean(fastest):.1f} rad/s")
print("knee at each true heel strike (°):",
      ", ".join(f"{np.degrees(truth[k]['q'][3]):.1f}" for k in strikes), f"(Winter {knee[0]:.1f})")

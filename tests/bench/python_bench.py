#!/usr/bin/env python3
"""The Python module's cost over the C++ it wraps, in one run: a whole-clip split from Python
(Model.split: the split, the layers on the rig, their arrays) against the same split timed in C++
in the same process, and a live push from Python (numpy in, dicts out) against a C++ LiveSession
push. Prints a Markdown table with the ratios (the issue's bars: split at most 1.1x, push at most
2 us over C++).

  PYTHONPATH=build/python python3 tests/bench/python_bench.py [CLIP] [--repeats N]
"""
import argparse
import os
import statistics
import sys
import time

import decouple

here = os.path.dirname(os.path.abspath(__file__))
source = os.path.join(here, "..", "..")
parser = argparse.ArgumentParser()
parser.add_argument("clip", nargs="?", default=os.path.join(source, "..", "shared", "mocap", "expressive", "05_02.bvh"))
parser.add_argument("--repeats", type=int, default=15)
parser.add_argument("--pushes", type=int, default=20000)
args = parser.parse_args()

model = decouple.load_model(os.path.join(source, "models", "cmu-neutral-300.dcm"))
clip = decouple.read_clip(args.clip)

# Interleaved, so a busy moment of the machine falls on both sides alike.
cpp, py = [], []
for _ in range(args.repeats):
    cpp.append(decouple._bench_split(model, clip, 1))
    start = time.perf_counter()
    model.split(clip)
    py.append(time.perf_counter() - start)
split_cpp, split_py = statistics.median(cpp), statistics.median(py)

session = model.live(clip)
rotations, translations = clip.rotations, clip.translations
frames = clip.frames
push_cpp = min(decouple._bench_push(model, clip, args.pushes) for _ in range(3))
best = float("inf")
for _ in range(3):
    start = time.perf_counter()
    for i in range(args.pushes):
        session.push(rotations[i % frames], translations[i % frames])
    best = min(best, (time.perf_counter() - start) / args.pushes)
push_py = best

print(f"{os.path.basename(args.clip)}: {frames} frames, {len(clip.joint_names)} joints; split medians of {args.repeats}, pushes best of 3 x {args.pushes}")
print()
print("| what | C++ | Python | ratio | over C++ |")
print("|---|---|---|---|---|")
print(f"| whole-clip split | {split_cpp * 1e3:.2f} ms | {split_py * 1e3:.2f} ms | {split_py / split_cpp:.3f}x | {(split_py - split_cpp) * 1e3:.2f} ms |")
print(f"| live push | {push_cpp * 1e6:.2f} us | {push_py * 1e6:.2f} us | {push_py / push_cpp:.2f}x | {(push_py - push_cpp) * 1e6:.2f} us |")
sys.exit(0)

#!/usr/bin/env python3
"""The training loops of train_bench in PyTorch's Python, for the same-run ratio.

Run by build/bin/train_bench (Debian's python3-torch: the same libtorch_cpu and BLAS as the C++
side). Prints one JSON object: seconds per mini-batch epoch (Adam, masked corruption, mean squared
error, the loop of train/epoch_runner.cpp) and per full-batch loss-and-gradient evaluation (the core
of an SCG or L-BFGS iteration), each the median of `--repeats` timings after one warm-up.
"""
import argparse
import json
import statistics
import time

import torch


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--rows", type=int, default=20000)
    a.add_argument("--inputs", type=int, default=120)
    a.add_argument("--hidden", type=int, default=300)
    a.add_argument("--batch", type=int, default=128)
    a.add_argument("--chunk", type=int, default=4096)
    a.add_argument("--threads", type=int, default=1)
    a.add_argument("--repeats", type=int, default=5)
    o = a.parse_args()
    torch.set_num_threads(o.threads)
    torch.manual_seed(1)
    x = torch.randn(o.rows, o.inputs)
    encoder = torch.nn.Linear(o.inputs, o.hidden)
    decoder = torch.nn.Linear(o.hidden, o.inputs)
    params = list(encoder.parameters()) + list(decoder.parameters())
    optimizer = torch.optim.Adam(params, lr=1e-3)

    def forward(v):
        return decoder(torch.tanh(encoder(v)))

    def epoch():
        order = torch.randperm(o.rows)
        total = 0.0
        for at in range(0, o.rows, o.batch):
            idx = order[at:at + o.batch]
            optimizer.zero_grad()
            batch = x.index_select(0, idx)
            corrupted = batch * (torch.rand_like(batch) >= 0.1).to(batch.dtype)
            loss = torch.nn.functional.mse_loss(forward(corrupted), batch)
            loss.backward()
            optimizer.step()
            total += loss.item() * idx.size(0)
        return total / o.rows

    def full_gradient():
        for p in params:
            p.grad = None
        scale = 1.0 / (o.rows * o.inputs)
        total = 0.0
        for at in range(0, o.rows, o.chunk):
            xs = x[at:at + o.chunk]
            s = (forward(xs) - xs).pow(2).sum()
            (s * scale).backward()
            total += s.item()
        return total * scale

    out = {}
    for name, f in (("epoch_s", epoch), ("full_gradient_s", full_gradient)):
        f()
        times = []
        for _ in range(o.repeats):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        out[name] = statistics.median(times)
    out["torch"] = torch.__version__
    out["threads"] = torch.get_num_threads()
    print(json.dumps(out))


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Latency of one critic query Q(s, a) in PyTorch, at batch 1 and batch 64, on one thread.

    torch_query_latency.py [OBS [WIDTH [LAYERS]]]

OBS the observation size (default 17), WIDTH and LAYERS the critic's hidden layers (256, 3);
one action dimension. One critic only, where the library answers with the minimum of two.
Each batch size runs 200 untimed calls, then 20000 timed ones under torch.inference_mode();
prints "... Q(obs=O,H=WxL) batch=B: T us/call, P us/query" lines that
bench/run_benchmarks.sh reads.
"""
import argparse
import time

import torch
from torch import nn

WARMUP_CALLS = 200
TIMED_CALLS = 20000


def parse():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("obs", nargs="?", type=int, default=17)
    p.add_argument("width", nargs="?", type=int, default=256)
    p.add_argument("layers", nargs="?", type=int, default=3)
    return p.parse_args()


def critic(n_in, width, layers):
    parts, size = [], n_in
    for _ in range(layers):
        parts += [nn.Linear(size, width), nn.ReLU()]
        size = width
    parts.append(nn.Linear(size, 1))
    return nn.Sequential(*parts).eval()


def main():
    args = parse()
    torch.set_num_threads(1)
    q = critic(args.obs + 1, args.width, args.layers)
    for batch in (1, 64):
        x = torch.randn(batch, args.obs + 1)
        with torch.inference_mode():
            for _ in range(WARMUP_CALLS):
                q(x)
            start = time.perf_counter()
            for _ in range(TIMED_CALLS):
                q(x)
            per_call = (time.perf_counter() - start) / TIMED_CALLS
        print(f"torch {torch.__version__} Q(obs={args.obs},H={args.width}x{args.layers}) "
              f"batch={batch}: {per_call * 1e6:.1f} us/call, {per_call / batch * 1e6:.2f} us/query")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""One CAC gradient step in PyTorch, written as a PyTorch user would, timed on random data.

The step mirrors the library's (docs/method.md): SAC with twin critics and target copies,
the automatic temperature, and in stage 2 a second critic pair and the restricted actor
direction with c = 0. The batch is fixed random data, so only the arithmetic is measured.

    torch_cac_update.py [STAGE [OBS [WIDTH [THREADS [SECONDS]]]]]

STAGE 1 or 2 (default 2), OBS the observation size (17), WIDTH the hidden width (256) of the
actor's 2 layers and each critic's 3, THREADS torch's intra-op threads (2), SECONDS of timed
steps (10). One action dimension, batch 256. Prints one line that bench/run_benchmarks.sh
reads: "... stage=S obs=O H=W threads=T: R grad steps/s (M ms/step)".
"""
import argparse
import time

import torch
from torch import nn
from torch.nn import functional as F

BATCH = 256
ACTIONS = 1
GAMMA = 0.99
POLYAK = 0.005
LEARNING_RATE = 3e-4
HALF_LOG_2PI = 0.9189385332046727
LOG_2 = 0.6931471805599453


def parse():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("stage", nargs="?", type=int, default=2, choices=(1, 2))
    p.add_argument("obs", nargs="?", type=int, default=17)
    p.add_argument("width", nargs="?", type=int, default=256)
    p.add_argument("threads", nargs="?", type=int, default=2)
    p.add_argument("seconds", nargs="?", type=float, default=10.0)
    return p.parse_args()


def relu_net(n_in, n_out, width, hidden_layers):
    """Linear layers of `width` with ReLU between them, then a linear output."""
    layers, size = [], n_in
    for _ in range(hidden_layers):
        layers.append(nn.Linear(size, width))
        layers.append(nn.ReLU())
        size = width
    layers.append(nn.Linear(size, n_out))
    return nn.Sequential(*layers)


class Policy(nn.Module):
    """tanh-squashed diagonal Gaussian; returns a sample and its log-probability."""

    def __init__(self, obs, width):
        super().__init__()
        self.net = relu_net(obs, 2 * ACTIONS, width, 2)

    def forward(self, obs):
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        log_std = log_std.clamp(-20.0, 2.0)
        std = log_std.exp()
        pre_tanh = mean + std * torch.randn_like(mean)
        gauss = -0.5 * ((pre_tanh - mean) / std).pow(2) - log_std - HALF_LOG_2PI
        # log(1 - tanh(u)^2) written stably: 2 (log 2 - u - softplus(-2u)).
        squash = 2.0 * (LOG_2 - pre_tanh - F.softplus(-2.0 * pre_tanh))
        return torch.tanh(pre_tanh), gauss.sum(-1) - squash.sum(-1)


class TwinCritic:
    """Two Q networks of 3 hidden layers, their Polyak targets and one Adam over both."""

    def __init__(self, obs, width):
        self.online = [relu_net(obs + ACTIONS, 1, width, 3) for _ in range(2)]
        self.target = [relu_net(obs + ACTIONS, 1, width, 3) for _ in range(2)]
        for src, dst in zip(self.online, self.target):
            dst.load_state_dict(src.state_dict())
        params = [p for net in self.online for p in net.parameters()]
        self.adam = torch.optim.Adam(params, lr=LEARNING_RATE)

    @staticmethod
    def smaller(nets, obs, act):
        x = torch.cat((obs, act), dim=-1)
        return torch.min(nets[0](x), nets[1](x)).squeeze(-1)

    def fit(self, obs, act, target):
        x = torch.cat((obs, act), dim=-1)
        loss = F.mse_loss(self.online[0](x).squeeze(-1), target) + F.mse_loss(
            self.online[1](x).squeeze(-1), target)
        self.adam.zero_grad()
        loss.backward()
        self.adam.step()

    @torch.no_grad()
    def follow(self):
        for src, dst in zip(self.online, self.target):
            for p, q in zip(src.parameters(), dst.parameters()):
                q.mul_(1.0 - POLYAK).add_(POLYAK * p)


def flat(grads):
    return torch.cat([g.reshape(-1) for g in grads])


def restricted(g1, g2):
    """The c = 0 direction: g2 if it does not raise J1 to first order, else g2's part
    orthogonal to g1 scaled back to the length of g2."""
    along = torch.dot(g1, g2)
    if along >= 0:
        return g2
    ortho = g2 - (along / torch.dot(g1, g1)) * g1
    return ortho * (g2.norm() / ortho.norm())


def main():
    args = parse()
    torch.set_num_threads(args.threads)
    policy = Policy(args.obs, args.width)
    policy_adam = torch.optim.Adam(policy.parameters(), lr=LEARNING_RATE)
    log_temp = torch.zeros(1, requires_grad=True)
    temp_adam = torch.optim.Adam([log_temp], lr=LEARNING_RATE)
    critics = [TwinCritic(args.obs, args.width) for _ in range(args.stage)]

    obs = torch.randn(BATCH, args.obs)
    act = 2.0 * torch.rand(BATCH, ACTIONS) - 1.0
    reward = torch.rand(BATCH)
    next_obs = torch.randn(BATCH, args.obs)
    not_done = torch.ones(BATCH)
    params = list(policy.parameters())

    def gradient_step():
        temp = log_temp.exp().detach()
        with torch.no_grad():
            next_act, next_logp = policy(next_obs)
        for c in critics:
            with torch.no_grad():
                soft = TwinCritic.smaller(c.target, next_obs, next_act) - temp * next_logp
                target = reward + GAMMA * not_done * soft
            c.fit(obs, act, target)

        new_act, logp = policy(obs)
        losses = [(temp * logp - TwinCritic.smaller(c.online, obs, new_act)).mean()
                  for c in critics]
        if args.stage == 1:
            policy_adam.zero_grad()
            losses[0].backward()
        else:
            g1 = flat(torch.autograd.grad(losses[0], params, retain_graph=True))
            g2 = flat(torch.autograd.grad(losses[1], params))
            e, offset = restricted(g1, g2), 0
            for p in params:
                p.grad = e[offset:offset + p.numel()].view_as(p).clone()
                offset += p.numel()
        policy_adam.step()

        # Target entropy -|A|: the temperature rises when log pi is above |A|.
        temp_loss = -(log_temp * (logp.detach() - ACTIONS)).mean()
        temp_adam.zero_grad()
        temp_loss.backward()
        temp_adam.step()
        for c in critics:
            c.follow()

    for _ in range(5):
        gradient_step()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < args.seconds:
        gradient_step()
        steps += 1
    elapsed = time.perf_counter() - start
    print(f"torch {torch.__version__} stage={args.stage} obs={args.obs} H={args.width} "
          f"threads={args.threads}: {steps / elapsed:.1f} grad steps/s "
          f"({elapsed / steps * 1e3:.2f} ms/step)")


if __name__ == "__main__":
    main()

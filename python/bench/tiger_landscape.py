"""Tiger's value landscape over ooi's agent classes, from the exact value.

Why the learners do not learn Tiger (docs/defaults.md, "Tiger's landscape"):
this script maximises the exact discounted value of tiger.95 (the chain that
`ooi evaluate --agent` solves) over a class of agents, with exact gradients
(torch autograd through the linear solve), from many starts at once.

Classes (`--kind`):
- `learned`: N one-step options with learned OOIs (`options = "learned-N"`):
  the top level mu(w' | x', w) sees the option that ended, each option's
  action pi_w(a | x).
- `random`: 4 options with random OOIs (`options = "random-4"`): a memoryless
  top level mu(w' | x') over the two options the draw allows after w,
  policies pi_w(a | x) and terminations beta_w(x). Every draw (1,296, 66
  classes up to renaming the options) is searched: all deterministic
  one-step agents (a preference order per observation, an action per
  option and observation), then gradient ascent from the best three with
  every parameter free (stochastic policies, terminations).
- `none`: the same options, every option allowed after every other.

Semantics as ooi's evaluate.rs: at (s, x, w) act a ~ pi_w(x), end with
beta_w(x), then w' ~ mu(x', .) over the allowed options; the episode's first
observation comes from the first action (listen), as ooi's POMDP env draws
it; the start option is chosen among all. Checked: the counting controller
is worth 21.44 and listening forever -20.

Needs torch (a venv outside CI: python/bench/README-memory.md):
    python tiger_landscape.py --kind learned --options 4 --init-scale 0.1 --entropy 0,5
    python tiger_landscape.py --kind random
"""
import argparse
import itertools
import time

import torch

torch.set_default_dtype(torch.float64)
S, A, X = 2, 3, 2
GAMMA = 0.95
T = torch.zeros(A, S, S)
T[0] = torch.eye(2)
T[1:] = 0.5
O = torch.zeros(A, S, X)
O[0] = torch.tensor([[0.85, 0.15], [0.15, 0.85]])
O[1:] = 0.5
R = torch.tensor([[-1.0, -100.0, 10.0], [-1.0, 10.0, -100.0]])  # R[s][a]: listen, open-left, open-right
B0 = torch.tensor([0.5, 0.5])


def value(pi, beta, mu, mu0):
    """Exact values of a batch of agents: pi (B, W, X, A), beta (B, W, X),
    mu (B, W, X, W) the next option after w at x', mu0 (B, X, W) the first."""
    b, w = pi.shape[0], pi.shape[1]
    n = S * X * w
    reward = torch.einsum("bwxa,sa->bsxw", pi, R)
    k = torch.einsum("bwxa,ast,aty->bsxwty", pi, T, O)
    stay = (1 - beta)[:, :, :, None, None] * torch.eye(w)[None, :, None, None, :]
    switch = beta[:, :, :, None, None] * mu[:, :, None, :, :]
    p = GAMMA * torch.einsum("bsxwty,bwxyv->bsxwtyv", k, stay + switch).reshape(b, n, n)
    v = torch.linalg.solve(torch.eye(n) - p, reward.reshape(b, n, 1)).reshape(b, S, X, w)
    return torch.einsum("s,sx,bxw,bsxw->b", B0, O[0], mu0, v)


def entropy(logits):
    return -(torch.softmax(logits, -1) * torch.log_softmax(logits, -1)).sum(-1).flatten(1).sum(-1)


def learned(w, starts, steps, lr, scale, bonus, seed, anneal=0.7):
    """Gradient ascent over the learned-OOI class, an entropy bonus on every
    row falling linearly to 0 over the first `anneal` of the steps."""
    torch.manual_seed(seed)
    lm = (scale * torch.randn(starts, w, X, w)).requires_grad_()
    lm0 = (scale * torch.randn(starts, X, w)).requires_grad_()
    lp = (scale * torch.randn(starts, w, X, A)).requires_grad_()
    opt = torch.optim.Adam([lm, lm0, lp], lr=lr)
    for it in range(steps):
        c = bonus * max(0.0, 1 - it / (anneal * steps))
        v = value(torch.softmax(lp, -1), torch.ones(starts, w, X), torch.softmax(lm, -1), torch.softmax(lm0, -1))
        opt.zero_grad()
        (-(v + c * (entropy(lm) + entropy(lm0) + entropy(lp))).sum()).backward()
        opt.step()
    return v.detach()


def draw_classes(w=4):
    """The draws of random-4 (each option allows 2 of the 4 after it), up to
    renaming the options: {class: number of draws}."""
    pairs = list(itertools.combinations(range(w), 2))
    classes = {}
    for d in itertools.product(pairs, repeat=w):
        keys = []
        for sg in itertools.permutations(range(w)):
            nd = [None] * w
            for p in range(w):
                nd[sg[p]] = tuple(sorted(sg[q] for q in d[p]))
            keys.append(tuple(nd))
        k = min(keys)
        classes[k] = classes.get(k, 0) + 1
    return classes


def allowed(succ, w=4):
    mask = torch.zeros(w, w, dtype=torch.bool)
    for p, nexts in enumerate(succ):
        mask[p, list(nexts)] = True
    return mask


def deterministic_best(succ, w=4, top=3):
    """Every deterministic one-step agent of a draw: the best `top`."""
    mask = allowed(succ, w)
    acts = torch.tensor(list(itertools.product(range(A), repeat=w * X)))
    pi = torch.nn.functional.one_hot(acts, A).double().reshape(-1, w, X, A)
    orders = list(itertools.permutations(range(w)))
    best, seen = [], set()
    for o_left in orders:
        for o_right in orders:
            # Tiger's mirror (states, hearings, doors swapped) maps (left,
            # right, actions) to (right, left, mirrored actions), same value.
            if o_right < o_left:
                continue
            rank = torch.zeros(X, w)
            for i, o in enumerate(o_left):
                rank[0, o] = w - i
            for i, o in enumerate(o_right):
                rank[1, o] = w - i
            choice = rank[None].expand(w, X, w).masked_fill(~mask[:, None, :], -1e9).argmax(-1)
            key = (tuple(choice.flatten().tolist()), tuple(rank.argmax(-1).tolist()))
            if key in seen:
                continue
            seen.add(key)
            mu = torch.nn.functional.one_hot(choice, w).double()
            mu0 = torch.nn.functional.one_hot(rank.argmax(-1), w).double()
            n = pi.shape[0]
            v = value(pi, torch.ones(n, w, X), mu[None].expand(n, w, X, w), mu0[None].expand(n, X, w))
            i = v.argmax().item()
            best.append((v[i].item(), o_left, o_right, acts[i].tolist()))
    best.sort(reverse=True)
    return best[:top]


def polish(succ, start, w=4, steps=600, lr=0.03):
    """Gradient ascent from a deterministic agent, every parameter free."""
    _, o_left, o_right, acts = start
    mask = allowed(succ, w)
    lm = torch.zeros(1, X, w)
    for i, o in enumerate(o_left):
        lm[0, 0, o] = 3.0 * (w - i)
    for i, o in enumerate(o_right):
        lm[0, 1, o] = 3.0 * (w - i)
    lp = torch.full((1, w, X, A), -4.0)
    for k, a in enumerate(acts):
        lp[0, k // X, k % X, a] = 4.0
    lb = torch.full((1, w, X), 4.0)
    params = [t.requires_grad_() for t in (lm, lp, lb)]
    opt = torch.optim.Adam(params, lr=lr)
    best = -1e9
    for _ in range(steps):
        logits = lm[:, None].expand(1, w, X, w).masked_fill(~mask[None, :, None, :], -1e30)
        v = value(torch.softmax(lp, -1), torch.sigmoid(lb), torch.softmax(logits, -1), torch.softmax(lm, -1))
        best = max(best, v.item())
        opt.zero_grad()
        (-v.sum()).backward()
        opt.step()
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kind", choices=["learned", "random", "none"], default="learned")
    ap.add_argument("--options", type=int, default=4, help="options of the learned class")
    ap.add_argument("--starts", type=int, default=64, help="starts of gradient ascent at once")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--lr", type=float, default=0.05)
    ap.add_argument("--init-scale", type=float, default=0.1, help="std of the starting logits (0.1: near uniform)")
    ap.add_argument("--entropy", default="0", help="comma-separated entropy bonuses, annealed to 0")
    ap.add_argument("--target", type=float, default=19.3)
    a = ap.parse_args()
    t = time.time()
    if a.kind == "learned":
        for bonus in (float(x) for x in a.entropy.split(",")):
            v = learned(a.options, a.starts, a.steps, a.lr, a.init_scale, bonus, 0)
            print(f"learned-{a.options}, init scale {a.init_scale}, entropy {bonus}: >= {a.target} in "
                  f"{(v >= a.target).sum().item()}/{a.starts}, median {v.median().item():.2f}, "
                  f"best {v.max().item():.2f}; {time.time() - t:.0f} s", flush=True)
        return
    classes = sorted(draw_classes().items()) if a.kind == "random" else [((tuple(range(4)),) * 4, 1)]
    overall = (-1e9, None)
    for succ, count in classes:
        top = deterministic_best(list(succ))
        polished = max(polish(list(succ), s) for s in top)
        print(f"{succ} ({count} draws): best deterministic one-step {top[0][0]:.3f}; polished {polished:.3f}; "
              f"{time.time() - t:.0f} s", flush=True)
        overall = max(overall, (max(polished, top[0][0]), succ))
    print(f"best of every draw: {overall[0]:.3f} at {overall[1]}")


if __name__ == "__main__":
    main()

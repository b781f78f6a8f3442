#!/usr/bin/env python3
"""PyTorch CPU baseline for `orion-sim bench nn`.

Evaluates the ORION PolicyNet forward (orion-reference.md §8, dense masks as the reference
feeds them) with PyTorch on the same weights and observation files as the Rust benchmark, and
prints one `RESULT {json}` line per configuration (batch 1, and the whole team stacked).
Needs torch, numpy and safetensors; the thread count follows OMP_NUM_THREADS (default 1).

    python3 benches/torch_forward.py --weights W.safetensors --obs a0.json a1.json a2.json
"""
import argparse
import json
import math
import os
import time

import torch
import torch.nn.functional as F

HEADS, D = 8, 128


def load_weights(path):
    if path.endswith(".safetensors"):
        from safetensors.torch import load_file
        return load_file(path)
    ck = torch.load(path, map_location="cpu", weights_only=True)
    return ck["policy_model"] if "policy_model" in ck else ck


def dense_mask(adj, n):
    m = torch.ones(n, n, dtype=torch.bool)
    for i, row in enumerate(adj):
        if row:
            m[i, torch.tensor(row, dtype=torch.long)] = False
    return m


def mha(w, p, q, kv, mask):
    """q: (B, nq, D), kv: (B, nk, D), mask: bool (B, nq, nk), True = masked, or None."""
    B, nq, _ = q.shape
    nk = kv.shape[1]
    hd = D // HEADS

    def proj(x, name, n):
        W = w[f"{p}.{name}"].permute(1, 0, 2).reshape(D, D)
        return (x @ W).view(B, n, HEADS, hd).transpose(1, 2)

    Q, K, V = proj(q, "w_query", nq), proj(kv, "w_key", nk), proj(kv, "w_value", nk)
    U = (Q @ K.transpose(-1, -2)) * (1.0 / math.sqrt(hd))
    if mask is not None:
        U = U.masked_fill(mask[:, None], -1e8)
    A = torch.softmax(U, dim=-1)
    O = (A @ V).transpose(1, 2).reshape(B, nq, D)
    return O @ w[f"{p}.w_out"].reshape(D, D)


def ln(w, p, x):
    return F.layer_norm(x, (D,), w[f"{p}.normalizer.weight"], w[f"{p}.normalizer.bias"], 1e-5)


def ff(w, p, x):
    h = F.relu(F.linear(x, w[f"{p}.0.weight"], w[f"{p}.0.bias"]))
    return F.linear(h, w[f"{p}.2.weight"], w[f"{p}.2.bias"])


def encoder_layer(w, p, x, mask):
    h = x + mha(w, f"{p}.multiHeadAttention", ln(w, f"{p}.normalization1", x), ln(w, f"{p}.normalization1", x), mask)
    return h + ff(w, f"{p}.feedForward", ln(w, f"{p}.normalization2", h))


def decoder_layer(w, p, tgt, mem, mask):
    q = ln(w, f"{p}.normalization1", tgt)
    m = ln(w, f"{p}.normalization1", mem)
    h = tgt + mha(w, f"{p}.multiHeadAttention", q, m, mask)
    return h + ff(w, f"{p}.feedForward", ln(w, f"{p}.normalization2", h))


def policy_forward(w, x, xn, m, mn, cur, prev, edges, edge_pad):
    """x, xn: (B, n, 9); m, mn: (B, n, n) bool; cur: (B,) long; prev: (B,) long;
    edges: (B, k) long; edge_pad: (B, k) bool."""
    B = x.shape[0]
    e = F.linear(x, w["initial_embedding.weight"], w["initial_embedding.bias"])
    en = F.linear(xn, w["initial_embedding.weight"], w["initial_embedding.bias"])
    for i in range(6):
        e = encoder_layer(w, f"encoder.layers.{i}", e, m)
        en = encoder_layer(w, f"update_graph_encoder.layers.{i}", en, mn)
    g = decoder_layer(w, "feature_combine.layers.0", e, en, None)
    ar = torch.arange(B)
    c = g[ar, cur][:, None]  # (B, 1, D)
    t = c + w["option_embedding1.weight"][prev][:, None]
    t = F.linear(F.relu(F.linear(t, w["termination_head.0.weight"], w["termination_head.0.bias"])),
                 w["termination_head.2.weight"], w["termination_head.2.bias"]).view(B)
    term = torch.sigmoid(t) > 0.5
    option = torch.where(term, 1 - prev, prev)
    h = c + w["option_embedding2.weight"][option][:, None]
    d = decoder_layer(w, "decoder.layers.0", h, g, None)
    s = F.linear(torch.cat([d, h], -1), w["current_embedding.weight"], w["current_embedding.bias"])
    nb = torch.gather(g, 1, edges[:, :, None].expand(-1, -1, D))
    Q = s @ w["pointer.w_query"]
    K = nb @ w["pointer.w_key"]
    U = 10.0 * torch.tanh((Q @ K.transpose(-1, -2)) / math.sqrt(D))
    U = U.masked_fill(edge_pad[:, None], -1e8)
    return torch.log_softmax(U, -1)[:, 0], t, option


def tensors(obs_list):
    n = len(obs_list[0]["node_inputs"])
    assert all(len(o["node_inputs"]) == n for o in obs_list), "a team shares its node set"
    k = max(len(o["current_edge"]) for o in obs_list)
    x = torch.tensor([o["node_inputs"] for o in obs_list], dtype=torch.float32)
    xn = torch.tensor([o["navi_node_inputs"] for o in obs_list], dtype=torch.float32)
    m = torch.stack([dense_mask(o["edge_adj"], n) for o in obs_list])
    mn = torch.stack([dense_mask(o["navi_adj"], n) for o in obs_list])
    cur = torch.tensor([o["current_index"] for o in obs_list])
    prev = torch.tensor([o["prev_option"] for o in obs_list])
    edges = torch.tensor([o["current_edge"] + [0] * (k - len(o["current_edge"])) for o in obs_list])
    pad = torch.tensor([o["edge_padding_mask"] + [1] * (k - len(o["edge_padding_mask"])) for o in obs_list]).bool()
    return x, xn, m, mn, cur, prev, edges, pad


def bench(fn, iters):
    """Per-call ms after one warm-up: wall mean and min, process CPU mean (over the loop)."""
    fn()
    wall = []
    c0 = time.process_time()
    for _ in range(iters):
        t0 = time.perf_counter()
        fn()
        wall.append((time.perf_counter() - t0) * 1e3)
    cpu = (time.process_time() - c0) * 1e3 / iters
    return {"wall_mean_ms": sum(wall) / len(wall), "wall_min_ms": min(wall), "cpu_mean_ms": cpu}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", required=True)
    ap.add_argument("--obs", nargs="+", required=True)
    ap.add_argument("--iters", type=int, default=10)
    a = ap.parse_args()
    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))
    w = {k: v.float() for k, v in load_weights(a.weights).items()}
    obs = [json.load(open(p)) for p in a.obs]
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s)")
    with torch.inference_mode():
        one = tensors(obs[:1])
        logp, t, _ = policy_forward(w, *one)
        if "output" in obs[0]:
            ref = torch.tensor(obs[0]["output"]["logp"], dtype=torch.float64)
            ok = ref > -1e7
            dev = (logp[0].double() - ref)[ok].abs().max().item()
            print(f"parity vs fixture output: max |logp diff| {dev:.2e}, "
                  f"|logit diff| {abs(t[0].item() - obs[0]['output']['termination_logit']):.2e}")
        r = bench(lambda: policy_forward(w, *one), a.iters)
        print("RESULT " + json.dumps({"engine": "dense", "batch": 1, **r}))
        if len(obs) > 1:
            team = tensors(obs)
            r = bench(lambda: policy_forward(w, *team), a.iters)
            print("RESULT " + json.dumps({"engine": "dense", "batch": len(obs), **r}))


if __name__ == "__main__":
    main()

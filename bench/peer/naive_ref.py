"""Naive float64 numpy GestureXL forward (eval mode), written straight from docs/model-spec.md §1-§4.

Test oracle only: per-query, per-key loops, no rel_shift, no batching tricks, so it shares
no code path with gxl_torch.py. weights: {docs/model-spec.md §5 name: ndarray}; cfg: config dict.
"""
import numpy as np


def layer_norm(x, g, b):
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + 1e-5) * g + b


def sinusoid(dist, d):
    w = np.array([10000.0 ** (-2.0 * k / d) for k in range(d // 2)])
    return np.concatenate([np.sin(dist * w), np.cos(dist * w)])


def attention(W, prefix, z, c, mem, u, v, H, Dh, cross):
    """z, c: [Q, d]; mem: [M, d]. Returns LN_a(z + o_net(attn)) for one lane."""
    Q, d = z.shape
    chat = np.concatenate([mem, c], 0)
    K = chat.shape[0]
    M = K - Q
    HD = H * Dh
    if cross:
        q = z @ W[prefix + "q_net.weight"].T
        kv = chat @ W[prefix + "kv_net.weight"].T
        k, vv = kv[:, :HD], kv[:, HD:]
    else:
        qkv = chat @ W[prefix + "qkv_net.weight"].T
        q, k, vv = qkv[M:, :HD], qkv[:, HD:2 * HD], qkv[:, 2 * HD:]
    P = np.stack([sinusoid(K - 1 - r, d) for r in range(K)])
    R = P @ W[prefix + "r_net.weight"].T
    o = np.zeros((Q, HD))
    for h in range(H):
        sl = slice(h * Dh, (h + 1) * Dh)
        for i in range(Q):
            s = np.full(K, -np.inf)
            for j in range(M + i + 1):  # causal: key j visible iff j <= M + i
                s[j] = ((q[i, sl] + u[h]) @ k[j, sl] + (q[i, sl] + v[h]) @ R[j + Q - 1 - i, sl]) / np.sqrt(Dh)
            a = np.exp(s - s.max())
            a /= a.sum()
            o[i, sl] = a @ vv[:, sl]
    return layer_norm(z + o @ W[prefix + "o_net.weight"].T,
                      W[prefix + "layer_norm.weight"], W[prefix + "layer_norm.bias"])


def ff(W, prefix, x):
    h = np.maximum(0.0, x @ W[prefix + "CoreNet.0.weight"].T + W[prefix + "CoreNet.0.bias"])
    y = h @ W[prefix + "CoreNet.3.weight"].T + W[prefix + "CoreNet.3.bias"]
    return layer_norm(x + y, W[prefix + "layer_norm.weight"], W[prefix + "layer_norm.bias"])


def forward_sequence(W, cfg, ma, mt, ms, ia, it, isp):
    """Inputs [B,T,Da], [B,T,Dt], [B] ints, same for the interlocutor. Returns [B,T,P]."""
    W = {k: np.asarray(x, dtype=np.float64) for k, x in W.items()}
    H, Dh, d = cfg["n_head"], cfg["d_head"], cfg["d_model"]
    ns, nc, L, Qs = cfg["n_self"], cfg["n_cross"], cfg["mem_len"], cfg["seg_len"]
    u, v = W["r_w_bias"], W["r_r_bias"]
    B, T, _ = ma.shape
    out = np.zeros((B, T, cfg["pose_dim"]))
    for b in range(B):
        mems = [np.zeros((0, d)) for _ in range(ns + nc)]

        def embed(a, t, s):
            e = np.repeat(W["speaker_embedding.weight"][int(s)][None], a.shape[0], 0)
            x = np.concatenate([e, a, t], 1)
            return x @ W["feature_embedding.weight"].T + W["feature_embedding.bias"]

        for s0 in range(0, T, Qs):
            s1 = min(T, s0 + Qs)
            xm = embed(ma[b, s0:s1], mt[b, s0:s1], ms[b])
            xi = embed(ia[b, s0:s1], it[b, s0:s1], isp[b])
            inputs = []
            h = xm
            for l in range(ns):
                inputs.append(h)
                p = f"encoder_layers.{l}."
                h = ff(W, p + "pos_ff.", attention(W, p + "dec_attn.", h, h, mems[l], u, v, H, Dh, False))
            c = xi
            for j in range(nc):
                inputs.append(c)
                p = f"decoder_layers.{j}."
                c = ff(W, p + "pos_ff.", attention(W, p + "dec_attn.", h, c, mems[ns + j], u, v, H, Dh, True))
            last = c if nc else h
            out[b, s0:s1] = last @ W["decoder.weight"].T + W["decoder.bias"]
            for n in range(ns + nc):
                full = np.concatenate([mems[n], inputs[n]], 0)
                mems[n] = full[max(0, full.shape[0] - L):] if L > 0 else np.zeros((0, d))
    return out

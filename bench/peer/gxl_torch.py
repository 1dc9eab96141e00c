"""GestureXL in PyTorch: the peer the C++ implementation is timed against (docs/performance.md).

An independent implementation of docs/model-spec.md (Transformer-XL, relative attention,
shared r_w_bias/r_r_bias, post-LN, self + cross layers, per-layer memory). Parameter names
are exactly docs/model-spec.md §5, so load_state_dict() takes a GestureXL checkpoint one to one.

Layout is batch-major: hidden [B, T, d], scores [B, H, Q, K]. Memory per layer is [B, M, d]
(None when empty); forward() returns the new memory, detached and truncated to mem_len.
"""
import json
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

CONFIG_KEYS = ("d_model", "n_head", "d_head", "d_inner", "n_self", "n_cross", "dropout",
               "dropatt", "mem_len", "seg_len", "speaker_dim", "n_speakers", "audio_dim",
               "text_dim", "pose_dim")
_FLOAT_KEYS = ("dropout", "dropatt")


def check_config(cfg, where="config"):
    """Returns a clean dict of the 15 keys; extra keys are ignored (the C++ config has more)."""
    if not isinstance(cfg, dict):
        raise ValueError(f"{where}: expected a JSON object")
    out = {}
    for k in CONFIG_KEYS:
        if k not in cfg:
            raise ValueError(f"{where}: missing key '{k}'")
        v = cfg[k]
        if k in _FLOAT_KEYS:
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not 0.0 <= v < 1.0:
                raise ValueError(f"{where}: '{k}' = {v!r}, expected a number in [0, 1)")
            out[k] = float(v)
        else:
            if not isinstance(v, int) or isinstance(v, bool):
                raise ValueError(f"{where}: '{k}' = {v!r}, expected an integer")
            lo = 0 if k in ("mem_len", "n_cross", "audio_dim", "text_dim") else 1
            if v < lo:
                raise ValueError(f"{where}: '{k}' = {v}, expected >= {lo}")
            out[k] = v
    if out["d_model"] % 2:
        raise ValueError(f"{where}: 'd_model' = {out['d_model']}, expected even (sin/cos halves)")
    return out


def load_config(path):
    try:
        with open(path) as f:
            cfg = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read config JSON ({e})") from None
    return check_config(cfg, str(path))


def position_table(K, d, device=None, dtype=torch.float32):
    """[K, d]: row r is the sinusoid of distance K-1-r, sin half then cos half."""
    dist = torch.arange(K - 1, -1, -1, device=device, dtype=dtype)
    inv_freq = torch.pow(10000.0, -torch.arange(0, d, 2, device=device, dtype=dtype) / d)
    ang = torch.outer(dist, inv_freq)
    return torch.cat([ang.sin(), ang.cos()], dim=-1)


def rel_shift(x):
    """[B, H, Q, K] -> [B, H, Q, K]; out[..., i, j] = x[..., i, j+Q-1-i] wherever j <= i+M.

    The pad/reinterpret trick of the official code; entries above the causal band are
    garbage and must be masked by the caller.
    """
    B, H, Q, K = x.shape
    padded = torch.cat([x.new_zeros(B, H, Q, 1), x], dim=-1)  # [B, H, Q, K+1]
    return padded.view(B, H, K + 1, Q)[:, :, 1:].view(B, H, Q, K)


def causal_mask(Q, M, device=None):
    """[Q, K] bool, True = hidden: key j is visible to query i iff j <= M + i."""
    return torch.ones(Q, M + Q, dtype=torch.bool, device=device).triu_(1 + M)


class RelAttention(nn.Module):
    """Relative multi-head attention + residual + post-LN (docs/model-spec.md §2, §3).

    forward(z [B,Q,d], c [B,Q,d], mem [B,M,d] | None, pos [K,d], u [H,Dh], v [H,Dh]) -> [B,Q,d]
    Self layers pass c = z and use qkv_net; cross layers use q_net on z and kv_net on [mem; c].
    """

    def __init__(self, cfg, cross):
        super().__init__()
        d, H, Dh = cfg["d_model"], cfg["n_head"], cfg["d_head"]
        self.n_head, self.d_head, self.cross = H, Dh, cross
        self.scale = 1.0 / math.sqrt(Dh)
        if cross:
            self.q_net = nn.Linear(d, H * Dh, bias=False)
            self.kv_net = nn.Linear(d, 2 * H * Dh, bias=False)
        else:
            self.qkv_net = nn.Linear(d, 3 * H * Dh, bias=False)
        self.r_net = nn.Linear(d, H * Dh, bias=False)
        self.o_net = nn.Linear(H * Dh, d, bias=False)
        self.layer_norm = nn.LayerNorm(d, eps=1e-5)
        self.drop = nn.Dropout(cfg["dropout"])
        self.dropatt = nn.Dropout(cfg["dropatt"]) if cfg["dropatt"] > 0 else nn.Identity()

    def forward(self, z, c, mem, pos, u, v):
        B, Q, _ = z.shape
        H, Dh, HD = self.n_head, self.d_head, self.n_head * self.d_head
        cat = c if mem is None else torch.cat([mem, c], dim=1)  # [B, K, d]
        K = cat.shape[1]
        M = K - Q
        if self.cross:
            q = self.q_net(z)
            kv = self.kv_net(cat)
        else:
            # q is only needed for the last Q rows (= c itself): skip the memory rows' q.
            w = self.qkv_net.weight
            q = F.linear(c, w[:HD])
            kv = F.linear(cat, w[HD:])
        q = q.view(B, Q, H, Dh)
        k, val = kv.view(B, K, 2, H, Dh).unbind(dim=2)  # [B, K, H, Dh] each
        rk = self.r_net(pos).view(K, H, Dh)

        # Scale folded into the (small) query side instead of the [B,H,Q,K] scores.
        qu = (q + u).mul_(self.scale)
        qv = (q + v).mul_(self.scale)
        ac = torch.einsum("bqhd,bkhd->bhqk", qu, k)  # [B, H, Q, K]
        bd = rel_shift(torch.einsum("bqhd,khd->bhqk", qv, rk))  # [B, H, Q, K]
        score = ac.add_(bd).masked_fill_(causal_mask(Q, M, z.device), float("-inf"))
        prob = self.dropatt(torch.softmax(score, dim=-1))
        o = torch.einsum("bhqk,bkhd->bqhd", prob, val).reshape(B, Q, HD)
        return self.layer_norm(z + self.drop(self.o_net(o)))


class PositionwiseFF(nn.Module):
    """[B,Q,d] -> [B,Q,d]: LN(x + Drop(W2 Drop(ReLU(W1 x + b1)) + b2))."""

    def __init__(self, cfg):
        super().__init__()
        d, di, p = cfg["d_model"], cfg["d_inner"], cfg["dropout"]
        self.CoreNet = nn.Sequential(nn.Linear(d, di), nn.ReLU(inplace=True), nn.Dropout(p),
                                     nn.Linear(di, d), nn.Dropout(p))
        self.layer_norm = nn.LayerNorm(d, eps=1e-5)

    def forward(self, x):
        return self.layer_norm(x + self.CoreNet(x))


class Layer(nn.Module):
    def __init__(self, cfg, cross):
        super().__init__()
        self.dec_attn = RelAttention(cfg, cross)
        self.pos_ff = PositionwiseFF(cfg)

    def forward(self, z, c, mem, pos, u, v):
        return self.pos_ff(self.dec_attn(z, c, mem, pos, u, v))


class GestureXL(nn.Module):
    """forward(main_audio [B,Q,Da], main_text [B,Q,Dt], main_speaker [B] long,
    inter_audio, inter_text, inter_speaker, mems list | None) -> (y [B,Q,P], new_mems).

    mems has n_self + n_cross entries (self layers first), each [B,M,d] or None.
    """

    def __init__(self, cfg):
        super().__init__()
        cfg = check_config(cfg)
        self.cfg = cfg
        d, H, Dh = cfg["d_model"], cfg["n_head"], cfg["d_head"]
        self.r_w_bias = nn.Parameter(torch.empty(H, Dh).normal_(0.0, 0.02))
        self.r_r_bias = nn.Parameter(torch.empty(H, Dh).normal_(0.0, 0.02))
        self.speaker_embedding = nn.Embedding(cfg["n_speakers"], cfg["speaker_dim"])
        self.feature_embedding = nn.Linear(cfg["speaker_dim"] + cfg["audio_dim"] + cfg["text_dim"], d)
        self.encoder_layers = nn.ModuleList([Layer(cfg, cross=False) for _ in range(cfg["n_self"])])
        self.decoder_layers = nn.ModuleList([Layer(cfg, cross=True) for _ in range(cfg["n_cross"])])
        self.drop = nn.Dropout(cfg["dropout"])
        self.decoder = nn.Linear(d, cfg["pose_dim"])

    def n_mems(self):
        return len(self.encoder_layers) + len(self.decoder_layers)

    def _embed(self, audio, text, speaker):
        B, Q, _ = audio.shape
        spk = self.speaker_embedding(speaker).unsqueeze(1).expand(B, Q, -1)
        return torch.cat([spk, audio, text], dim=-1)

    def _update(self, mem, x):
        L = self.cfg["mem_len"]
        if L == 0:
            return None
        with torch.no_grad():
            full = x if mem is None else torch.cat([mem, x], dim=1)
            return full[:, -L:].detach()

    def forward(self, main_audio, main_text, main_speaker, inter_audio, inter_text, inter_speaker,
                mems=None):
        B, Q, _ = main_audio.shape
        if mems is None:
            mems = [None] * self.n_mems()
        # Both streams share feature_embedding: one GEMM over [2B, Q, F].
        feats = torch.cat([self._embed(main_audio, main_text, main_speaker),
                           self._embed(inter_audio, inter_text, inter_speaker)], dim=0)
        x = self.drop(self.feature_embedding(feats))
        xm, xi = x[:B], x[B:]

        pos_cache = {}  # one (dropped-out) position table per key length, shared by all layers

        def pos(mem):
            K = Q + (0 if mem is None else mem.shape[1])
            if K not in pos_cache:
                pos_cache[K] = self.drop(position_table(K, self.cfg["d_model"], x.device, x.dtype))
            return pos_cache[K]

        u, v = self.r_w_bias, self.r_r_bias
        new_mems = []
        h = xm
        for l, layer in enumerate(self.encoder_layers):
            m = mems[l]
            new_mems.append(self._update(m, h))
            h = layer(h, h, m, pos(m), u, v)
        h_enc = h
        c = xi
        for j, layer in enumerate(self.decoder_layers):
            m = mems[len(self.encoder_layers) + j]
            new_mems.append(self._update(m, c))
            c = layer(h_enc, c, m, pos(m), u, v)
        out = c if len(self.decoder_layers) else h_enc
        return self.decoder(self.drop(out)), new_mems


def load_weights(model, tensors, where="weights"):
    """tensors: {name: ndarray}. Strict: every docs/model-spec.md §5 key, exact shapes, nothing extra."""
    own = model.state_dict()
    missing = sorted(set(own) - set(tensors))
    extra = sorted(set(tensors) - set(own))
    if missing or extra:
        raise ValueError(f"{where}: missing keys {missing[:5]}, unexpected keys {extra[:5]}")
    for k, t in own.items():
        if tuple(tensors[k].shape) != tuple(t.shape):
            raise ValueError(f"{where}: '{k}' has shape {list(tensors[k].shape)}, expected {list(t.shape)}")
    model.load_state_dict({k: torch.from_numpy(tensors[k]).to(own[k].dtype) for k in own}, strict=True)


def run_segments(model, main_audio, main_text, main_speaker, inter_audio, inter_text,
                 inter_speaker, seg_len):
    """Segment-by-segment forward over [B,T,...] from empty memory -> [B,T,P]; last segment may be short."""
    T = main_audio.shape[1]
    mems = None
    outs = []
    for s in range(0, T, seg_len):
        e = min(T, s + seg_len)
        y, mems = model(main_audio[:, s:e], main_text[:, s:e], main_speaker,
                        inter_audio[:, s:e], inter_text[:, s:e], inter_speaker, mems)
        outs.append(y)
    return torch.cat(outs, dim=1)

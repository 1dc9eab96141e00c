#!/usr/bin/python3
"""Makes the fixtures in testdata/safetensors/ with numpy only (no safetensors package), plus,
when torch is importable, a reference run of torch.optim.AdamW.

  /usr/bin/python3 scripts/make_safetensors_fixture.py [OUT_DIR]   (default testdata/safetensors)

Files:
  tiny_model.safetensors  every docs/model-spec.md §5 key for the tiny config below, F32, written in
                          declaration order (not sorted, unlike our writer), header padded to 8 bytes,
                          metadata "gesturexl.config" and "format": "pt" (as torch's save_file adds).
                          Element j of the k-th tensor (declaration order) is value(k, j) below, which
                          is exact in float32, so the C++ test recomputes it.
  dtypes.safetensors      the same 8 values (F16 subnormals and inf included) as F32, F64, F16 and BF16 (all exact in each), plus an I64
                          tensor, to test dtype conversion and the unsupported-dtype error.
  adamw_torch.safetensors torch.optim.AdamW (foreach=False) on float32 tensors "a" [3, 4] and "b" [5]
                          over 4 steps, "b" getting no gradient (grad None) on step 2: initial values
                          init.*, gradients grad.<step>.*, results final.*, exp_avg.*, exp_avg_sq.*;
                          hyper-parameters and per-tensor steps in metadata "adamw".
"""
import json
import os
import struct
import sys

import numpy as np

TINY = {"d_model": 8, "n_head": 2, "d_head": 4, "d_inner": 16, "n_self": 1, "n_cross": 1,
        "dropout": 0.1, "dropatt": 0.0, "mem_len": 4, "seg_len": 4, "speaker_dim": 2,
        "n_speakers": 2, "audio_dim": 3, "text_dim": 2, "pose_dim": 9}


def spec_keys(c):
    """(name, shape) in docs/model-spec.md §5 order."""
    d, H, Dh, di = c["d_model"], c["n_head"], c["d_head"], c["d_inner"]
    hd = H * Dh
    keys = [("r_w_bias", [H, Dh]), ("r_r_bias", [H, Dh]),
            ("speaker_embedding.weight", [c["n_speakers"], c["speaker_dim"]]),
            ("feature_embedding.weight", [d, c["speaker_dim"] + c["audio_dim"] + c["text_dim"]]),
            ("feature_embedding.bias", [d])]

    def tail(p):
        return [(p + "dec_attn.r_net.weight", [hd, d]), (p + "dec_attn.o_net.weight", [d, hd]),
                (p + "dec_attn.layer_norm.weight", [d]), (p + "dec_attn.layer_norm.bias", [d]),
                (p + "pos_ff.CoreNet.0.weight", [di, d]), (p + "pos_ff.CoreNet.0.bias", [di]),
                (p + "pos_ff.CoreNet.3.weight", [d, di]), (p + "pos_ff.CoreNet.3.bias", [d]),
                (p + "pos_ff.layer_norm.weight", [d]), (p + "pos_ff.layer_norm.bias", [d])]

    for l in range(c["n_self"]):
        p = f"encoder_layers.{l}."
        keys += [(p + "dec_attn.qkv_net.weight", [3 * hd, d])] + tail(p)
    for j in range(c["n_cross"]):
        p = f"decoder_layers.{j}."
        keys += [(p + "dec_attn.q_net.weight", [hd, d]), (p + "dec_attn.kv_net.weight", [2 * hd, d])] + tail(p)
    keys += [("decoder.weight", [c["pose_dim"], d]), ("decoder.bias", [c["pose_dim"]])]
    return keys


def value(k, j):
    """Exact in float32: an integer in [-1000, 1000] over 1024. The C++ test uses the same formula."""
    return float((k * 7919 + j * 104729) % 2001 - 1000) / 1024.0


def write(path, items, metadata, sort_keys):
    """items: [(name, ndarray)] written in the given order; header padded with spaces to 8 bytes."""
    header, chunks, pos = {}, [], 0
    for name, a in items:
        raw = np.ascontiguousarray(a).tobytes()
        code = {"<f4": "F32", "<f8": "F64", "<f2": "F16", "<i8": "I64"}.get(a.dtype.str, None)
        if name.endswith("@bf16"):
            name, code = name[:-5], "BF16"
        header[name] = {"dtype": code, "shape": list(a.shape), "data_offsets": [pos, pos + len(raw)]}
        chunks.append(raw)
        pos += len(raw)
    if metadata:
        header["__metadata__"] = metadata
    text = json.dumps(header, sort_keys=sort_keys, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for c in chunks:
            f.write(c)
    os.replace(tmp, path)


def tiny_model(out):
    items = []
    for k, (name, shape) in enumerate(spec_keys(TINY)):
        n = int(np.prod(shape))
        items.append((name, np.array([value(k, j) for j in range(n)], dtype="<f4").reshape(shape)))
    write(os.path.join(out, "tiny_model.safetensors"), items,
          {"format": "pt", "gesturexl.config": json.dumps(TINY)}, sort_keys=False)


def dtypes(out):
    v = np.array([0.0, 1.0, -2.5, 0.15625, 61440.0, -2.0**-15, 3 * 2.0**-24, np.inf])  # exact in F16 and BF16
    bf16 = (v.astype("<f4").view("<u4") >> 16).astype("<u2")
    assert np.array_equal((bf16.astype("<u4") << 16).view("<f4"), v.astype("<f4"))
    items = [("f32", v.astype("<f4").reshape(2, 4)), ("f64", v.astype("<f8")), ("f16", v.astype("<f2")),
             ("bf16@bf16", bf16), ("i64", np.array([1, -2, 3], dtype="<i8"))]
    write(os.path.join(out, "dtypes.safetensors"), items, {"note": "dtype conversion fixture"}, sort_keys=True)


def adamw(out):
    try:
        import torch
    except ImportError:
        print("torch not importable: adamw_torch.safetensors not regenerated")
        return
    rng = np.random.default_rng(20231)
    shapes = {"a": (3, 4), "b": (5,)}
    init = {k: rng.standard_normal(s).astype("<f4") for k, s in shapes.items()}
    params = {k: torch.tensor(v.copy()) for k, v in init.items()}
    hp = {"lr": 0.01, "betas": [0.9, 0.999], "eps": 1e-8, "weight_decay": 0.05}
    opt = torch.optim.AdamW([params["a"], params["b"]], lr=hp["lr"], betas=tuple(hp["betas"]), eps=hp["eps"],
                            weight_decay=hp["weight_decay"], foreach=False)
    items = [(f"init.{k}", v) for k, v in init.items()]
    for step in range(1, 5):
        for k, s in shapes.items():
            if k == "b" and step == 2:
                params[k].grad = None
                continue
            g = (rng.standard_normal(s) * (0.1 if step == 3 else 1.0)).astype("<f4")
            params[k].grad = torch.tensor(g)
            items.append((f"grad.{step}.{k}", g))
        opt.step()
    steps = {}
    for k in shapes:
        st = opt.state[params[k]]
        items += [(f"final.{k}", params[k].detach().numpy().astype("<f4")),
                  (f"exp_avg.{k}", st["exp_avg"].numpy().astype("<f4")),
                  (f"exp_avg_sq.{k}", st["exp_avg_sq"].numpy().astype("<f4"))]
        steps[k] = int(st["step"].item())
    hp["steps"] = steps
    hp["torch"] = torch.__version__
    write(os.path.join(out, "adamw_torch.safetensors"), items, {"adamw": json.dumps(hp)}, sort_keys=True)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "testdata",
                                                              "safetensors")
    os.makedirs(out, exist_ok=True)
    tiny_model(out)
    dtypes(out)
    adamw(out)


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""PyTorch peer of build/bench/gxl_perf: same subcommands, same JSON keys (docs/performance.md).

  peer_perf.py info                                   BLAS / threads / torch build as JSON
  peer_perf.py dump --config C --seed S --batch B --frames T --out DIR
  peer_perf.py dump-check DIR [--config C] [--tol 1e-4]
  peer_perf.py step (--config C | --quick-config) --batch B --mem M --iters N [--warmup W]
  peer_perf.py generate (--config C | --quick-config) --seconds S [--schedule layerwise|streaming] [--check]

Results go to stdout as one JSON object; diagnostics go to stderr. Exit 1 on a failed
check, 2 on bad input. Run with /usr/bin/python3 (Debian python3-torch 1.13).
"""
import argparse
import json
import os
import re
import resource
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gxl_torch  # noqa: E402
import safetensors_np  # noqa: E402

FPS = 30
# Small stand-in for configs/paper.json so the peer can be smoke-tested alone.
QUICK_CONFIG = {"d_model": 256, "n_head": 8, "d_head": 32, "d_inner": 1024, "n_self": 4, "n_cross": 2,
                "dropout": 0.2, "dropatt": 0.0, "mem_len": 180, "seg_len": 90, "speaker_dim": 8,
                "n_speakers": 32, "audio_dim": 171, "text_dim": 300, "pose_dim": 501}
INPUT_NAMES = ("main_audio", "main_text", "main_speaker", "inter_audio", "inter_text", "inter_speaker")


def peak_rss_bytes():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB


def blas_info():
    """Which BLAS torch really calls: build info plus the libraries mapped into this process."""
    torch.mm(torch.ones(8, 8), torch.ones(8, 8))  # make sure the BLAS is loaded
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            p = line.split()[-1]
            if re.search(r"(blas|lapack|mkl|gomp|iomp)[^/]*\.so", p):
                libs.add(p)
    corename = None
    for p in sorted(libs):
        if "openblas" in p:
            import ctypes
            lib = ctypes.CDLL(p)
            lib.openblas_get_corename.restype = ctypes.c_char_p
            corename = lib.openblas_get_corename().decode()
            break
    show = torch.__config__.show()
    m = re.search(r"BLAS_INFO=([^,\s]+)", show)
    return {"torch": torch.__version__, "blas_info": m.group(1) if m else None,
            "blas_libraries": sorted(libs), "openblas_corename": corename,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "torch_threads": torch.get_num_threads(),
            "cpu_capability": getattr(getattr(torch.backends, "cpu", None), "get_cpu_capability",
                                      lambda: None)(),
            "config_show": show}


def get_config(args):
    if getattr(args, "quick_config", False):
        cfg = gxl_torch.check_config(QUICK_CONFIG)
    elif args.config:
        cfg = gxl_torch.load_config(args.config)
    else:
        raise ValueError("need --config FILE or --quick-config")
    return cfg


def random_inputs(cfg, B, T, gen):
    ns = cfg["n_speakers"]
    return {"main_audio": torch.randn(B, T, cfg["audio_dim"], generator=gen),
            "main_text": torch.randn(B, T, cfg["text_dim"], generator=gen),
            "main_speaker": torch.randint(0, ns, (B,), generator=gen),
            "inter_audio": torch.randn(B, T, cfg["audio_dim"], generator=gen),
            "inter_text": torch.randn(B, T, cfg["text_dim"], generator=gen),
            "inter_speaker": torch.randint(0, ns, (B,), generator=gen)}


def step_flops(cfg, B, M):
    """Matmul-class FLOPs of one training step (2 per multiply-add), forward x3 for backward.

    Attention is counted over all K = M+Q keys (no saving from the causal mask); q is
    projected for the Q segment rows only; r_net has no batch axis. Same formula in
    docs/performance.md for the C++ side.
    """
    Q, d, HD, di = cfg["seg_len"], cfg["d_model"], cfg["n_head"] * cfg["d_head"], cfg["d_inner"]
    K = M + Q
    Fin = cfg["speaker_dim"] + cfg["audio_dim"] + cfg["text_dim"]
    layer = (2 * B * Q * d * HD          # q
             + 2 * B * K * d * 2 * HD    # k, v
             + 2 * K * d * HD            # r_net
             + 3 * 2 * B * Q * K * HD    # AC, BD, prob @ v
             + 2 * B * Q * HD * d        # o_net
             + 2 * 2 * B * Q * d * di)   # feed-forward
    fwd = (2 * 2 * B * Q * Fin * d + (cfg["n_self"] + cfg["n_cross"]) * layer
           + 2 * B * Q * d * cfg["pose_dim"])
    return 3 * fwd


def gemm_gflops_best(cfg, B, reps=3):
    """Best GFLOP/s of torch.mm on the step's own large GEMM shapes (peer-side roofline)."""
    rows = B * cfg["seg_len"]
    d, di, HD = cfg["d_model"], cfg["d_inner"], cfg["n_head"] * cfg["d_head"]
    best = 0.0
    for m, k, n in ((rows, d, di), (rows, di, d), (rows, d, 3 * HD)):
        a, b = torch.randn(m, k), torch.randn(k, n)
        out = torch.empty(m, n)
        for _ in range(reps):
            t0 = time.perf_counter()
            torch.mm(a, b, out=out)
            best = max(best, 2.0 * m * k * n / (time.perf_counter() - t0) / 1e9)
    return best


def cmd_info(args):
    print(json.dumps(blas_info()))
    return 0


def cmd_dump(args):
    """Same files as `gxl_perf dump`, from the peer's own initialisation (to test the C++ loader)."""
    cfg = get_config(args)
    torch.manual_seed(args.seed)
    model = gxl_torch.GestureXL(cfg).eval()
    gen = torch.Generator().manual_seed(args.seed)
    inp = random_inputs(cfg, args.batch, args.frames, gen)
    with torch.inference_mode():
        y = gxl_torch.run_segments(model, *[inp[k] for k in INPUT_NAMES], cfg["seg_len"])
    os.makedirs(args.out, exist_ok=True)
    safetensors_np.save(os.path.join(args.out, "weights.safetensors"),
                        {k: v.detach().numpy() for k, v in model.state_dict().items()},
                        {"config": json.dumps(cfg)})
    for k in INPUT_NAMES:
        save_npy(os.path.join(args.out, k + ".npy"), inp[k].numpy().astype(np.float32))
    save_npy(os.path.join(args.out, "output.npy"), y.numpy().astype(np.float32))
    return 0


def save_npy(path, a):
    tmp = path + ".tmp.npy"
    np.save(tmp, a)
    os.replace(tmp, path)


def read_dump(d, cfg_path=None):
    """Returns (cfg, weights, inputs as numpy, reference output)."""
    wpath = os.path.join(d, "weights.safetensors")
    weights, meta = safetensors_np.load(wpath)
    if cfg_path:
        cfg = gxl_torch.load_config(cfg_path)
    elif os.path.exists(os.path.join(d, "config.json")):
        cfg = gxl_torch.load_config(os.path.join(d, "config.json"))
    elif "config" in meta:
        try:
            cfg = gxl_torch.check_config(json.loads(meta["config"]), wpath + " __metadata__.config")
        except json.JSONDecodeError as e:
            raise ValueError(f"{wpath}: __metadata__.config is not JSON ({e})") from None
    else:
        raise ValueError(f"{d}: no config (pass --config, or add config.json / __metadata__.config)")
    inp = {}
    for k in INPUT_NAMES:
        p = os.path.join(d, k + ".npy")
        try:
            inp[k] = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise ValueError(f"{p}: cannot read .npy ({e})") from None
    ref = np.load(os.path.join(d, "output.npy"), allow_pickle=False)
    B, T = inp["main_audio"].shape[:2] if inp["main_audio"].ndim == 3 else (None, None)
    want = {"main_audio": (B, T, cfg["audio_dim"]), "main_text": (B, T, cfg["text_dim"]),
            "inter_audio": (B, T, cfg["audio_dim"]), "inter_text": (B, T, cfg["text_dim"]),
            "main_speaker": (B,), "inter_speaker": (B,)}
    for k, shp in want.items():
        if B is None or inp[k].shape != shp:
            raise ValueError(f"{d}/{k}.npy: shape {list(inp[k].shape)}, expected {list(shp)}")
    for k in ("main_speaker", "inter_speaker"):
        s = inp[k]
        if not (np.all(s == np.round(s)) and np.all(s >= 0) and np.all(s < cfg["n_speakers"])):
            raise ValueError(f"{d}/{k}.npy: speaker ids must be integers in [0, {cfg['n_speakers']})")
    if ref.shape != (B, T, cfg["pose_dim"]):
        raise ValueError(f"{d}/output.npy: shape {list(ref.shape)}, expected {[B, T, cfg['pose_dim']]}")
    return cfg, weights, inp, ref


def to_torch_inputs(inp):
    out = {}
    for k in INPUT_NAMES:
        t = torch.from_numpy(np.ascontiguousarray(inp[k]))
        out[k] = t.long() if k.endswith("speaker") else t.float()
    return out


def cmd_dump_check(args):
    cfg, weights, inp, ref = read_dump(args.dir, args.config)
    model = gxl_torch.GestureXL(cfg)
    gxl_torch.load_weights(model, weights, os.path.join(args.dir, "weights.safetensors"))
    model.eval()
    ti = to_torch_inputs(inp)
    with torch.inference_mode():
        y = gxl_torch.run_segments(model, *[ti[k] for k in INPUT_NAMES], cfg["seg_len"]).numpy()
    diff = float(np.max(np.abs(y.astype(np.float64) - ref))) if y.size else 0.0
    ok = bool(diff <= args.tol)  # NaN compares false, so a NaN anywhere fails
    print(json.dumps({"max_abs_diff": diff, "max_abs_output": float(np.max(np.abs(ref))) if ref.size else 0.0,
                      "batch": int(ref.shape[0]), "frames": int(ref.shape[1]), "tol": args.tol,
                      "pass": ok}))
    return 0 if ok else 1


def cmd_step(args):
    cfg = dict(get_config(args))
    B, M = args.batch, args.mem
    if B < 1 or M < 0 or args.iters < 1 or args.warmup < 0:
        raise ValueError("--batch >= 1, --mem >= 0, --iters >= 1, --warmup >= 0 expected")
    cfg["mem_len"] = M  # steady state: memory stays at M frames step after step
    torch.manual_seed(args.seed)
    model = gxl_torch.GestureXL(cfg).train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-5, betas=(0.9, 0.999), eps=1e-8,
                            weight_decay=0.01, foreach=True)
    gen = torch.Generator().manual_seed(args.seed + 1)
    Q = cfg["seg_len"]
    inp = random_inputs(cfg, B, Q, gen)
    args_in = [inp[k] for k in INPUT_NAMES]
    target = torch.randn(B, Q, cfg["pose_dim"], generator=gen)
    mems = ([torch.randn(B, M, cfg["d_model"], generator=gen) for _ in range(model.n_mems())]
            if M > 0 else None)
    times = []
    for it in range(args.warmup + args.iters):
        t0 = time.perf_counter()
        y, mems = model(*args_in, mems)
        loss = F.l1_loss(y, target)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        dt = time.perf_counter() - t0
        if it >= args.warmup:
            times.append(dt)
        print(f"step {it}: {dt:.3f} s loss {loss.item():.5f}", file=sys.stderr)
    rss = peak_rss_bytes()  # before the GEMM probe, so it is the training step's peak
    gf = gemm_gflops_best(cfg, B)
    print(json.dumps({"step_seconds_median": float(np.median(times)), "step_seconds_min": min(times),
                      "peak_rss_bytes": rss, "step_flops": step_flops(cfg, B, M),
                      "gemm_gflops_best": gf}))
    return 0


def generate_streaming(model, inp, T):
    """Segment by segment from empty memory (gxl_torch.GestureXL.forward with its memory) -> [1, T, P]."""
    Q = model.cfg["seg_len"]
    mems, outs = None, []
    for s in range(0, T, Q):
        e = min(T, s + Q)
        y, mems = model(inp["main_audio"][:, s:e], inp["main_text"][:, s:e], inp["main_speaker"],
                        inp["inter_audio"][:, s:e], inp["inter_text"][:, s:e], inp["inter_speaker"], mems)
        outs.append(y)
    return torch.cat(outs, dim=1)


def generate_layerwise(model, inp, T):
    """The same output, layer by layer over the whole sequence (eval only), like nn/model.cpp forward_sequence.

    Every memory slot caches its layer's input (docs/model-spec.md §4), so segment s of layer l attends over layer l's
    input rows [max(0, s - mem_len), end of s): project q/k/v of all T rows once per layer, attend per segment
    over its key window, then o_net, LN and FF over all T rows at once. -> [1, T, P]
    """
    cfg = model.cfg
    Q, L, d = cfg["seg_len"], cfg["mem_len"], cfg["d_model"]
    H, Dh = cfg["n_head"], cfg["d_head"]
    HD = H * Dh
    scale = 1.0 / (Dh ** 0.5)
    feats = torch.cat([model._embed(inp["main_audio"], inp["main_text"], inp["main_speaker"]),
                       model._embed(inp["inter_audio"], inp["inter_text"], inp["inter_speaker"])], dim=0)
    x = model.feature_embedding(feats)  # [2, T, d]
    xm, xi = x[0], x[1]
    starts = list(range(0, T, Q))
    Kmax = min(L, starts[-1]) + min(Q, T)
    pos = gxl_torch.position_table(Kmax, d, x.device, x.dtype)  # row r: distance Kmax-1-r
    u, v = model.r_w_bias, model.r_r_bias

    def attend(att, z, q, kv):  # z [T, d] residual, q [T, HD], kv [T, 2HD] -> [T, d]
        q = q.view(T, H, Dh)
        k, val = kv.view(T, 2, H, Dh).unbind(dim=1)
        rk = att.r_net(pos).view(Kmax, H, Dh)
        qu, qv = (q + u) * scale, (q + v) * scale
        o = torch.empty(T, H, Dh, dtype=x.dtype)
        for s in starts:
            e = min(T, s + Q)
            n, Ms = e - s, min(L, s)
            Kw = Ms + n
            ks, vs = k[s - Ms:e], val[s - Ms:e]
            ac = torch.einsum("qhd,khd->hqk", qu[s:e], ks)
            bd = gxl_torch.rel_shift(torch.einsum("qhd,khd->hqk", qv[s:e], rk[Kmax - Kw:]).unsqueeze(0))[0]
            score = ac.add_(bd).masked_fill_(gxl_torch.causal_mask(n, Ms, x.device), float("-inf"))
            o[s:e] = torch.einsum("hqk,khd->qhd", torch.softmax(score, dim=-1), vs)
        return att.layer_norm(z + att.o_net(o.reshape(T, HD)))

    h = xm
    for layer in model.encoder_layers:
        att = layer.dec_attn
        qkv = F.linear(h, att.qkv_net.weight)  # [T, 3HD]: q | k | v
        h = layer.pos_ff(attend(att, h, qkv[:, :HD], qkv[:, HD:]))
    c = xi
    for layer in model.decoder_layers:
        att = layer.dec_attn
        c = layer.pos_ff(attend(att, h, att.q_net(h), att.kv_net(c)))
    out = c if len(model.decoder_layers) else h
    return model.decoder(out).unsqueeze(0)


def cmd_generate(args):
    cfg = get_config(args)
    if not args.seconds > 0:
        raise ValueError("--seconds must be > 0")
    torch.manual_seed(args.seed)
    model = gxl_torch.GestureXL(cfg).eval()
    T = int(round(args.seconds * FPS))
    inp = random_inputs(cfg, 1, T, torch.Generator().manual_seed(args.seed + 1))
    run = generate_layerwise if args.schedule == "layerwise" else generate_streaming
    with torch.inference_mode():
        t0 = time.perf_counter()
        y = run(model, inp, T)
        dt = time.perf_counter() - t0
        rss = peak_rss_bytes()
        res = {"seconds": dt, "realtime_factor": args.seconds / dt, "peak_rss_bytes": rss,
               "schedule": args.schedule}
        if args.check:  # the other schedule on the same weights and inputs
            other = generate_streaming if run is generate_layerwise else generate_layerwise
            y2 = other(model, inp, T)
            res["max_abs_diff_other_schedule"] = float((y - y2).abs().max())
            res["max_abs_output"] = float(y2.abs().max())
    print(json.dumps(res))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def cfg_args(p):
        g = p.add_mutually_exclusive_group(required=True)
        g.add_argument("--config")
        g.add_argument("--quick-config", action="store_true")
        p.add_argument("--seed", type=int, default=1)

    sub.add_parser("info")
    p = sub.add_parser("dump")
    cfg_args(p)
    p.add_argument("--batch", type=int, required=True)
    p.add_argument("--frames", type=int, required=True)
    p.add_argument("--out", required=True)
    p = sub.add_parser("dump-check")
    p.add_argument("dir")
    p.add_argument("--config")
    p.add_argument("--tol", type=float, default=1e-4)
    p = sub.add_parser("step")
    cfg_args(p)
    p.add_argument("--batch", type=int, required=True)
    p.add_argument("--mem", type=int, required=True)
    p.add_argument("--iters", type=int, required=True)
    p.add_argument("--warmup", type=int, default=1)
    p = sub.add_parser("generate")
    cfg_args(p)
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--schedule", choices=("layerwise", "streaming"), default="layerwise",
                   help="layer by layer over the whole sequence (default) or segment by segment")
    p.add_argument("--check", action="store_true",
                   help="also run the other schedule and report the largest output difference")
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    if args.cmd != "info":
        b = blas_info()
        print(f"peer: torch {b['torch']} BLAS {b['blas_info']} {b['blas_libraries']} "
              f"core {b['openblas_corename']} threads {b['torch_threads']}", file=sys.stderr)
    cmds = {"info": cmd_info, "dump": cmd_dump, "dump-check": cmd_dump_check,
            "step": cmd_step, "generate": cmd_generate}
    try:
        return cmds[args.cmd](args)
    except ValueError as e:
        print(f"peer_perf: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Self-checks of the PyTorch peer: /usr/bin/python3 bench/peer/test_peer.py [-v]

The oracle is naive_ref.py (float64 numpy, per-query loops, straight from model-spec).
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import gxl_torch  # noqa: E402
import naive_ref  # noqa: E402
import peer_perf  # noqa: E402
import safetensors_np  # noqa: E402

SMALL = gxl_torch.load_config(os.path.join(HERE, "small.json"))
PEER = [sys.executable, os.path.join(HERE, "peer_perf.py")]


def write_bytes(path, b):
    with open(path, "wb") as f:
        f.write(b)


def np_weights(module, prefix=""):
    return {prefix + k: v.detach().double().numpy() for k, v in module.state_dict().items()}


def random_model(cfg, seed):
    torch.manual_seed(seed)
    model = gxl_torch.GestureXL(cfg).double()
    with torch.no_grad():  # LN affine and biases away from 1/0 so a swapped gamma/beta shows
        for n, p in model.named_parameters():
            if "layer_norm" in n:
                p.add_(0.3 * torch.randn_like(p))
    return model


class RelAttentionVsLoop(unittest.TestCase):
    def check(self, cross, M, seed):
        torch.manual_seed(seed)
        cfg = SMALL
        att = gxl_torch.RelAttention(cfg, cross).double().eval()
        with torch.no_grad():
            att.layer_norm.weight.add_(0.5 * torch.randn(cfg["d_model"], dtype=torch.float64))
            att.layer_norm.bias.add_(0.5 * torch.randn(cfg["d_model"], dtype=torch.float64))
        B, Q, d = 2, cfg["seg_len"], cfg["d_model"]
        u = torch.randn(cfg["n_head"], cfg["d_head"], dtype=torch.float64)
        v = torch.randn(cfg["n_head"], cfg["d_head"], dtype=torch.float64)
        z = torch.randn(B, Q, d, dtype=torch.float64)
        c = torch.randn(B, Q, d, dtype=torch.float64) if cross else z
        mem = torch.randn(B, M, d, dtype=torch.float64) if M else None
        pos = gxl_torch.position_table(M + Q, d, dtype=torch.float64)
        with torch.no_grad():
            got = att(z, c, mem, pos, u, v).numpy()
        W = np_weights(att, "a.")
        for b in range(B):
            m = mem[b].numpy() if M else np.zeros((0, d))
            want = naive_ref.attention(W, "a.", z[b].numpy(), c[b].numpy(), m, u.numpy(), v.numpy(),
                                       cfg["n_head"], cfg["d_head"], cross)
            np.testing.assert_allclose(got[b], want, atol=1e-10, rtol=0)

    def test_self_with_memory(self):
        self.check(False, 11, 1)

    def test_self_without_memory(self):
        self.check(False, 0, 2)

    def test_cross_with_memory(self):
        self.check(True, 16, 3)

    def test_rel_shift_closed_form(self):
        B, H, Q, M = 2, 3, 5, 4
        K = Q + M
        x = torch.randn(B, H, Q, K)
        s = gxl_torch.rel_shift(x)
        for i in range(Q):
            for j in range(M + i + 1):
                self.assertTrue(torch.equal(s[:, :, i, j], x[:, :, i, j + Q - 1 - i]))

    def test_position_table(self):
        d, K = 6, 4
        P = gxl_torch.position_table(K, d, dtype=torch.float64).numpy()
        self.assertAlmostEqual(P[K - 1, 0], 0.0)  # last row = distance 0: sin 0, cos 1
        self.assertAlmostEqual(P[K - 1, d // 2], 1.0)
        self.assertAlmostEqual(P[0, 1], np.sin(3 * 10000 ** (-2 / 6)))  # distance 3, k = 1


class ModelVsNaive(unittest.TestCase):
    def test_segments_with_memory(self):
        cfg = SMALL  # seg 8, mem 16: 45 frames = 5 full segments + 5, memory truncates
        model = random_model(cfg, 7).eval()
        g = torch.Generator().manual_seed(8)
        inp = {k: v.double() if v.is_floating_point() else v
               for k, v in peer_perf.random_inputs(cfg, 2, 45, g).items()}
        args = [inp[k] for k in peer_perf.INPUT_NAMES]
        with torch.no_grad():
            got = gxl_torch.run_segments(model, *args, cfg["seg_len"]).numpy()
        want = naive_ref.forward_sequence(np_weights(model), cfg, *[a.numpy() for a in args])
        np.testing.assert_allclose(got, want, atol=1e-10, rtol=0)

    def test_memory_matters(self):
        # Guards the test above: with memory dropped the output must change after segment 0.
        cfg = dict(SMALL)
        model = random_model(cfg, 7).eval()
        inp = peer_perf.random_inputs(cfg, 1, 16, torch.Generator().manual_seed(8))
        args = [inp[k].double() if inp[k].is_floating_point() else inp[k] for k in peer_perf.INPUT_NAMES]
        with torch.no_grad():
            a = gxl_torch.run_segments(model, *args, cfg["seg_len"])
            model.cfg["mem_len"] = 0
            b = gxl_torch.run_segments(model, *args, cfg["seg_len"])
        self.assertTrue(torch.equal(a[:, :8], b[:, :8]))
        self.assertGreater((a[:, 8:] - b[:, 8:]).abs().max().item(), 1e-3)


class Training(unittest.TestCase):
    def test_memory_detached_and_truncated(self):
        cfg = SMALL
        model = gxl_torch.GestureXL(cfg).train()
        inp = peer_perf.random_inputs(cfg, 3, cfg["seg_len"], torch.Generator().manual_seed(1))
        args = [inp[k] for k in peer_perf.INPUT_NAMES]
        mems = None
        for n_seg in range(1, 4):
            y, mems = model(*args, mems)
            self.assertEqual(len(mems), cfg["n_self"] + cfg["n_cross"])
            for m in mems:
                self.assertFalse(m.requires_grad)
                self.assertEqual(tuple(m.shape), (3, min(cfg["mem_len"], n_seg * cfg["seg_len"]),
                                                  cfg["d_model"]))
        y.abs().mean().backward()
        for n, p in model.named_parameters():
            self.assertIsNotNone(p.grad, n)
            self.assertGreater(p.grad.abs().sum().item(), 0.0, n)

    def test_dropout_train_only(self):
        model = gxl_torch.GestureXL(SMALL)
        inp = peer_perf.random_inputs(SMALL, 2, 8, torch.Generator().manual_seed(1))
        args = [inp[k] for k in peer_perf.INPUT_NAMES]
        with torch.no_grad():
            model.train()
            self.assertFalse(torch.equal(model(*args)[0], model(*args)[0]))
            model.eval()
            self.assertTrue(torch.equal(model(*args)[0], model(*args)[0]))

    def test_step_flops_matches_profiler(self):
        # The forward's counted matmul FLOPs (profiler) must equal step_flops / 3.
        cfg = dict(SMALL, mem_len=16)
        model = gxl_torch.GestureXL(cfg).train()
        B, M = 3, 16
        inp = peer_perf.random_inputs(cfg, B, cfg["seg_len"], torch.Generator().manual_seed(1))
        mems = [torch.randn(B, M, cfg["d_model"]) for _ in range(model.n_mems())]
        with torch.profiler.profile(with_flops=True) as prof:
            model(*[inp[k] for k in peer_perf.INPUT_NAMES], mems)
        counted = sum(e.flops for e in prof.key_averages() if e.key in ("aten::mm", "aten::addmm", "aten::bmm"))
        self.assertEqual(counted * 3, peer_perf.step_flops(cfg, B, M))


def spec_names(cfg):
    """docs/model-spec.md §5 table, typed out independently of gxl_torch."""
    d, HD, di, F = cfg["d_model"], cfg["n_head"] * cfg["d_head"], cfg["d_inner"], \
        cfg["speaker_dim"] + cfg["audio_dim"] + cfg["text_dim"]
    n = {"r_w_bias": [cfg["n_head"], cfg["d_head"]], "r_r_bias": [cfg["n_head"], cfg["d_head"]],
         "speaker_embedding.weight": [cfg["n_speakers"], cfg["speaker_dim"]],
         "feature_embedding.weight": [d, F], "feature_embedding.bias": [d],
         "decoder.weight": [cfg["pose_dim"], d], "decoder.bias": [cfg["pose_dim"]]}
    common = {"dec_attn.r_net.weight": [HD, d], "dec_attn.o_net.weight": [d, HD],
              "dec_attn.layer_norm.weight": [d], "dec_attn.layer_norm.bias": [d],
              "pos_ff.CoreNet.0.weight": [di, d], "pos_ff.CoreNet.0.bias": [di],
              "pos_ff.CoreNet.3.weight": [d, di], "pos_ff.CoreNet.3.bias": [d],
              "pos_ff.layer_norm.weight": [d], "pos_ff.layer_norm.bias": [d]}
    for l in range(cfg["n_self"]):
        n[f"encoder_layers.{l}.dec_attn.qkv_net.weight"] = [3 * HD, d]
        n.update({f"encoder_layers.{l}.{k}": s for k, s in common.items()})
    for j in range(cfg["n_cross"]):
        n[f"decoder_layers.{j}.dec_attn.q_net.weight"] = [HD, d]
        n[f"decoder_layers.{j}.dec_attn.kv_net.weight"] = [2 * HD, d]
        n.update({f"decoder_layers.{j}.{k}": s for k, s in common.items()})
    return n


class Checkpoint(unittest.TestCase):
    def test_state_dict_is_spec_table(self):
        got = {k: list(v.shape) for k, v in gxl_torch.GestureXL(SMALL).state_dict().items()}
        self.assertEqual(got, spec_names(SMALL))

    def test_safetensors_roundtrip_and_layout(self):
        t = {"b": np.arange(6, dtype=np.float32).reshape(2, 3), "a": np.array([1, -2], dtype=np.int64)}
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "x.safetensors")
            safetensors_np.save(p, t, {"k": "v"})
            with open(p, "rb") as f:
                raw = f.read()
            (n,) = struct.unpack("<Q", raw[:8])
            h = json.loads(raw[8:8 + n])
            self.assertEqual(h["__metadata__"], {"k": "v"})
            self.assertEqual(h["a"], {"dtype": "I64", "shape": [2], "data_offsets": [0, 16]})
            self.assertEqual(h["b"], {"dtype": "F32", "shape": [2, 3], "data_offsets": [16, 40]})
            self.assertEqual(raw[8 + n + 16:], np.arange(6, dtype="<f4").tobytes())
            back, meta = safetensors_np.load(p)
            self.assertEqual(meta, {"k": "v"})
            for k in t:
                np.testing.assert_array_equal(back[k], t[k])
                self.assertEqual(back[k].dtype, t[k].dtype)

    def test_safetensors_rejects_bad_files(self):
        good_header = {"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}

        def blob(header, data=b"\0" * 8):
            h = json.dumps(header).encode()
            return struct.pack("<Q", len(h)) + h + data

        bad = {"short": b"\1\2", "huge_len": struct.pack("<Q", 1 << 40) + b"{}",
               "not_json": struct.pack("<Q", 3) + b"{x}",
               "bad_dtype": blob({"w": dict(good_header["w"], dtype="F7")}),
               "off_out": blob({"w": dict(good_header["w"], data_offsets=[0, 16])}),
               "size_mismatch": blob({"w": dict(good_header["w"], shape=[3])}, b"\0" * 12),
               "bad_meta": blob(dict(good_header, __metadata__={"a": 1}))}
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "ok.safetensors")
            write_bytes(p, blob(good_header))
            self.assertEqual(safetensors_np.load(p)[0]["w"].shape, (2,))
            for name, b in bad.items():
                p = os.path.join(d, name + ".safetensors")
                write_bytes(p, b)
                with self.assertRaises(ValueError, msg=name) as cm:
                    safetensors_np.load(p)
                self.assertIn(p, str(cm.exception))


class Cli(unittest.TestCase):
    def run_peer(self, *a):
        r = subprocess.run(PEER + list(a), capture_output=True, text=True)
        return r.returncode, r.stdout, r.stderr

    def test_dump_check_against_naive(self):
        with tempfile.TemporaryDirectory() as d:
            rc, _, err = self.run_peer("dump", "--config", os.path.join(HERE, "small.json"),
                                       "--seed", "5", "--batch", "2", "--frames", "29", "--out", d)
            self.assertEqual(rc, 0, err)
            W, _ = safetensors_np.load(os.path.join(d, "weights.safetensors"))
            inp = [np.load(os.path.join(d, k + ".npy")) for k in peer_perf.INPUT_NAMES]
            ref = naive_ref.forward_sequence(W, SMALL, *inp).astype(np.float32)
            peer_perf.save_npy(os.path.join(d, "output.npy"), ref)
            rc, out, err = self.run_peer("dump-check", d)
            self.assertEqual(rc, 0, out + err)
            res = json.loads(out)
            self.assertTrue(res["pass"])
            self.assertLess(res["max_abs_diff"], 1e-5)
            self.assertEqual((res["batch"], res["frames"]), (2, 29))

            ref[1, 20, 3] += 1e-3
            peer_perf.save_npy(os.path.join(d, "output.npy"), ref)
            rc, out, _ = self.run_peer("dump-check", d)
            self.assertEqual(rc, 1)
            self.assertGreater(json.loads(out)["max_abs_diff"], 9e-4)

            ref[1, 20, 3] = np.nan
            peer_perf.save_npy(os.path.join(d, "output.npy"), ref)
            self.assertEqual(self.run_peer("dump-check", d)[0], 1)

            peer_perf.save_npy(os.path.join(d, "output.npy"), ref[:, :-1])
            rc, _, err = self.run_peer("dump-check", d)
            self.assertEqual(rc, 2)
            self.assertIn("output.npy", err)

    def test_step_and_generate_json(self):
        rc, out, err = self.run_peer("step", "--quick-config", "--batch", "1", "--mem", "90", "--iters", "2")
        self.assertEqual(rc, 0, err)
        r = json.loads(out)
        self.assertEqual(set(r), {"step_seconds_median", "step_seconds_min", "peak_rss_bytes",
                                  "step_flops", "gemm_gflops_best"})
        self.assertTrue(0 < r["step_seconds_min"] <= r["step_seconds_median"])
        self.assertGreater(r["peak_rss_bytes"], 50 << 20)
        self.assertEqual(r["step_flops"], peer_perf.step_flops(peer_perf.QUICK_CONFIG, 1, 90))
        rc, out, err = self.run_peer("generate", "--quick-config", "--seconds", "7")
        self.assertEqual(rc, 0, err)
        r = json.loads(out)
        self.assertEqual(set(r), {"seconds", "realtime_factor", "peak_rss_bytes"})
        self.assertAlmostEqual(r["realtime_factor"] * r["seconds"], 7.0, places=6)

    def test_bad_config_is_reported(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "c.json")
            write_bytes(p, json.dumps(dict(SMALL, n_head="four")).encode())
            rc, _, err = self.run_peer("generate", "--config", p, "--seconds", "1")
            self.assertEqual(rc, 2)
            self.assertIn("n_head", err)


if __name__ == "__main__":
    torch.set_num_threads(2)
    unittest.main()

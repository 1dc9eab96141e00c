#!/usr/bin/python3
"""Makes the PyTorch checkpoint fixtures in testdata/torch/ (needs python3-torch; Debian 12 has 1.13).

  /usr/bin/python3 scripts/make_torch_fixture.py [OUT_DIR]   (default testdata/torch)

Files:
  tiny.pt              torch.save of a nested dict: int, float and bool scalars, a string (skipped by the
                       reader), a state_dict (OrderedDict with _metadata) of Linear + BatchNorm1d (with the
                       int64 num_batches_tracked), a transposed (non-contiguous) view, a slice with a storage
                       offset, two views of one storage, F64 / F16 / BF16 / I32 tensors and a list of tensors.
  tiny.json            every tensor of tiny.pt by its dotted name: shape and values (row-major), and the
                       scalars, as torch sees them.
  embedding_net.pt     the GENEA 2023 FGD autoencoder (the challenge's embedding_net.py: EmbeddingNet(168, 30),
                       encoder and decoder), seeded weights and non-trivial BatchNorm running statistics,
                       saved as the challenge saves it: {pose_dim, n_frames, gen_dict}. Same architecture as
                       the official extractor, made here (the official file has no licence).
  embedding_net.json   the encoder's eval-mode output for 4 windows [4, 30, 168] given by
                       x[n, t, c] = sin(0.37 (n + 1) + 0.11 t + 0.023 c) * (1 + 0.5 cos(0.05 c)), in float32.
  not_zip.pt           a text file.
  bad_opcode.pt        a zip with archive/data.pkl holding a protocol-4 pickle with a set (EMPTY_SET, 0x8f).
  bad_storage.pt       tiny tensor whose storage entry is cut to 2 of its 6 floats.
"""
import collections
import io
import json
import math
import os
import pickle
import sys
import zipfile

import torch
import torch.nn as nn


# The challenge's evaluation_metric/embedding_net.py, transcribed (architecture only).
def conv_norm_relu(cin, cout, downsample=False):
    k, s = (4, 2) if downsample else (3, 1)
    return nn.Sequential(nn.Conv1d(cin, cout, kernel_size=k, stride=s), nn.BatchNorm1d(cout), nn.LeakyReLU(0.2, True))


class PoseEncoderConv(nn.Module):
    def __init__(self, dim, length):
        super().__init__()
        assert length == 30
        self.net = nn.Sequential(conv_norm_relu(dim, 128), conv_norm_relu(128, 64), conv_norm_relu(64, 64, True),
                                 nn.Conv1d(64, 32, 3))
        self.out_net = nn.Sequential(nn.Linear(320, 256), nn.BatchNorm1d(256), nn.LeakyReLU(True),
                                     nn.Linear(256, 128), nn.BatchNorm1d(128), nn.LeakyReLU(True),
                                     nn.Linear(128, 32))

    def forward(self, poses):
        return self.out_net(self.net(poses.transpose(1, 2)).flatten(1))


class PoseDecoderConv(nn.Module):
    def __init__(self, dim, length):
        super().__init__()
        self.pre_net = nn.Sequential(nn.Linear(32, 64), nn.BatchNorm1d(64), nn.LeakyReLU(True), nn.Linear(64, 120))
        self.net = nn.Sequential(nn.ConvTranspose1d(4, 32, 3), nn.BatchNorm1d(32), nn.LeakyReLU(0.2, True),
                                 nn.ConvTranspose1d(32, 32, 3), nn.BatchNorm1d(32), nn.LeakyReLU(0.2, True),
                                 nn.Conv1d(32, 32, 3), nn.Conv1d(32, dim, 3))

    def forward(self, feat):
        out = self.pre_net(feat).view(feat.shape[0], 4, -1)
        return self.net(out).transpose(1, 2)


class EmbeddingNet(nn.Module):
    def __init__(self, pose_dim, n_frames):
        super().__init__()
        self.pose_encoder = PoseEncoderConv(pose_dim, n_frames)
        self.decoder = PoseDecoderConv(pose_dim, n_frames)


def flat(name, v, out, scalars):
    if isinstance(v, dict):
        for k, x in v.items():
            flat(f"{name}.{k}" if name else str(k), x, out, scalars)
    elif isinstance(v, (list, tuple)):
        for i, x in enumerate(v):
            flat(f"{name}.{i}", x, out, scalars)
    elif isinstance(v, torch.Tensor):
        out[name] = {"shape": list(v.shape), "values": v.double().flatten().tolist()}
    elif isinstance(v, (bool, int, float)):
        scalars[name] = float(v)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "testdata/torch"
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)

    # tiny.pt
    sd = nn.Sequential(nn.Linear(3, 2), nn.BatchNorm1d(2)).state_dict()
    base = torch.arange(12, dtype=torch.float32).reshape(3, 4) / 8
    shared = torch.arange(10, dtype=torch.float32) - 4.5
    tiny = {
        "n": 3, "lr": 0.5, "neg": -70000, "flag": True, "name": "tiny",
        "sd": sd,
        "view_t": base.t(),                  # non-contiguous: strides (1, 4)
        "slice": base[1:, 1:3],              # storage offset 5
        "shared_a": shared[2:6], "shared_b": shared.view(2, 5),
        "f64": torch.tensor([[1.5, -2.25], [1e-300, 3.0]], dtype=torch.float64),
        "f16": torch.tensor([0.5, -1.0, 65504.0, 6e-8], dtype=torch.float16),
        "bf16": torch.tensor([1.0, -3.5, 256.0], dtype=torch.bfloat16),
        "i32": torch.tensor([-7, 0, 2147483647], dtype=torch.int32),
        "scalar": torch.tensor(2.5),
        "list": [torch.ones(2), torch.zeros(1, 3)],
    }
    torch.save(tiny, os.path.join(out, "tiny.pt"))
    tensors, scalars = {}, {}
    flat("", tiny, tensors, scalars)
    with open(os.path.join(out, "tiny.json"), "w") as f:
        json.dump({"tensors": tensors, "scalars": scalars}, f, indent=0)

    # embedding_net.pt
    net = EmbeddingNet(168, 30)
    g = torch.Generator().manual_seed(1)
    for m in net.modules():
        if isinstance(m, nn.BatchNorm1d):
            c = m.num_features
            m.running_mean.copy_(torch.randn(c, generator=g) * 0.3)
            m.running_var.copy_(torch.rand(c, generator=g) * 1.5 + 0.25)
            m.weight.data.copy_(1 + 0.2 * torch.randn(c, generator=g))
            m.bias.data.copy_(0.1 * torch.randn(c, generator=g))
            m.num_batches_tracked.fill_(123)
    torch.save({"pose_dim": 168, "n_frames": 30, "gen_dict": net.state_dict()}, os.path.join(out, "embedding_net.pt"))
    net.train(False)
    x = torch.tensor([[[math.sin(0.37 * (n + 1) + 0.11 * t + 0.023 * c) * (1 + 0.5 * math.cos(0.05 * c))
                        for c in range(168)] for t in range(30)] for n in range(4)], dtype=torch.float32)
    with torch.no_grad():
        z = net.pose_encoder(x)
    with open(os.path.join(out, "embedding_net.json"), "w") as f:
        json.dump({"features": z.double().tolist()}, f)

    # error cases
    with open(os.path.join(out, "not_zip.pt"), "w") as f:
        f.write("this is not a checkpoint\n")
    with zipfile.ZipFile(os.path.join(out, "bad_opcode.pt"), "w") as z:
        z.writestr("archive/data.pkl", pickle.dumps({"weights": {1, 2}}, protocol=4))
    buf = io.BytesIO()
    torch.save({"w": torch.arange(6, dtype=torch.float32)}, buf)
    src = zipfile.ZipFile(io.BytesIO(buf.getvalue()))
    with zipfile.ZipFile(os.path.join(out, "bad_storage.pt"), "w") as z:
        for info in src.infolist():
            data = src.read(info)
            if "/data/" in info.filename:
                data = data[:8]
            z.writestr(info, data)


if __name__ == "__main__":
    main()

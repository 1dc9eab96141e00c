#!/usr/bin/python3
"""FGD of `gesturexl evaluate` against the GENEA Challenge 2023's own scripts, on the same BVH.

  /usr/bin/python3 bench/compare_fgd_official.py --official EVALUATION_METRIC_DIR --gesturexl build/apps/gesturexl \
      --checkpoint /path/to/model_checkpoint_30.bin [--raw] [--work DIR]

EVALUATION_METRIC_DIR is the challenge repository's evaluation_metric/ folder (embedding_net.py,
embedding_space_evaluator.py, extract_joint_positions.py, train_AE.py, pymo/). Needs Debian's python3-torch,
python3-scipy, python3-pandas and python3-sklearn (for PyMO). Optional: the project never needs it.

Natural set: the bundled GENEA-skeleton BVH (testdata/bvh/genea2023_skeleton). Generated set: a perturbed copy
(seeded Gaussian noise of 3 degrees on every rotation channel, 1 cm on the root position). Steps:
 1. positions: the official extract_joint_positions.convert_bvh (PyMO) against `gesturexl bvh positions --pymo`
    for every file, the 56 joints; max abs difference in cm.
 2. FGD: the official make_tensor + EmbeddingSpaceEvaluator.get_fgd (feature space; with --raw also the raw
    5040-d windows, which takes scipy's sqrtm of a 5040 x 5040 matrix: minutes) against
    `gesturexl evaluate --json`; relative differences. Exit status 1 if FGD differs by more than 1e-3 relative
    or a position by more than 1e-3 cm.
"""
import argparse
import glob
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "testdata", "bvh", "genea2023_skeleton")


def perturb(src, dst, rng):
    text = open(src).read()
    head, motion = text.split("MOTION", 1)
    lines = motion.strip("\n").split("\n")
    chans = []  # per value: 'pos' or 'rot', root first
    for m in re.finditer(r"CHANNELS\s+(\d+)\s+([^\n]*)", head):
        chans += ["pos" if "position" in c else "rot" for c in m.group(2).split()]
    out = ["MOTION", lines[0], lines[1]]
    for k, line in enumerate(lines[2:]):
        v = np.array([float(x) for x in line.split()])
        noise = np.where(np.array(chans) == "rot", 3.0, 0.0) * rng.standard_normal(len(v))
        noise[:3] = rng.standard_normal(3)  # root position, cm
        out.append(" ".join("%.6f" % x for x in v + noise))
    with open(dst, "w") as f:
        f.write(head + "\n".join(out) + "\n")


def node_names(path):
    """BVH nodes in file order as gesturexl lists them (End Sites included)."""
    names = []
    for line in open(path):
        s = line.strip()
        if s.startswith("ROOT") or s.startswith("JOINT"):
            names.append(s.split(None, 1)[1].strip())
        elif s.startswith("End"):
            names.append(None)
        elif s.startswith("MOTION"):
            break
    return names


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--official", required=True)
    ap.add_argument("--gesturexl", required=True)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--raw", action="store_true")
    ap.add_argument("--work", default=None)
    a = ap.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="fgd_compare_")
    nat, gen = os.path.join(work, "natural"), os.path.join(work, "generated")
    for d in (nat, gen, nat + "_npy", gen + "_npy"):
        os.makedirs(d, exist_ok=True)
    rng = np.random.default_rng(7)
    for f in sorted(glob.glob(os.path.join(SRC, "*.bvh"))):
        b = os.path.basename(f)
        if not os.path.exists(os.path.join(nat, b)):
            os.symlink(os.path.abspath(f), os.path.join(nat, b))
        perturb(f, os.path.join(gen, b), rng)

    sys.path.insert(0, os.path.abspath(a.official))
    os.chdir(a.official)  # the official modules import each other by name
    import types
    import torch
    # PyMO imports transforms3d for a quaternion parameterizer that 'position' never calls; Debian 12's
    # python3-transforms3d can replace this stub.
    try:
        import transforms3d  # noqa: F401
    except ImportError:
        sys.modules["transforms3d"] = types.ModuleType("transforms3d")
    from extract_joint_positions import convert_bvh
    from embedding_space_evaluator import EmbeddingSpaceEvaluator
    from train_AE import make_tensor

    joints = None
    with open(os.path.join(a.official, "extract_joint_positions.py")) as f:
        joints = eval(re.search(r"target_joints = (\[.*?\])", f.read()).group(1))
    worst_pos = 0.0
    for d in (nat, gen):
        for f in sorted(glob.glob(os.path.join(d, "*.bvh"))):
            official = convert_bvh(f)  # [T, 168]
            np.save(os.path.join(d + "_npy", os.path.basename(f)[:-4] + ".npy"), official)
            ours_npy = os.path.join(work, "ours_pos.npy")
            subprocess.run([a.gesturexl, "bvh", "positions", f, "--out", ours_npy, "--pymo"], check=True,
                           stdout=subprocess.DEVNULL)
            ours = np.load(ours_npy)
            names = node_names(f)
            idx = [names.index(j) for j in joints]
            ours = ours[:, idx, :].reshape(ours.shape[0], -1)
            diff = np.abs(ours.astype(np.float64) - official).max()
            worst_pos = max(worst_pos, diff)
            print(f"positions {os.path.relpath(f, work)}: {official.shape[0]} frames, max |ours - PyMO| = {diff:.3g} cm"
                  f" (hip y {official[:, 4].mean():.2f} cm)")

    ev = EmbeddingSpaceEvaluator(a.checkpoint, 30, torch.device("cpu"))
    gt = make_tensor(nat + "_npy", 30)
    test = make_tensor(gen + "_npy", 30)
    ev.reset()
    ev.push_real_samples(gt)
    ev.push_generated_samples(test)
    off = {"fgd": float(ev.get_fgd(use_feat_space=True))}
    if a.raw:
        off["fgd_raw"] = float(ev.get_fgd(use_feat_space=False))
    out_json = os.path.join(work, "ours.json")
    cmd = [a.gesturexl, "evaluate", "--natural", nat, "--generated", gen, "--fgd-checkpoint", a.checkpoint,
           "--json", out_json]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    ours = json.load(open(out_json))
    print(f"windows: official {gt.shape[0]} + {test.shape[0]}, ours {ours['windows_natural']} + "
          f"{ours['windows_generated']}")
    ok = worst_pos <= 1e-3
    for k, v in off.items():
        rel = abs(ours[k] - v) / abs(v)
        ok = ok and rel <= 1e-3
        print(f"{k}: official {v:.6f}, gesturexl {ours[k]:.6f}, relative difference {rel:.2e}")
    print("OK" if ok else "MISMATCH")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Builds testdata/genea_tiny: a small GENEA-2023-layout dataset cut from the bundled test data.

Speech and motion are paired ARTIFICIALLY (the BVH files have no audio); only the layout, lengths
and formats are realistic. Python standard library only. Run from anywhere:
    /usr/bin/python3 scripts/make_tiny_dataset.py
"""
import os, re, shutil, wave

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TD = os.path.join(ROOT, "testdata")
OUT = os.path.join(TD, "genea_tiny")
FRAMES = 240  # 8 s at 30 fps per session

def textgrid_words(path, tier="words"):
    """(start, end, text) of an interval tier; Praat short or long text format."""
    text = open(path, encoding="utf-8").read()
    toks = []
    for m in re.finditer(r'"((?:[^"]|"")*)"|\[[^\]]*\]|(<exists>|<absent>)|(?<![\w\]])([-+]?[0-9.]+(?:[eE][-+]?\d+)?)', text):
        if m.group(1) is not None: toks.append(("s", m.group(1).replace('""', '"')))
        elif m.group(2): toks.append(("f", m.group(2)))
        elif m.group(3): toks.append(("n", float(m.group(3))))
    i = 4  # "ooTextFile", "TextGrid", xmin, xmax
    assert toks[i][1] == "<exists>"; i += 1
    ntiers = int(toks[i][1]); i += 1
    for _ in range(ntiers):
        cls, name = toks[i][1], toks[i + 1][1]; n = int(toks[i + 4][1]); i += 5
        out = []
        for _ in range(n):
            if cls == "IntervalTier":
                out.append((toks[i][1], toks[i + 1][1], toks[i + 2][1])); i += 3
            else:
                i += 2
        if cls == "IntervalTier" and name.lower() == tier:
            return out
    raise SystemExit(f"{path}: no tier {tier}")

def tsv_words(path):
    out = []
    for line in open(path):
        f = line.split()
        if len(f) >= 3: out.append((float(f[0]), float(f[1]), " ".join(f[2:])))
    return out

def write_tsv(path, words, t0, dur):
    with open(path, "w") as o:
        for s, e, w in words:
            if not w.strip() or e <= t0 or s >= t0 + dur: continue
            s, e = max(s, t0) - t0, min(e, t0 + dur) - t0
            o.write(f"{s:.3f}\t{e:.3f}\t{w}\n")

def cut_wav(src, dst, t0, dur, channel=None):
    with wave.open(src) as w:
        rate, ch, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
        w.setpos(int(round(t0 * rate)))
        data = w.readframes(int(round(dur * rate)))
    if channel is not None and ch > 1:
        fr = width * ch
        data = b"".join(data[i + channel * width:i + (channel + 1) * width] for i in range(0, len(data), fr))
        ch = 1
    with wave.open(dst, "wb") as o:
        o.setnchannels(ch); o.setsampwidth(width); o.setframerate(rate); o.writeframes(data)

def cut_bvh(src, dst, f0, n):
    lines = open(src).read().splitlines()
    m = next(i for i, l in enumerate(lines) if l.strip() == "MOTION")
    head = lines[:m + 1]
    ft = next(l for l in lines[m + 1:m + 4] if l.startswith("Frame Time"))
    body = lines[m + 3:]
    assert f0 + n <= len(body), (src, f0, n, len(body))
    with open(dst, "w") as o:
        o.write("\n".join(head + [f"Frames: {n}", ft] + body[f0:f0 + n]) + "\n")

SP = os.path.join(TD, "speech")
BVH = os.path.join(TD, "bvh", "genea2023_skeleton")
A = (os.path.join(SP, "mfa", "acoustic_corpus.wav"), textgrid_words(os.path.join(SP, "mfa", "acoustic_corpus.TextGrid")))
C = (os.path.join(SP, "mfa", "cold_corpus.wav"), textgrid_words(os.path.join(SP, "mfa", "cold_corpus.TextGrid")))
B2 = (os.path.join(SP, "beat2", "2_scott_0_2_2.wav"), textgrid_words(os.path.join(SP, "beat2", "2_scott_0_2_2.TextGrid")))
B3 = (os.path.join(SP, "beat2", "2_scott_0_3_3.wav"), textgrid_words(os.path.join(SP, "beat2", "2_scott_0_3_3.TextGrid")))
T = (os.path.join(SP, "diffusestylegesture", "tts.wav"), tsv_words(os.path.join(SP, "diffusestylegesture", "tts_align_process.tsv")))
S1, S2 = os.path.join(BVH, "sample1.bvh"), os.path.join(BVH, "sample2.bvh")

# speaker ids: 01 = MFA "michael" (both MFA corpora), 02 = BEAT2 "scott", 03 = the TTS voice
SESSIONS = [
    # split, prefix, (main speech, t0, id, flag, bvh, frame0), (inter speech, t0, id, flag, bvh or None, frame0)
    ("trn", "trn_2023_v0_001", (A, 1.0, 1, "fingers_incl", S1, 0), (B2, 0.0, 2, "fingers_excl", S2, 0)),
    ("trn", "trn_2023_v0_002", (B2, 8.0, 2, "finger_incl", S2, 240), (C, 1.0, 1, "finger_incl", None, 0)),
    ("trn", "trn_2023_v0_003", (B3, 0.5, 2, "fingers_excl", S1, 240), (A, 9.0, 1, "fingers_excl", None, 0)),
    ("val", "val_2023_v0_001", (C, 9.0, 1, "fingers_incl", S2, 480), (B3, 20.0, 2, "fingers_incl", None, 0)),
    ("tst", "tst_2023_v0_001", (B3, 40.0, 2, "fingers_incl", None, 0), (T, 0.0, 3, "fingers_excl", None, 0)),
]

if os.path.isdir(OUT):
    for split in ("trn", "val", "tst"): shutil.rmtree(os.path.join(OUT, split), ignore_errors=True)
dur = FRAMES / 30.0
for split, prefix, main, inter in SESSIONS:
    rows = []
    for role, (speech, t0, sid, flag, bvh, f0) in (("main-agent", main), ("interloctr", inter)):
        for kind in ("bvh", "wav", "tsv"): os.makedirs(os.path.join(OUT, split, role, kind), exist_ok=True)
        base = os.path.join(OUT, split, role, "%s", f"{prefix}_{role}.%s")
        wav, words = speech
        d = min(dur, 9.0) if wav == T[0] else dur  # the TTS clip is only 9.3 s long; shorter audio reads as silence
        cut_wav(wav, base % ("wav", "wav"), t0, d)
        write_tsv(base % ("tsv", "tsv"), words, t0, d)
        if bvh: cut_bvh(bvh, base % ("bvh", "bvh"), f0, FRAMES)
        rows.append((sid, flag))
    meta = os.path.join(OUT, split, "metadata.csv")
    new = not os.path.exists(meta)
    with open(meta, "a") as o:
        if new: o.write("prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers\n")
        o.write(f"{prefix},{rows[0][0]:02d},{rows[0][1]},{rows[1][0]:02d},{rows[1][1]}\n")
print("wrote", OUT)

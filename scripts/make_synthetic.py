#!/usr/bin/python3
"""Synthetic dyadic GENEA-2023-layout dataset with known speech/text/interlocutor/speaker dependencies.

Contract (rules and joint mapping: docs/synthetic.md):
- Writes OUT/{trn,val,tst}/{main-agent,interloctr}/{bvh,wav,tsv}/ (tst: no main-agent bvh),
  OUT/{split}/metadata.csv, OUT/{split}/truth/<prefix>.json (per-frame dependency channels) and
  OUT/rules.json (constants of the generative rules and the speaker table).
- Deterministic: same --seed and arguments give byte-identical files (espeak-ng is deterministic).
- WAV: 16 kHz mono PCM16, exactly n_frames * 16000/30 samples (n_frames is a multiple of 3), so the
  duration is n_frames/30 s and the BVH (30 fps, Frame Time 0.0333333) has n_frames frames.
- TSV: start<TAB>end<TAB>word, seconds with 3 decimals; every word is placed on a 1 ms grid, so the
  written times are the exact sample positions of the word's audio (start inclusive, end exclusive).
- Every file is written as FILE.tmp and renamed; refuses a non-empty OUT unless --force, and never
  writes over the skeleton input.
Needs only Debian packages: /usr/bin/python3, python3-numpy, espeak-ng.
"""
import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys

import numpy as np

FPS = 30
SR = 16000
FRAME_TIME_TEXT = "0.0333333"
ESPEAK_SR = 22050
GRID = 16  # samples = 1 ms; word boundaries on this grid make %.3f times exact

# ---- generative rule constants (mirrored into rules.json and docs/synthetic.md) ----
E_REF = 0.1              # word RMS at gain 1.0; envelope = clip(rms / E_REF, 0, 1)
ENV_SMOOTH = 3           # causal moving average over this many frames
KW_HOLD_S = 0.6          # arm stays up this long after the keyword ends
KW_TAU_S = 0.12          # one-pole time constant of the arm raise
HEAD_TAU_S = 0.1         # one-pole time constant of the head turn (follows the interlocutor's energy)
NOISE_MAIN_DEG = 0.3     # std of input-independent smooth noise on each rule-driven channel of the main agent
NOISE_INTER_DEG = 0.5

KEYWORDS = ("high",)     # main agent saying this raises the left arm
DISTRACTORS = ("hi",)    # espeak-ng renders "hi" byte-identically to "high": only the text differs
P_KEYWORD = 0.8          # per utterance (both speakers), independently of the distractor
P_DISTRACTOR = 1.0

# (joint, channel, source, scale): delta_deg[k] = scale * source[k] (* speaker gain for "energy")
RULES = [
    ("b_r_forearm", "Yrotation", "energy", 50.0),
    ("b_r_arm", "Zrotation", "energy", -15.0),
    ("b_l_arm", "Zrotation", "keyword", 70.0),
    ("b_l_forearm", "Yrotation", "keyword", -40.0),
    ("b_neck0", "Yrotation", "interlocutor", 20.0),
    ("b_head", "Xrotation", "interlocutor", 10.0),
    ("b_spine1", "Zrotation", "speaker_lean", 1.0),
]
NOISE_JOINTS = ["b_spine0", "b_spine1", "b_spine2", "b_spine3", "b_neck0", "b_head",  # interlocutor sway
                "b_r_shoulder", "b_r_arm", "b_r_forearm", "b_r_wrist",
                "b_l_shoulder", "b_l_arm", "b_l_forearm", "b_l_wrist"]

# espeak voice configs; speakers 5 and 6 reuse configs 0 and 1 exactly, so only the speaker id
# (not the audio) tells them apart from speakers 1 and 2.
VOICES = [
    {"voice": "en-us", "pitch": 50, "speed": 165},
    {"voice": "en-gb+f3", "pitch": 65, "speed": 175},
    {"voice": "en-gb-scotland+m3", "pitch": 40, "speed": 155},
    {"voice": "en-029+f2", "pitch": 55, "speed": 170},
]
SPEAKERS = {  # id (1-based, as in metadata.csv): voice config, spine lean (deg), arm-swing gain
    1: {"voice_cfg": 0, "lean_deg": -6.0, "swing_gain": 1.0},
    2: {"voice_cfg": 1, "lean_deg": 4.0, "swing_gain": 0.6},
    3: {"voice_cfg": 2, "lean_deg": 0.0, "swing_gain": 1.4},
    4: {"voice_cfg": 3, "lean_deg": 8.0, "swing_gain": 0.8},
    5: {"voice_cfg": 0, "lean_deg": 6.0, "swing_gain": 0.5},
    6: {"voice_cfg": 1, "lean_deg": -4.0, "swing_gain": 1.3},
}

VOCAB = ("the a and to of in it is that we was you they so but for on with at this what "
         "there about just like really know think would could people time very good much "
         "going some thing year well because when then make back day work little long "
         "house water street city night music friend money table window garden morning "
         "never always maybe today tomorrow before after over under again other").split()
BACKCHANNELS = ["yeah", "okay", "right", "sure", "really", "hi"]

INTERLOCUTOR_POS = (0.0, 0.0, 120.0)  # stands in front (+Z), turned to face the main agent
INTERLOCUTOR_YAW = 180.0


def fail(msg):
    sys.exit("make_synthetic: error: " + msg)


# ---------------- skeleton ----------------

def read_skeleton(path):
    """Returns (hierarchy text ending in 'MOTION\\n', joint names, offsets text [J][3], frame 0)."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        fail(f"{path}: cannot read skeleton BVH ({e})")
    names, offsets, chans = [], [], []
    motion_line = None
    pending = None
    for i, raw in enumerate(lines):
        tok = raw.split()
        if not tok:
            continue
        if tok[0] in ("ROOT", "JOINT"):
            pending = raw.strip().split(None, 1)[1].strip()
        elif tok[0] == "End":
            pending = None
        elif tok[0] == "OFFSET" and pending is not None:
            offsets.append(tok[1:4])
        elif tok[0] == "CHANNELS" and pending is not None:
            chans.append(tok[2:])
            names.append(pending)
            pending = None
        elif tok[0] == "MOTION":
            motion_line = i
            break
    expected = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    if motion_line is None:
        fail(f"{path}: no MOTION line")
    if len(names) != 83 or any(c != expected for c in chans):
        fail(f"{path}: expected 83 joints with CHANNELS 6 {' '.join(expected)}")
    if motion_line + 3 >= len(lines):
        fail(f"{path}:{motion_line + 1}: expected Frames, Frame Time and a motion line")
    f0 = lines[motion_line + 3].split()
    if len(f0) != 6 * len(names):
        fail(f"{path}:{motion_line + 4}: expected {6 * len(names)} values, got {len(f0)}")
    hierarchy = "\n".join(lines[:motion_line + 1]) + "\n"
    return hierarchy, names, offsets, np.array([float(v) for v in f0])


def compact(text_or_value):
    """Shortest exact text of a decimal: '0.00000' -> '0', '91.50000' -> '91.5'."""
    s = text_or_value if isinstance(text_or_value, str) else f"{text_or_value:.2f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    if s in ("-0", "", "+0"):
        s = "0"
    return s


class BvhWriter:
    """Constant columns are pre-rendered; only animated channels are formatted per frame."""

    CH = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]

    def __init__(self, hierarchy, names, offsets, frame0):
        self.hierarchy = hierarchy
        self.names = names
        self.index = {n: j for j, n in enumerate(names)}
        base = []
        for j in range(len(names)):
            base += [compact(o) for o in offsets[j]]          # position channels = OFFSET
            base += [compact(float(v)) for v in frame0[6 * j + 3:6 * j + 6]]
        self.base_text = base
        self.base_rot = frame0.copy()

    def col(self, joint, channel):
        return 6 * self.index[joint] + self.CH.index(channel)

    def write(self, path, n_frames, animated):
        """animated: {column: float array [n_frames] of absolute channel values}."""
        cols = sorted(animated)
        parts = list(self.base_text)
        for c in cols:
            parts[c] = "{}"
        template = " ".join(parts) + "\n"
        vals = np.stack([np.round(animated[c], 2) for c in cols], axis=1) if cols else None
        out = [self.hierarchy, f"Frames: {n_frames}\n", f"Frame Time: {FRAME_TIME_TEXT}\n"]
        for k in range(n_frames):
            out.append(template.format(*(compact(float(v)) for v in vals[k])) if cols
                       else template)
        atomic_write_text(path, "".join(out))


# ---------------- io helpers ----------------

def atomic_write_bytes(path, data):
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def atomic_write_text(path, text):
    atomic_write_bytes(path, text.encode("utf-8"))


def wav_bytes(x):
    pcm = np.clip(np.round(x * 32767.0), -32768, 32767).astype("<i2").tobytes()
    hdr = b"RIFF" + (36 + len(pcm)).to_bytes(4, "little") + b"WAVEfmt "
    hdr += (16).to_bytes(4, "little") + (1).to_bytes(2, "little") + (1).to_bytes(2, "little")
    hdr += SR.to_bytes(4, "little") + (SR * 2).to_bytes(4, "little")
    hdr += (2).to_bytes(2, "little") + (16).to_bytes(2, "little")
    return hdr + b"data" + len(pcm).to_bytes(4, "little") + pcm


# ---------------- speech synthesis ----------------

def espeak_word(cfg, word):
    """One word from espeak-ng at 16 kHz, silence trimmed, length a multiple of GRID, RMS = E_REF."""
    cmd = ["espeak-ng", "-v", cfg["voice"], "-p", str(cfg["pitch"]), "-s", str(cfg["speed"]),
           "-z", "--stdout", word]
    try:
        res = subprocess.run(cmd, capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        fail(f"espeak-ng failed for voice {cfg['voice']} word '{word}': {e} "
             "(install with: apt-get install -y espeak-ng)")
    raw = res.stdout
    pos = raw.find(b"data")
    if raw[:4] != b"RIFF" or pos < 0:
        fail(f"espeak-ng gave no WAV for voice {cfg['voice']} word '{word}'")
    # espeak streams to stdout, so the RIFF/data sizes are placeholders: take everything after.
    pcm = raw[pos + 8:]
    x = np.frombuffer(pcm[:len(pcm) // 2 * 2], dtype="<i2").astype(np.float64) / 32768.0
    y = resample_fft(x, ESPEAK_SR, SR)
    a = np.abs(y)
    thr = 0.02 * a.max() if a.size and a.max() > 0 else 0.0
    on = np.nonzero(a > thr)[0]
    if on.size == 0:
        fail(f"espeak-ng produced silence for voice {cfg['voice']} word '{word}'")
    y = y[on[0]:on[-1] + 1]
    fade = min(32, y.size // 4)
    if fade > 0:  # avoids clicks at the cut points
        r = np.linspace(0.0, 1.0, fade)
        y[:fade] *= r
        y[-fade:] *= r[::-1]
    y = np.concatenate([y, np.zeros((-y.size) % GRID)])
    return y * (E_REF / np.sqrt(np.mean(y ** 2)))


def resample_fft(x, sr_in, sr_out):
    """Band-limited resampling of a short clip by spectrum truncation (clip is zero-padded)."""
    n_out = int(round(x.size * sr_out / sr_in))
    pad = 256  # keeps the periodic-wrap ringing out of the clip
    xp = np.concatenate([np.zeros(pad), x, np.zeros(pad)])
    n_out_p = int(round(xp.size * sr_out / sr_in))
    spec = np.fft.rfft(xp)
    keep = n_out_p // 2 + 1
    spec = spec[:keep]
    y = np.fft.irfft(spec, n_out_p) * (n_out_p / xp.size)
    p = int(round(pad * sr_out / sr_in))
    return y[p:p + n_out]


# ---------------- conversation plan ----------------

def plan_utterance(rng, n_lo, n_hi):
    n = int(rng.integers(n_lo, n_hi + 1))
    words = [VOCAB[int(rng.integers(len(VOCAB)))] for _ in range(n)]
    if rng.random() < P_KEYWORD:      # keyword, at a random position
        words.insert(int(rng.integers(len(words) + 1)), KEYWORDS[int(rng.integers(len(KEYWORDS)))])
    if rng.random() < P_DISTRACTOR:   # acoustically identical distractor
        words.insert(int(rng.integers(len(words) + 1)),
                     DISTRACTORS[int(rng.integers(len(DISTRACTORS)))])
    return words


def plan_session(rng, n_frames):
    """Text and turn structure (no timing yet): list of turns (speaker, utterances, backchannel)."""
    dur = n_frames / FPS
    turns = []
    spk = "main" if rng.random() < 0.5 else "inter"
    est = 0.4
    while est < 2 * dur:
        n_utt = int(rng.integers(1, 4))
        utts = [plan_utterance(rng, 2, 6) for _ in range(n_utt)]
        bc = None
        if rng.random() < 0.45:
            bc = [BACKCHANNELS[int(rng.integers(len(BACKCHANNELS)))]]
        turns.append({"speaker": spk, "utts": utts, "backchannel": bc,
                      "gap": float(rng.uniform(-0.5, 1.2)),
                      "pauses": [float(rng.uniform(0.25, 0.7)) for _ in utts],
                      "word_gaps": [[float(rng.uniform(0.03, 0.12)) for _ in u] for u in utts],
                      "gains": [float(rng.uniform(0.3, 1.0)) for _ in utts],
                      "jitter": [[float(rng.uniform(0.7, 1.0)) for _ in u] for u in utts],
                      "bc_pos": float(rng.uniform(0.2, 0.8)),
                      "bc_gain": float(rng.uniform(0.3, 0.9))})
        est += sum(0.3 * len(u) + 0.3 for u in utts)  # underestimate: surplus turns are dropped
        if rng.random() < 0.85:
            spk = "inter" if spk == "main" else "main"
    return turns


def to_grid(t):
    return int(round(t * SR / GRID)) * GRID


def layout_session(turns, n_frames, audio_of):
    """Places words in time. Returns {speaker: [(start_sample, word, clip)]} and utterance spans."""
    n_samples = n_frames * SR // FPS
    limit = n_samples - to_grid(0.3)
    words = {"main": [], "inter": []}
    spans = {"main": [], "inter": []}
    t = to_grid(0.4)
    max_turn = max(3.0, 0.25 * n_frames / FPS) * SR
    for turn in turns:
        spk = turn["speaker"]
        other = "inter" if spk == "main" else "main"
        turn_start = t
        placed_any = False
        budget = min(limit, turn_start + max_turn)  # long turns would silence the other speaker
        for u, utt in enumerate(turn["utts"]):
            u0, placed, truncated = t, 0, False
            for i, w in enumerate(utt):
                c = audio_of(spk, w) * (turn["gains"][u] * turn["jitter"][u][i])
                fits = t + c.size <= budget or (not placed_any and t + c.size <= limit)
                if not fits:
                    truncated = True
                    break
                words[spk].append((t, w, c))
                placed_any = True
                placed += 1
                t += c.size
                end = t
                if i + 1 < len(utt):
                    t += to_grid(turn["word_gaps"][u][i])
            if placed:
                spans[spk].append((u0, end))
                t = end + to_grid(turn["pauses"][u])
            if truncated or not placed:
                break
        turn_end = spans[spk][-1][1] if placed_any else t
        if placed_any and turn["backchannel"]:
            w = turn["backchannel"][0]
            c = audio_of(other, w) * turn["bc_gain"]
            b0 = turn_start + to_grid(turn["bc_pos"] * (turn_end - turn_start) / SR)
            if b0 + c.size <= limit and not overlaps(spans[other], b0, b0 + c.size):
                words[other].append((b0, w, c))
                spans[other].append((b0, b0 + c.size))
        if not placed_any:
            break
        # next turn starts `gap` after this turn's last word (negative gap: overlap) ...
        t = max(to_grid(0.1), spans[spk][-1][1] + to_grid(turn["gap"]))
        nxt = next_speaker(turns, turn)
        if nxt is not None:  # ... but a speaker never overlaps themself
            own_end = max([e for _, e in spans[nxt]] + [0])
            t = max(t, own_end + to_grid(0.15))
    for s in words:
        words[s].sort(key=lambda x: x[0])
        spans[s].sort()
    return words, spans


def next_speaker(turns, turn):
    i = turns.index(turn)
    return turns[i + 1]["speaker"] if i + 1 < len(turns) else None


def overlaps(spans, a, b):
    return any(a < e and s < b for s, e in spans)


# ---------------- dependency channels ----------------

def frame_starts(n_frames):
    # same framing as the reference system: window k starts at 533k + floor(k/3), 534 samples
    k = np.arange(n_frames)
    return 533 * k + k // 3


def energy_envelope(x, n_frames):
    starts = frame_starts(n_frames)
    rms = np.empty(n_frames)
    for k, s in enumerate(starts):
        w = x[s:s + 534]
        rms[k] = np.sqrt(np.mean(w ** 2))
    env = np.clip(rms / E_REF, 0.0, 1.0)
    c = np.cumsum(np.concatenate([np.zeros(ENV_SMOOTH), env]))
    smooth = (c[ENV_SMOOTH:] - c[:-ENV_SMOOTH]) / ENV_SMOOTH  # causal: frames k-2..k
    return rms, env, smooth


def indicator(intervals_s, n_frames, extend_s=0.0):
    t = np.arange(n_frames) / FPS
    ind = np.zeros(n_frames)
    for a, b in intervals_s:
        ind[(t >= a) & (t < b + extend_s)] = 1.0
    return ind


def one_pole(x, tau_s):
    a = 1.0 - np.exp(-1.0 / (FPS * tau_s))
    y = np.empty_like(x)
    acc = 0.0
    for k, v in enumerate(x):
        acc += a * (v - acc)
        y[k] = acc
    return y


def smooth_noise(rng, n, std):
    w = rng.standard_normal(n + 60)
    y = one_pole(w, 0.3)[60:]
    s = y.std()
    return y * (std / s) if s > 0 else y


# ---------------- session ----------------

def mix(words, n_samples, rng):
    x = rng.standard_normal(n_samples) * 1e-4  # noise floor: keeps silence non-digital
    for s, _, c in words:
        x[s:s + c.size] += c
    return np.clip(x, -0.999, 0.999)


def tsv_text(words):
    return "".join(f"{s / SR:.3f}\t{(s + c.size) / SR:.3f}\t{w}\n" for s, w, c in words)


def build_session(args, split, idx, main_id, inter_id, writer, audio_of, seed_seq):
    rng = np.random.default_rng(seed_seq)
    n_frames = 3 * int(round(rng.uniform(args.min_seconds, args.max_seconds) * FPS / 3))
    n_samples = n_frames * SR // FPS
    turns = plan_session(rng, n_frames)
    ids = {"main": main_id, "inter": inter_id}
    words, spans = layout_session(turns, n_frames, lambda spk, w: audio_of(ids[spk], w))
    x_main = mix(words["main"], n_samples, rng)
    x_inter = mix(words["inter"], n_samples, rng)

    rms, env, energy = energy_envelope(x_main, n_frames)
    kw_iv = [(s / SR, (s + c.size) / SR) for s, w, c in words["main"] if w in KEYWORDS]
    dist_iv = [(s / SR, (s + c.size) / SR) for s, w, c in words["main"] if w in DISTRACTORS]
    ikw_iv = [(s / SR, (s + c.size) / SR) for s, w, c in words["inter"] if w in KEYWORDS]
    kw = indicator(kw_iv, n_frames)
    kw_hold = indicator(kw_iv, n_frames, KW_HOLD_S)
    raise_ = one_pole(kw_hold, KW_TAU_S)
    vad = indicator([(a / SR, b / SR) for a, b in spans["inter"]], n_frames)
    # The head follows the interlocutor's speech energy, not just its voice activity: activity is largely
    # predictable from the main agent's own silences (turn-taking), the energy contour within words is not.
    _, _, inter_energy = energy_envelope(x_inter, n_frames)
    head = one_pole(inter_energy, HEAD_TAU_S)
    main_vad = indicator([(a / SR, b / SR) for a, b in spans["main"]], n_frames)
    spk = SPEAKERS[main_id]
    sources = {"energy": energy * spk["swing_gain"], "keyword": raise_, "interlocutor": head,
               "speaker_lean": np.full(n_frames, spk["lean_deg"])}

    deltas = {}
    for joint, ch, src, scale in RULES:
        deltas[f"{joint}.{ch}"] = scale * sources[src]

    prefix = f"{split}_2023_v0_{idx:03d}"
    d = os.path.join(args.out, split)
    for who, x, wl in (("main-agent", x_main, words["main"]), ("interloctr", x_inter, words["inter"])):
        atomic_write_bytes(os.path.join(d, who, "wav", f"{prefix}_{who}.wav"), wav_bytes(x))
        atomic_write_text(os.path.join(d, who, "tsv", f"{prefix}_{who}.tsv"), tsv_text(wl))

    # interlocutor: base pose facing the main agent, small input-independent noise
    anim = {}
    anim[writer.col("body_world", "Xposition")] = np.full(n_frames, INTERLOCUTOR_POS[0])
    anim[writer.col("body_world", "Yposition")] = np.full(n_frames, INTERLOCUTOR_POS[1])
    anim[writer.col("body_world", "Zposition")] = np.full(n_frames, INTERLOCUTOR_POS[2])
    anim[writer.col("body_world", "Yrotation")] = np.full(n_frames, INTERLOCUTOR_YAW)
    for j in NOISE_JOINTS:
        for ch in ("Zrotation", "Xrotation", "Yrotation"):
            c = writer.col(j, ch)
            anim[c] = writer.base_rot[c] + smooth_noise(rng, n_frames, NOISE_INTER_DEG)
    writer.write(os.path.join(d, "interloctr", "bvh", f"{prefix}_interloctr.bvh"), n_frames, anim)

    # Noise only on the channels a rule drives: per-dimension standardisation (docs/model-spec.md §6) would blow a
    # channel that carries nothing but noise up to unit variance, and under the L1 loss dozens of such
    # unpredictable dimensions drown the gradient of the rare, consistent ones (speaker lean, keyword).
    anim = {c: np.zeros(n_frames) for c in (writer.col("body_world", a + "position") for a in "XYZ")}
    for key, dv in deltas.items():
        joint, ch = key.split(".")
        c = writer.col(joint, ch)
        anim[c] = writer.base_rot[c] + smooth_noise(rng, n_frames, NOISE_MAIN_DEG) + dv
    if split != "tst":
        writer.write(os.path.join(d, "main-agent", "bvh", f"{prefix}_main-agent.bvh"), n_frames, anim)

    r4 = lambda a: [round(float(v), 4) for v in a]
    truth = {
        "prefix": prefix, "split": split, "fps": FPS, "n_frames": n_frames, "n_samples": n_samples,
        "main_agent_id": main_id, "interloctr_id": inter_id,
        "main_voice": VOICES[spk["voice_cfg"]], "interloctr_voice": VOICES[SPEAKERS[inter_id]["voice_cfg"]],
        "speaker_lean_deg": spk["lean_deg"], "swing_gain": spk["swing_gain"],
        "keyword_intervals": kw_iv, "distractor_intervals": dist_iv,
        "interloctr_keyword_intervals": ikw_iv,
        "main_utterances": [(a / SR, b / SR) for a, b in spans["main"]],
        "interloctr_utterances": [(a / SR, b / SR) for a, b in spans["inter"]],
        "channels": {
            "energy_rms": r4(rms), "energy_env": r4(env), "energy": r4(energy),
            "keyword": r4(kw), "keyword_hold": r4(kw_hold), "keyword_raise": r4(raise_),
            "distractor": r4(indicator(dist_iv, n_frames)),
            "interloctr_keyword": r4(indicator(ikw_iv, n_frames)),
            "interloctr_vad": r4(vad), "interloctr_energy": r4(inter_energy), "head_turn": r4(head),
            "main_vad": r4(main_vad),
        },
        "deltas_deg": {k: r4(v) for k, v in deltas.items()},
    }
    atomic_write_text(os.path.join(d, "truth", f"{prefix}.json"), json.dumps(truth, separators=(",", ":")))
    n_words = (len(words["main"]), len(words["inter"]))
    return prefix, n_frames, n_words, len(kw_iv)


def speaker_pairs(rng, n):
    ids = sorted(SPEAKERS)
    pairs = []
    for i in range(n):
        m = ids[i % len(ids)]
        others = [s for s in ids if s != m]
        pairs.append((m, others[int(rng.integers(len(others)))]))
    return pairs


# ---------------- verification of a generated dataset ----------------

class Checker:
    def __init__(self):
        self.errors = []

    def check(self, ok, where, msg):
        if not ok:
            self.errors.append(f"{where}: {msg}")
        return ok


def read_wav(path, ck):
    with open(path, "rb") as f:
        b = f.read()
    if not ck.check(len(b) >= 44 and b[:4] == b"RIFF" and b[8:12] == b"WAVE", path, "not a RIFF/WAVE file"):
        return None
    fmt, ch, sr = (int.from_bytes(b[20:22], "little"), int.from_bytes(b[22:24], "little"),
                   int.from_bytes(b[24:28], "little"))
    bits = int.from_bytes(b[34:36], "little")
    ck.check((fmt, ch, sr, bits) == (1, 1, SR, 16), path,
             f"expected PCM mono 16 kHz 16-bit, got fmt {fmt} ch {ch} sr {sr} bits {bits}")
    n = int.from_bytes(b[40:44], "little")
    ck.check(b[36:40] == b"data" and 44 + n == len(b), path, "data chunk size does not match the file")
    return np.frombuffer(b[44:44 + n], dtype="<i2").astype(np.float64) / 32767.0


def read_bvh_frames(path, hierarchy, ck):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if not ck.check(text.startswith(hierarchy), path, "HIERARCHY differs from the skeleton's"):
        return None
    lines = text[len(hierarchy):].split("\n")
    ok = ck.check(lines[0].startswith("Frames:") and lines[1] == f"Frame Time: {FRAME_TIME_TEXT}",
                  path, f"expected 'Frames: N' and 'Frame Time: {FRAME_TIME_TEXT}' after MOTION")
    if not ok:
        return None
    n = int(lines[0].split()[1])
    rows = [l for l in lines[2:] if l.strip()]
    ck.check(len(rows) == n, path, f"Frames: {n} but {len(rows)} motion lines")
    vals = np.array(" ".join(rows).split(), dtype=np.float64)
    if not ck.check(vals.size == len(rows) * 498, path, "expected 498 values on every motion line"):
        return None
    return vals.reshape(len(rows), 498)


def read_tsv(path, dur, ck):
    out = []
    with open(path, encoding="utf-8") as f:
        for i, line in enumerate(f, 1):
            parts = line.rstrip("\n").split("\t")
            if not ck.check(len(parts) == 3 and parts[2].strip(), f"{path}:{i}", "expected start<TAB>end<TAB>word"):
                continue
            a, b = float(parts[0]), float(parts[1])
            ck.check(0 <= a <= b <= dur + 1e-9, f"{path}:{i}", f"need 0 <= start <= end <= {dur:.3f}")
            ck.check(not out or a >= out[-1][0], f"{path}:{i}", "start times not sorted")
            ck.check(not out or a >= out[-1][1], f"{path}:{i}", "word overlaps the previous word")
            out.append((a, b, parts[2]))
    return out


def corr(a, b):
    if a.std() < 1e-9 or b.std() < 1e-9:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def verify(out, skeleton):
    hierarchy, names, offsets, frame0 = read_skeleton(skeleton)
    writer = BvhWriter(hierarchy, names, offsets, frame0)
    ck = Checker()
    rules_path = os.path.join(out, "rules.json")
    if not os.path.isfile(rules_path):
        fail(f"{rules_path}: missing")
    leans = {}
    n_sessions = 0
    for split in ("trn", "val", "tst"):
        meta = os.path.join(out, split, "metadata.csv")
        if not os.path.isfile(meta):
            continue
        with open(meta, encoding="utf-8") as f:
            rows = f.read().splitlines()
        ck.check(rows and rows[0].count(",") == 4, meta, "expected a 5-column header")
        for ln, row in enumerate(rows[1:], 2):
            fld = row.split(",")
            if not ck.check(len(fld) == 5, f"{meta}:{ln}", "expected 5 fields"):
                continue
            prefix, mid, iid = fld[0], int(fld[1]), int(fld[3])
            n_sessions += 1
            where = f"{split}/{prefix}"
            with open(os.path.join(out, split, "truth", prefix + ".json"), encoding="utf-8") as f:
                truth = json.load(f)
            nf = truth["n_frames"]
            ck.check((truth["main_agent_id"], truth["interloctr_id"]) == (mid, iid), where,
                     "metadata ids differ from truth")
            ch = {k: np.array(v) for k, v in truth["channels"].items()}
            for k, v in ch.items():
                ck.check(v.size == nf, where, f"truth channel {k} has {v.size} frames, expected {nf}")
            tsvs = {}
            for who in ("main-agent", "interloctr"):
                x = read_wav(os.path.join(out, split, who, "wav", f"{prefix}_{who}.wav"), ck)
                if x is None:
                    continue
                wav_ok = ck.check(x.size * FPS == nf * SR, where,
                                  f"{who} wav has {x.size} samples = {x.size * FPS / SR:.2f} frames, "
                                  f"truth {nf}")
                tsvs[who] = read_tsv(os.path.join(out, split, who, "tsv", f"{prefix}_{who}.tsv"),
                                     x.size / SR, ck)
                if who == "main-agent" and wav_ok:
                    _, _, energy = energy_envelope(x, nf)
                    ck.check(np.abs(energy - ch["energy"]).max() < 2e-3, where,
                             "energy envelope of the written wav differs from truth")
                bvh_files = [who] if (who == "interloctr" or split != "tst") else []
                for b in bvh_files:
                    m = read_bvh_frames(os.path.join(out, split, b, "bvh", f"{prefix}_{b}.bvh"),
                                        hierarchy, ck)
                    if m is None:
                        continue
                    if not ck.check(m.shape[0] == nf, where, f"{b} bvh has {m.shape[0]} frames, truth {nf}"):
                        continue
                    off = np.array([[float(v) for v in o] for o in offsets])
                    ck.check(np.abs(m[:, 6:].reshape(nf, 82, 6)[:, :, :3] - off[1:]).max() < 1e-9,
                             where, f"{b}: non-root position channels differ from OFFSETs")
                    if b == "main-agent":
                        check_dependencies(m, truth, writer, ck, where, leans)
            kw = [(a, e) for a, e, w in tsvs.get("main-agent", []) if w in KEYWORDS]
            ck.check(np.allclose(np.array(kw).reshape(-1, 2),
                                 np.array(truth["keyword_intervals"]).reshape(-1, 2)), where,
                     "keyword intervals in tsv and truth differ")
            vad = ch["interloctr_vad"]
            for a, e, w in tsvs.get("interloctr", []):
                k0, k1 = int(np.ceil(a * FPS)), int(np.ceil(e * FPS))
                ck.check(vad[k0:k1].min(initial=1) == 1, where, f"interlocutor word '{w}' at {a} outside vad")
    ck.check(n_sessions > 0, out, "no sessions found")
    for e in ck.errors[:50]:
        print("FAIL", e)
    print(f"verified {n_sessions} sessions in {out}: {len(ck.errors)} problems")
    return 0 if not ck.errors else 1


def check_dependencies(m, truth, writer, ck, where, leans):
    """Each rule's channel equals base + truth delta up to the small noise, and follows its source."""
    deltas = {k: np.array(v) for k, v in truth["deltas_deg"].items()}
    ch = {k: np.array(v) for k, v in truth["channels"].items()}
    source_of = {f"{j}.{c}": s for j, c, s, _ in RULES}
    report = []
    for key, d in deltas.items():
        joint, chan = key.split(".")
        col = writer.col(joint, chan)
        resid = m[:, col] - writer.base_rot[col] - d
        ck.check(abs(resid.mean()) < 4 * NOISE_MAIN_DEG and resid.std() < 3 * NOISE_MAIN_DEG, where,
                 f"{key}: residual mean {resid.mean():.2f} std {resid.std():.2f} exceeds the noise")
        src = source_of[key]
        sig = {"energy": ch["energy"], "keyword": ch["keyword_raise"],
               "interlocutor": ch["head_turn"]}.get(src)
        if sig is not None and sig.std() > 1e-3:
            r = abs(corr(m[:, col], sig))
            ck.check(r > 0.9, where, f"{key}: |corr| with {src} is {r:.3f}, expected > 0.9")
            report.append(f"{key}~{src} {r:.3f}")
        if src == "speaker_lean":
            leans.setdefault(truth["main_agent_id"], []).append(float((m[:, col] - writer.base_rot[col]).mean()))
            report.append(f"{key} lean {leans[truth['main_agent_id']][-1]:+.2f}")
    # Beyond its interlocutor term the head carries no main-agent dependency: the regression slope
    # of its residual on each main-agent source is noise-sized (degrees per unit source).
    for key in ("b_neck0.Yrotation", "b_head.Xrotation"):
        joint, chan = key.split(".")
        col = writer.col(joint, chan)
        resid = m[:, col] - writer.base_rot[col] - deltas[key]
        for src in ("energy", "keyword_raise"):
            x = ch[src] - ch[src].mean()
            if x.std() > 1e-3:
                slope = float(np.dot(resid - resid.mean(), x) / np.dot(x, x))
                ck.check(abs(slope) < 2.0, where, f"{key} residual follows {src} ({slope:.2f} deg/unit)")
    print(f"{where}: " + ", ".join(report))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="output directory (must be empty or absent)")
    ap.add_argument("--verify", action="store_true",
                    help="do not generate: check an existing --out (formats, lengths, dependencies)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trn", type=int, default=8)
    ap.add_argument("--val", type=int, default=2)
    ap.add_argument("--tst", type=int, default=1)
    ap.add_argument("--min-seconds", type=float, default=20.0)
    ap.add_argument("--max-seconds", type=float, default=40.0)
    ap.add_argument("--skeleton", default=os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "testdata", "bvh", "genea2023_skeleton",
        "sample1.bvh"))
    ap.add_argument("--jobs", type=int, default=2, help="parallel espeak-ng processes")
    ap.add_argument("--force", action="store_true", help="allow a non-empty --out")
    args = ap.parse_args()
    if args.verify:
        sys.exit(verify(os.path.abspath(args.out), args.skeleton))
    if not (1.0 <= args.min_seconds <= args.max_seconds):
        fail("need 1 <= --min-seconds <= --max-seconds")
    if min(args.trn, args.val, args.tst) < 0:
        fail("session counts must be >= 0")
    if shutil.which("espeak-ng") is None:
        fail("espeak-ng not found (apt-get install -y espeak-ng)")
    out = os.path.abspath(args.out)
    if os.path.realpath(args.skeleton).startswith(os.path.realpath(out) + os.sep):
        fail("--out must not contain the skeleton input")
    if os.path.isdir(out) and os.listdir(out) and not args.force:
        fail(f"{out} is not empty (use --force to write into it)")
    args.out = out

    hierarchy, names, offsets, frame0 = read_skeleton(args.skeleton)
    writer = BvhWriter(hierarchy, names, offsets, frame0)

    splits = [("trn", args.trn), ("val", args.val), ("tst", args.tst)]
    for split, n in splits:
        if n == 0:
            continue
        for sub in ("main-agent/bvh", "main-agent/wav", "main-agent/tsv", "interloctr/bvh",
                    "interloctr/wav", "interloctr/tsv", "truth"):
            if split == "tst" and sub == "main-agent/bvh":
                continue
            os.makedirs(os.path.join(out, split, sub), exist_ok=True)

    # Speaker pairs first, so only the voices in use are synthesised (all their words up front, in
    # parallel); layout then only looks words up. Session i of a split depends only on the seed and
    # i, not on the session counts.
    root = np.random.SeedSequence(args.seed)
    split_seeds = root.spawn(len(splits))
    plans = []
    for (split, n), ss in zip(splits, split_seeds):
        if n == 0:
            continue
        pair_rng = np.random.default_rng(ss.spawn(1)[0])
        plans.append((split, n, speaker_pairs(pair_rng, n), ss.spawn(n)))
    voices_used = sorted({SPEAKERS[s]["voice_cfg"] for _, _, pairs, _ in plans for p in pairs for s in p})
    words_needed = sorted(set(VOCAB) | set(BACKCHANNELS) | set(KEYWORDS) | set(DISTRACTORS))
    cache = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        futs = {(v, w): ex.submit(espeak_word, VOICES[v], w) for v in voices_used for w in words_needed}
        for key, fu in futs.items():
            cache[key] = fu.result()
    audio_of = lambda spk_id, w: cache[(SPEAKERS[spk_id]["voice_cfg"], w)]
    identical = {VOICES[v]["voice"]: all(np.array_equal(cache[(v, k)], cache[(v, d)])
                                         for k, d in zip(KEYWORDS, DISTRACTORS))
                 for v in voices_used}
    if not all(identical.values()):
        print(f"make_synthetic: warning: keyword and distractor audio differ: {identical}",
              file=sys.stderr)

    summary = []
    for split, n, pairs, sess_seeds in plans:
        meta = ["prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers\n"]
        for i in range(n):
            m, it = pairs[i]
            prefix, nf, nw, nk = build_session(args, split, i + 1, m, it, writer, audio_of, sess_seeds[i])
            meta.append(f"{prefix},{m:02d},finger_incl,{it:02d},finger_incl\n")
            summary.append(f"{prefix}: {nf} frames ({nf / FPS:.1f} s), main id {m:02d} "
                           f"({nw[0]} words, {nk} keywords), interlocutor id {it:02d} ({nw[1]} words)")
        atomic_write_text(os.path.join(out, split, "metadata.csv"), "".join(meta))

    rules = {
        "fps": FPS, "sample_rate": SR, "seed": args.seed, "e_ref": E_REF, "env_smooth_frames": ENV_SMOOTH,
        "keyword_hold_s": KW_HOLD_S, "keyword_tau_s": KW_TAU_S, "head_tau_s": HEAD_TAU_S,
        "noise_main_deg": NOISE_MAIN_DEG, "noise_interloctr_deg": NOISE_INTER_DEG,
        "noise_interloctr_joints": NOISE_JOINTS, "noise_main": "rule channels only", "keywords": list(KEYWORDS), "distractors": list(DISTRACTORS),
        "rules": [{"joint": j, "channel": c, "source": s, "scale_deg": k} for j, c, s, k in RULES],
        "speakers": {str(k): dict(v, voice=VOICES[v["voice_cfg"]]) for k, v in SPEAKERS.items()},
        "base_pose": "frame 0 of " + os.path.basename(args.skeleton) + ", body_world position 0",
        "interloctr_root": {"position": INTERLOCUTOR_POS, "Yrotation": INTERLOCUTOR_YAW},
        "keyword_distractor_audio_identical": identical,
    }
    atomic_write_text(os.path.join(out, "rules.json"), json.dumps(rules, indent=1))
    print("\n".join(summary))


if __name__ == "__main__":
    main()

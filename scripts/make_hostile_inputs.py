#!/usr/bin/env python3
"""Writes the hand-made hostile inputs of testdata/hostile/ (see its README). Deterministic; run from the repo root."""
import math
import os
import struct

OUT = "testdata/hostile"
TD = "testdata"


def put(name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)


def bvh(offset="0 0 0", frame_time="0.0333333", frames_decl=None, rows=("0 0 0 0 0 0",)):
    n = len(rows) if frames_decl is None else frames_decl
    return ("HIERARCHY\nROOT Hips\n{\n\tOFFSET %s\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
            "Yrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 10 0\n\t}\n}\nMOTION\nFrames: %d\nFrame Time: %s\n%s\n"
            % (offset, n, frame_time, "\n".join(rows)))


def fasttext_parts(path):
    """(header bytes up to the dictionary, dictionary entries, bytes after the dictionary) of a dense .bin."""
    d = open(path, "rb").read()
    p = 64
    size, nwords, nlabels = struct.unpack("<3i", d[p:p + 12])
    p += 28
    entries = []
    for _ in range(size):
        z = d.index(b"\0", p)
        entries.append(d[p:z + 10])
        p = z + 10
    return d[:64], d[64:92], entries, d[p:]


def main():
    os.makedirs(OUT, exist_ok=True)
    # BVH
    put("bvh_value_1e308.bvh", bvh(rows=("0 0 0 0 0 1e308", "0 0 0 0 0 0")))
    put("bvh_offset_1e300.bvh", bvh(offset="1e300 0 0"))
    put("bvh_frames_999999999.bvh", bvh(frames_decl=999999999))
    put("bvh_frame_time_1e-10.bvh", bvh(frame_time="1e-10"))
    put("bvh_frame_time_1000.bvh", bvh(frame_time="1000"))
    # One frame per second for 3000 s: --fps 10000 would ask for 3e7 frames.
    put("bvh_1fps_long.bvh", bvh(frame_time="1", rows=("0 0 0 0 0 0",) * 3000))

    # Audio: FLAC STREAMINFO claiming 2^36 - 1 samples; a float WAV holding a NaN.
    flac = bytearray(open(os.path.join(TD, "speech/mfa/mfa_michael.flac"), "rb").read())
    assert flac[:4] == b"fLaC"
    bits = int.from_bytes(flac[18:26], "big")
    bits = (bits & ~((1 << 36) - 1)) | ((1 << 36) - 1)
    flac[18:26] = bits.to_bytes(8, "big")
    put("flac_2e36_samples.flac", bytes(flac))
    samples = [0.0, 0.25, -0.25, float("nan"), 0.5]
    data = b"".join(struct.pack("<f", s) for s in samples)
    fmt = struct.pack("<HHIIHH", 3, 1, 16000, 16000 * 4, 4, 32)
    wav = b"RIFF" + struct.pack("<I", 4 + 8 + len(fmt) + 8 + len(data)) + b"WAVE" + b"fmt " + struct.pack(
        "<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(data)) + data
    put("wav_nan.wav", wav)

    # fastText .bin (from the gensim toy model): hostile counts, bucket 0, a matrix at an odd offset.
    head, dict_head, entries, rest = fasttext_parts(os.path.join(TD, "wordvec/gensim/toy-model.bin"))
    body = b"".join(entries)
    rows_huge = rest[:1] + struct.pack("<q", (1 << 61) + 1) + rest[9:]
    put("fasttext_rows_huge.bin", head + dict_head + body + rows_huge)
    put("fasttext_bucket_0.bin", head[:40] + struct.pack("<i", 0) + head[44:] + dict_head + body + rest)
    put("fasttext_dict_2e31.bin", head + struct.pack("<i", 2**31 - 1) + dict_head[4:] + body + rest)
    # One more byte in the first word moves the matrix to an offset that is not a multiple of 4.
    z = entries[0].index(b"\0")
    odd = entries[0][:z] + b"x" + entries[0][z:]
    put("fasttext_misaligned.bin", head + dict_head + odd + b"".join(entries[1:]) + rest)

    # .ftz built by hand: dim 4, one word, product quantizer of 4 sub-quantizers; rows = 2^62 + 1 wraps
    # rows x nsubq to 4 = codesize in 64-bit arithmetic.
    dim = 4
    hdr = struct.pack("<14i", 793712314, 12, dim, 5, 5, 1, 5, 1, 1, 1, 0, 0, 0, 100) + struct.pack("<d", 1e-4)
    dic = struct.pack("<3i2q", 1, 1, 0, 1, -1) + b"hello\0" + struct.pack("<qb", 1, 0)
    pq = struct.pack("<4i", dim, 4, 1, 1) + b"".join(struct.pack("<f", i / 1024.0) for i in range(dim * 256))
    ftz = hdr + dic + b"\x01" + b"\x00" + struct.pack("<2q", (1 << 62) + 1, dim) + struct.pack("<i", 4) + \
        bytes([1, 2, 3, 4]) + pq
    put("ftz_rows_wrap.ftz", ftz)

    # Text and word2vec headers claiming enormous dimensions.
    put("vec_dim_2e9.vec", "1 2000000000\nthe 0.1 0.2\n")
    put("word2vec_dim_2e62.bin", b"1 4611686018427387904\nthe \x00\x00\x80\x3f\n")

    # TextGrid with a tier count of 1e300.
    put("textgrid_count_1e300.TextGrid",
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 1\ntiers? <exists>\nsize = 1e300\n'
        'item []:\n')
    put("textgrid_intervals_1e300.TextGrid",
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 1\ntiers? <exists>\nsize = 1\n'
        'item []:\n    item [1]:\n        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n'
        '        xmax = 1\n        intervals: size = 1e300\n')

    # safetensors header nested 300000 levels deep.
    depth = 300000
    js = '{"a":' + "[" * depth + "]" * depth + "}"
    js += " " * ((8 - len(js) % 8) % 8)
    put("safetensors_deep.safetensors", struct.pack("<Q", len(js)) + js.encode())

    # npy with a shape entry beyond int64.
    h = "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999,), }"
    h += " " * ((64 - (10 + len(h) + 1) % 64) % 64) + "\n"
    put("npy_shape_huge.npy", b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h.encode())

    # metadata.csv rows: path traversal, a duplicate, an oversized id, a name that is not UTF-8.
    hdr_csv = "prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers\n"
    put("metadata_traversal.csv", hdr_csv + "../../x,1,fingers_incl,2,fingers_incl\n")
    put("metadata_duplicate.csv",
        hdr_csv + "a,1,fingers_incl,2,fingers_incl\nb,1,fingers_incl,2,fingers_incl\na,1,fingers_incl,2,fingers_incl\n")
    put("metadata_id_huge.csv", hdr_csv + "a,99999999999,fingers_incl,2,fingers_incl\n")
    put("metadata_not_utf8.csv", hdr_csv.encode() + b"ab\xff\xfe,1,fingers_incl,2,fingers_incl\n")

    # Model config asking for a 64k-wide network.
    put("config_65536.json",
        '{"d_model": 65536, "n_head": 32, "d_head": 32, "d_inner": 65536, "n_self": 4, "n_cross": 2, "mem_len": 180,'
        ' "seg_len": 90, "speaker_dim": 8, "n_speakers": 17, "audio_dim": 768, "text_dim": 300, "pose_dim": 501,'
        ' "dropout": 0.2, "dropatt": 0.0}\n')


if __name__ == "__main__":
    main()

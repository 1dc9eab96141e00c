"""Minimal safetensors reader/writer on numpy (Debian 12 has no python3-safetensors).

Format: 8-byte little-endian u64 header length N, then N bytes of JSON
{name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {str: str}},
then the raw little-endian tensor bytes; offsets are relative to the end of the header.

Contract: load() returns {name: ndarray (own copy, native byte order)} and the metadata
dict; it raises ValueError naming the file and the field for any malformed input.
save() writes atomically (PATH.tmp, then rename) and never leaves a partial file.
"""
import json
import os
import struct

import numpy as np

_DTYPES = {
    "F64": "<f8", "F32": "<f4", "F16": "<f2",
    "I64": "<i8", "I32": "<i4", "I16": "<i2", "I8": "i1",
    "U64": "<u8", "U32": "<u4", "U16": "<u2", "U8": "u1", "BOOL": "?",
}
_NAMES = {np.dtype(v).newbyteorder("<"): k for k, v in _DTYPES.items()}


def _bad(path, what):
    raise ValueError(f"{path}: {what}")


def load(path):
    """Returns (tensors, metadata)."""
    with open(path, "rb") as f:
        blob = f.read()
    if len(blob) < 8:
        _bad(path, f"file is {len(blob)} bytes, expected at least the 8-byte header length")
    (hlen,) = struct.unpack("<Q", blob[:8])
    if hlen > len(blob) - 8:
        _bad(path, f"header length {hlen} exceeds file size {len(blob)}")
    try:
        header = json.loads(blob[8:8 + hlen].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        _bad(path, f"header is not valid UTF-8 JSON ({e})")
    if not isinstance(header, dict):
        _bad(path, "header JSON is not an object")
    meta = header.pop("__metadata__", {}) or {}
    if not isinstance(meta, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                             for k, v in meta.items()):
        _bad(path, "__metadata__ must map strings to strings")
    data = memoryview(blob)[8 + hlen:]
    out = {}
    for name, info in header.items():
        if not isinstance(info, dict):
            _bad(path, f"tensor '{name}': entry is not an object")
        dt = info.get("dtype")
        if dt not in _DTYPES:
            _bad(path, f"tensor '{name}': unsupported dtype {dt!r}")
        shape = info.get("shape")
        offs = info.get("data_offsets")
        if (not isinstance(shape, list) or not all(isinstance(s, int) and s >= 0 for s in shape)):
            _bad(path, f"tensor '{name}': shape {shape!r} is not a list of non-negative ints")
        if (not isinstance(offs, list) or len(offs) != 2
                or not all(isinstance(o, int) for o in offs) or not 0 <= offs[0] <= offs[1] <= len(data)):
            _bad(path, f"tensor '{name}': data_offsets {offs!r} outside the {len(data)}-byte data area")
        dtype = np.dtype(_DTYPES[dt])
        need = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if offs[1] - offs[0] != need:
            _bad(path, f"tensor '{name}': {offs[1] - offs[0]} bytes for shape {shape} {dt}, expected {need}")
        arr = np.frombuffer(data[offs[0]:offs[1]], dtype=dtype).reshape(shape)
        out[name] = arr.astype(dtype.newbyteorder("="), copy=True)
    return out, meta


def save(path, tensors, metadata=None):
    """tensors: {name: ndarray}; written in sorted name order, 8-byte aligned like the reference."""
    header = {}
    chunks = []
    pos = 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name])
        key = a.dtype.newbyteorder("<")
        if key not in _NAMES:
            raise ValueError(f"{path}: tensor '{name}': dtype {a.dtype} has no safetensors name")
        raw = a.astype(key, copy=False).tobytes()
        header[name] = {"dtype": _NAMES[key], "shape": list(a.shape),
                        "data_offsets": [pos, pos + len(raw)]}
        chunks.append(raw)
        pos += len(raw)
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    hbytes = json.dumps(header, separators=(",", ":")).encode("utf-8")
    hbytes += b" " * (-len(hbytes) % 8)  # pad so the data area starts 8-byte aligned
    tmp = str(path) + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(hbytes)))
        f.write(hbytes)
        for c in chunks:
            f.write(c)
    os.replace(tmp, path)

#!/usr/bin/env python3
"""Runs the command blocks of docs/internals/ and compares what they print with what the docs show.

A compared block is a fenced block whose info string is `console`. Lines starting with `$ ` are commands
(run with bash from the repository root, one after another); every other line is the output the commands
before it must print, exactly. Paths under `build/` are replaced by the build directory given on the command
line, so the docs read as a reader types them. Blocks fenced as `sh` or `text` are not run: use them for
output that depends on the machine or on timing.

  python3 tests/doc_blocks.py --root REPO --build BUILD [--update] [FILE.md ...]

--update rewrites the expected output in the files from what the commands print now (review the diff).
Exit status 1 when any block's output differs, naming the file and line of the block.
"""
import argparse
import difflib
import os
import re
import subprocess
import sys

FENCE = re.compile(r"^```(\S*)\s*$")


def blocks(lines):
    """Yields (start line index, end line index, body lines) of each console block."""
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m and m.group(1):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            if m.group(1) == "console":
                yield i, j, lines[i + 1:j]
            i = j + 1
        else:
            i += 1


def run_block(body, root, build):
    """Runs each `$ ` command; returns the block as it should read (commands with their real output)."""
    out = []
    env = dict(os.environ, OMP_NUM_THREADS="1", LC_ALL="C")
    for line in body:
        if not line.startswith("$ "):
            continue
        cmd = line[2:]
        real = re.sub(r"(^|[\s=])build/", lambda m: m.group(1) + build.rstrip("/") + "/", cmd)
        p = subprocess.run(["bash", "-c", real], cwd=root, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=120)
        out.append(line)
        out.extend(p.stdout.splitlines())
        if p.returncode != 0:  # a documented command must succeed: the marker makes the block differ
            out.append(f"[exit status {p.returncode}]")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--update", action="store_true")
    ap.add_argument("files", nargs="*")
    a = ap.parse_args()
    root, build = os.path.abspath(a.root), os.path.abspath(a.build)
    files = a.files or sorted(
        os.path.join(root, "docs", "internals", f) for f in os.listdir(os.path.join(root, "docs", "internals"))
        if f.endswith(".md"))
    failed, count = 0, 0
    for path in files:
        with open(path) as fh:
            lines = fh.read().split("\n")
        new_lines, last = [], 0
        for start, end, body in blocks(lines):
            count += 1
            got = run_block(body, root, build)
            want = [l for l in body]
            new_lines += lines[last:start + 1] + got
            last = end
            if got != want:
                rel = os.path.relpath(path, root)
                if a.update:
                    print(f"{rel}:{start + 1}: updated")
                else:
                    failed += 1
                    print(f"{rel}:{start + 1}: the block's output differs from what the commands print now:")
                    sys.stdout.writelines(
                        l + "\n" for l in difflib.unified_diff(want, got, "docs", "now", lineterm=""))
        new_lines += lines[last:]
        if a.update and new_lines != lines:
            with open(path, "w") as fh:
                fh.write("\n".join(new_lines))
    print(f"doc blocks: {count} run, {failed} differ")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

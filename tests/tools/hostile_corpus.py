#!/usr/bin/env python3
"""The hostile-input corpus of issue 17: crafted files, generated here at test
time (never committed), and the nmd commands run against them from outside.

Each case is (name, nmd arguments, expected exit code, text the output must
contain) and optionally a check of the file system afterwards (a FIFO or a
device still what it was, no output escaped, nothing left half-written).
Every case runs under a timeout (a hang fails) and, outside the sanitizer
build, an address-space limit (memory that grows without bound fails).

  hostile_corpus.py --nmd build/dev/bin/nmd --repo . --work build/dev/hostile
                    [--no-memory-limit]   (AddressSanitizer reserves terabytes)

The files are made from the shipped model alone (its skeleton metadata is a
one-frame BVH of the rig), so the corpus needs no data set.
"""
import argparse
import json
import os
import re
import resource
import shutil
import stat
import struct
import subprocess
import sys
import time

TIMEOUT_S = 60
MEMORY_LIMIT = 3 << 30  # bytes of address space per command; the shipped model needs ~0.3 GB


# ---- safetensors ---------------------------------------------------------------------
def read_safetensors(path):
    blob = open(path, "rb").read()
    (n,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8:8 + n])
    return header, bytearray(blob[8 + n:])


def write_safetensors(path, header, data):
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + bytes(data))


def crafted_model(src, dst, metadata=None, patch=None, skeleton=None):
    """A copy of src with metadata values replaced, and patch(header, data) applied."""
    header, data = read_safetensors(src)
    meta = dict(header["__metadata__"])
    meta.update(metadata or {})
    if skeleton:
        meta["skeleton.bvh"] = skeleton(meta["skeleton.bvh"])
    header["__metadata__"] = meta
    if patch:
        patch(header, data)
    write_safetensors(dst, header, data)
    return dst


def set_f32(name, index, value):
    def patch(header, data):
        start = header[name]["data_offsets"][0] + 4 * index
        data[start:start + 4] = struct.pack("<f", value)
    return patch


def set_i64(name, index, value):
    def patch(header, data):
        start = header[name]["data_offsets"][0] + 8 * index
        data[start:start + 8] = struct.pack("<q", value)
    return patch


# ---- BVH -----------------------------------------------------------------------------
def clip_from_skeleton(skeleton_bvh, frames):
    """The model's one-frame skeleton as a clip of `frames` identical frames."""
    head, motion = skeleton_bvh.split("MOTION", 1)
    pose = [line for line in motion.strip().splitlines()
            if line.strip() and not line.startswith(("Frames", "Frame Time"))][0]
    return head + "MOTION\nFrames: %d\nFrame Time: 0.0333333\n" % frames + \
        "\n".join([pose] * frames) + "\n"


def joint_without_rotations(skeleton_bvh, joint):
    """The skeleton with `joint`'s rotation channels gone (its positions kept)."""
    lines = skeleton_bvh.splitlines()
    order, target = [], None
    for i, line in enumerate(lines):
        words = line.split()
        if words[:1] in (["ROOT"], ["JOINT"]):
            order.append(words[1])
        if words[:1] == ["CHANNELS"] and order and order[-1] == joint and target is None:
            target = len(order) - 1
            lines[i] = line[:line.index("CHANNELS")] + "CHANNELS 3 Xposition Yposition Zposition"
    text = "\n".join(lines) + "\n"
    head, motion = text.split("MOTION", 1)
    out = []
    for line in motion.splitlines():
        values = line.split()
        if values and not line.startswith(("Frames", "Frame Time")):
            del values[6 * target + 3:6 * target + 6]  # every joint has 6 channels
            line = " ".join(values)
        out.append(line)
    return head + "MOTION" + "\n".join(out) + "\n"


def bvh(joints_text, channels, frames_line, frame_time, rows):
    return ("HIERARCHY\n" + joints_text + "MOTION\n" + frames_line + "\n" +
            "Frame Time: %s\n" % frame_time + "".join(" ".join(["0"] * channels) + "\n"
                                                     for _ in range(rows)))


def root_only(frame_time, frames_line="Frames: 2", rows=2):
    joints = ("ROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
              "Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 "
              "Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\n")
    return bvh(joints, 9, frames_line, frame_time, rows)


def nested(depth):
    parts = ["ROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"]
    for d in range(1, depth):
        parts.append("JOINT J%d\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n" % d)
    parts.append("}\n" * depth)
    return bvh("".join(parts), 3 * depth, "Frames: 1", "0.0333", 1)


def siblings(count):
    parts = ["ROOT R\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"]
    for k in range(count):
        parts.append("JOINT S%d\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
                     "End Site\n{\nOFFSET 0 1 0\n}\n}\n" % k)
    parts.append("}\n")
    return bvh("".join(parts), 3 * (count + 1), "Frames: 1", "0.0333", 1)


# ---- the cases -----------------------------------------------------------------------
def is_fifo(p):
    return lambda: stat.S_ISFIFO(os.lstat(p).st_mode) or "%s is no longer a FIFO" % p


def is_dir(p):
    return lambda: stat.S_ISDIR(os.lstat(p).st_mode) or "%s is no longer a folder" % p


def is_char_device(p):
    return lambda: stat.S_ISCHR(os.lstat(p).st_mode) or "%s is no longer a device" % p


def absent(p):
    return lambda: not os.path.lexists(p) or "%s was written" % p


def no_temporaries(folder):
    def check():
        left = [f for f in os.listdir(folder) if ".tmp." in f]
        return not left or "temporaries left in %s: %s" % (folder, left)
    return check


def unchanged(p):
    before = open(p, "rb").read()
    return lambda: open(p, "rb").read() == before or "%s was changed" % p


def make_cases(w, model, classifiers):
    def f(name, text, mode="w"):
        path = os.path.join(w, name)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, mode) as out:
            out.write(text)
        return path

    meta = read_safetensors(model)[0]["__metadata__"]
    clip = f("clip.bvh", clip_from_skeleton(meta["skeleton.bvh"], 40))
    clip_copy = unchanged(clip)
    folder = os.path.join(w, "a-folder")
    os.makedirs(folder)
    fifo = os.path.join(w, "a-fifo")
    os.mkfifo(fifo)
    out = os.path.join(w, "out")
    os.makedirs(out)
    o_bvh = os.path.join(out, "o.bvh")
    C = []

    def case(name, args, code, needle, *checks):
        C.append((name, args, code, needle, checks))

    # -- every file option of every command: a folder, a FIFO, a device ------------
    not_regular = {folder: "is a directory", fifo: "not a regular file",
                   "/dev/zero": "not a regular file"}
    for bad, msg in not_regular.items():
        kind = {folder: "folder", fifo: "FIFO", "/dev/zero": "device"}[bad]
        case("convert IN = " + kind, ["convert", bad, o_bvh], 1, msg, absent(o_bvh))
        case("transfer --model " + kind, ["transfer", "--model", bad, "--content", clip,
                                          "--style", clip, "--out", o_bvh], 1, msg, absent(o_bvh))
        case("transfer --content " + kind, ["transfer", "--model", model, "--content", bad,
                                            "--style", clip, "--out", o_bvh], 1, msg, absent(o_bvh))
        case("transfer --style " + kind, ["transfer", "--model", model, "--content", clip,
                                          "--style", bad, "--out", o_bvh], 1, msg, absent(o_bvh))
        case("transfer --pairs " + kind, ["transfer", "--model", model, "--pairs", bad,
                                          "--out-dir", out], 1, msg)
        case("encode --model " + kind, ["encode", "--model", bad, clip], 1, msg)
        case("encode IN = " + kind, ["encode", "--model", model, bad], 1, msg)
        case("export IN = " + kind, ["export", bad, os.path.join(out, "e.safetensors")], 1, msg,
             absent(os.path.join(out, "e.safetensors")))
        case("eval --classifiers " + kind, ["eval", "--model", model, "--classifiers", bad,
                                            "--out", os.path.join(out, "report")], 1, msg)
        case("eval --model " + kind, ["eval", "--model", bad, "--classifiers", classifiers,
                                      "--out", os.path.join(out, "report")], 1,
             "not a regular file" if bad != folder else "is a directory")
        case("train --resume " + kind, ["train", "--resume", bad, "--out",
                                        os.path.join(out, "t.safetensors")], 1, msg)
        case("feet IN = " + kind, ["feet", os.path.join(out, "f.png"), bad], 1, msg,
             absent(os.path.join(out, "f.png")))
        case("view --content " + kind, ["view", "--content", bad, "--style", clip, "--result",
                                        clip, "--out", os.path.join(out, "v.html")], 1, msg,
             absent(os.path.join(out, "v.html")))
        case("view --index " + kind, ["view", "--index", bad, "--out-dir", out], 1, msg)
    outputs = {folder: is_dir(folder), fifo: is_fifo(fifo), "/dev/full": is_char_device("/dev/full")}
    for bad, still in outputs.items():
        kind = {folder: "folder", fifo: "FIFO", "/dev/full": "device"}[bad]
        msg = "not a regular file"
        case("convert OUT = " + kind, ["convert", clip, bad], 1, msg, still)
        case("transfer --out " + kind, ["transfer", "--model", model, "--content", clip, "--style",
                                        clip, "--out", bad], 1, msg, still)
        case("encode --out " + kind, ["encode", "--model", model, "--out", bad, clip], 1, msg, still)
        case("export OUT = " + kind, ["export", model, bad], 1, msg, still)
        case("train --out " + kind, ["train", "--set", "xia", "--out", bad], 1, msg, still)
        case("train-classifiers --out " + kind, ["train-classifiers", "--set", "xia", "--out", bad],
             1, msg, still)
        case("feet OUT = " + kind, ["feet", bad, clip], 1, msg, still)
        case("view --out " + kind, ["view", clip, "--out", bad], 1, msg, still)
    case("train --out in a missing folder", ["train", "--set", "xia", "--out",
                                             os.path.join(w, "no-such", "t.safetensors")], 1,
         "no-such: No such file or directory")
    case("encode to a full standard output", ["encode", "--model", model, clip,
                                              ">/dev/full"], 1, "cannot write the codes")
    case("encode --out /dev/full", ["encode", "--model", model, "--out", "/dev/full", clip], 1,
         "not a regular file", is_char_device("/dev/full"))

    # -- crafted checkpoint metadata and tensors, for every reader -------------------
    crafted = [
        ("config.frames=1e9", {"config.frames": "1000000000"}, None, None, "1000000000"),
        ("config.hidden=6000", {"config.hidden": "6000"}, None, None, "has shape"),
        ("config.hidden=128abc", {"config.hidden": "128abc"}, None, None, "config.hidden"),
        ("layout.rotating=2^40", None, set_i64("layout.rotating", 3, 1 << 40), None,
         "layout.rotating"),
        ("layout.rotating joint without rotations", None, None,
         lambda s: joint_without_rotations(s, "Neck"), "rotation channels"),
        ("NaN weight", None, set_f32("content_encoder.lstm.weight_ih_l0", 7, float("nan")), None,
         "non-finite"),
        ("NaN normalization.std", None, set_f32("normalization.std", 5, float("nan")), None,
         "non-finite"),
        ("zero normalization.std", None, set_f32("normalization.std", 5, 0.0), None,
         "normalization.std"),
    ]
    for k, (name, metadata, patch, skeleton, needle) in enumerate(crafted):
        m = crafted_model(model, os.path.join(w, "crafted-%d.safetensors" % k), metadata, patch,
                          skeleton)
        case("transfer --model " + name, ["transfer", "--model", m, "--content", clip, "--style",
                                          clip, "--out", o_bvh], 1, needle, absent(o_bvh))
        case("encode --model " + name, ["encode", "--model", m, clip], 1, needle)
        exported = os.path.join(out, "e-%d.safetensors" % k)
        case("export " + name, ["export", m, exported], 1, needle, absent(exported))
        case("train --resume " + name, ["train", "--resume", m, "--out",
                                        os.path.join(out, "t.safetensors")], 1, needle,
             absent(os.path.join(out, "t.safetensors")))

    # -- BVH ---------------------------------------------------------------------------
    case("BVH Frame Time 1000", ["transfer", "--model", model, "--content",
                                 f("ft1000.bvh", root_only("1000")), "--style", clip, "--out",
                                 o_bvh], 1, "the frame time must be in (0, 1]", absent(o_bvh))
    case("BVH Frame Time 1000, convert --fps 30", ["convert", "--fps", "30",
                                                   os.path.join(w, "ft1000.bvh"), o_bvh], 1,
         "the frame time must be in (0, 1]", absent(o_bvh))
    case("BVH Frame Time 1e300, convert --fps 30",
         ["convert", "--fps", "30", f("ft1e300.bvh", root_only("1e300")), o_bvh], 1,
         "the frame time must be in (0, 1]", absent(o_bvh))
    case("BVH Frame Time 1e-95 (fuzz_transfer)",
         ["transfer", "--model", model, "--content",
          f("ft1e-95.bvh", clip_from_skeleton(meta["skeleton.bvh"], 40).replace(
              "Frame Time: 0.0333333", "Frame Time: 1e-95")), "--style", clip, "--out", o_bvh],
         1, "source frame rate", absent(o_bvh))
    case("convert --fps 1e300", ["convert", "--fps", "1e300", clip, o_bvh], 2,
         "--fps 1e+300: expected a rate in (0, 10000]",
         absent(o_bvh))
    case("BVH 10,000 nested joints", ["convert", f("nested.bvh", nested(10000)), o_bvh], 1,
         "joints nested more than 256 deep", absent(o_bvh))
    case("BVH 100,000 sibling joints", ["convert", f("siblings.bvh", siblings(100000)), o_bvh], 1,
         "more than 4096 joints", absent(o_bvh))
    case("BVH huge Frames", ["convert", f("frames.bvh", root_only("0.0333", "Frames: 4000000000")),
                             o_bvh], 1, "Frames", absent(o_bvh))
    case("BVH Frames beyond an integer",
         ["convert", f("frames2.bvh", root_only("0.0333", "Frames: 99999999999999999999999")),
          o_bvh], 1, "Frames", absent(o_bvh))

    # -- the --pairs CSV ---------------------------------------------------------------
    pairs_out = os.path.join(w, "pairs-out")

    def pairs(name, text, code, needle, *checks):
        case("--pairs " + name, ["transfer", "--model", model, "--pairs",
                                 f(os.path.join("csv", re.sub(r"[^A-Za-z0-9]+", "_", name) + ".csv"), text),
                                 "--out-dir", pairs_out], code, needle, *checks)

    pairs("BOM header", "\ufeffcontent,style,out\n%s,%s,bom.bvh\n" % (clip, clip), 0, "bom.bvh",
          lambda: os.path.isfile(os.path.join(pairs_out, "bom.bvh")) or "no output")
    pairs("quoted fields", 'content,"style",out\n"%s",%s,"a, b.bvh"\n' % (clip, clip), 0,
          "a, b.bvh",
          lambda: os.path.isfile(os.path.join(pairs_out, "a, b.bvh")) or "no quoted output")
    pairs("bad line", "content,style,out\n%s,%s,ok.bvh\n# c\n%s,%s\n" % (clip, clip, clip, clip),
          1, "bad_line.csv:4: expected 3 columns")
    pairs("unclosed quote", 'content,style,out\n"%s,%s,x.bvh\n' % (clip, clip), 1,
          "unclosed_quote.csv:2: a quote opened at column 1 does not close")
    pairs("../ escape", "content,style,out\n%s,%s,../../escape.bvh\n" % (clip, clip), 1,
          "inside the output folder", absent(os.path.join(w, "escape.bvh")))
    pairs("absolute path", "content,style,out\n%s,%s,%s/abs.bvh\n" % (clip, clip, w), 1,
          "inside the output folder", absent(os.path.join(w, "abs.bvh")))
    case("--pairs output equal to input",
         ["transfer", "--model", model, "--pairs",
          f("same-as-input.csv", "content,style,out\nclip.bvh,clip.bvh,clip.bvh\n"), "--out-dir", w],
         1, "same-as-input.csv:2: the output", clip_copy)
    shutil.copy(clip, os.path.join(w, "csv", "c2.bvh"))
    case("--pairs output equal to input via --out-dir",
         ["transfer", "--model", model, "--pairs",
          f("csv/same.csv", "content,style,out\nc2.bvh,%s,c2.bvh\n" % clip), "--out-dir",
          os.path.join(w, "csv")], 1, "one of the pair's inputs",
         unchanged(os.path.join(w, "csv", "c2.bvh")))
    case("--out equal to --content", ["transfer", "--model", model, "--content", clip, "--style",
                                      clip, "--out", clip], 2, "is one of the inputs", clip_copy)
    case("--out equal to --content, another spelling",
         ["transfer", "--model", model, "--content", clip, "--style", clip, "--out",
          os.path.join(w, ".", "clip.bvh")], 2, "is one of the inputs", clip_copy)

    # -- the rest of the list --------------------------------------------------
    c_model = os.path.join(w, "C.safetensors")
    shutil.copy(model, c_model)
    case("export C C", ["export", c_model, c_model], 2, "OUT is IN", unchanged(c_model))
    case("export C ./C", ["export", c_model, os.path.join(w, ".", "C.safetensors")], 2,
         "OUT is IN", unchanged(c_model))
    case("train --batch 1600000000", ["train", "--set", "xia", "--batch", "1600000000", "--out",
                                      os.path.join(out, "t.safetensors")], 2, "batch")
    case("train --max-iterations -5", ["train", "--set", "xia", "--max-iterations", "-5", "--out",
                                       os.path.join(out, "t.safetensors")], 2,
         "--max-iterations must be -1")
    case("train --checkpoint-minutes nan", ["train", "--set", "xia", "--checkpoint-minutes", "nan",
                                            "--out", os.path.join(out, "t.safetensors")], 2,
         "failed to parse")
    C.append(("no temporaries left", None, None, None, (no_temporaries(out), no_temporaries(w))))
    return C


def run(nmd, args, limit_memory):
    def limits():
        if limit_memory:
            resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    stdout = subprocess.PIPE
    if args and args[-1] == ">/dev/full":  # standard output to a full device
        args = args[:-1]
        stdout = open("/dev/full", "wb")
    p = subprocess.run([nmd] + args, stdout=stdout, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                       timeout=TIMEOUT_S, preexec_fn=limits)
    text = (p.stdout or b"").decode(errors="replace") + p.stderr.decode(errors="replace")
    return p.returncode, text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nmd", required=True)
    ap.add_argument("--repo", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--no-memory-limit", action="store_true")
    ap.add_argument("--show", action="store_true", help="print each case's message too")
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    w = os.path.abspath(a.work)
    models = os.path.join(a.repo, "docs", "models")
    cases = make_cases(w, os.path.join(models, "nmd-bandai2.safetensors"),
                       os.path.join(models, "classifiers-bandai2.safetensors"))
    # The data folder of train's early checks: the shared one, as the tests use.
    os.environ.setdefault("NMD_DATA", os.path.join(a.repo, "..", "shared", "data"))
    failures, start = [], time.monotonic()
    for name, args, code, needle, checks in cases:
        t0 = time.monotonic()
        why = []
        if args is not None:
            try:
                rc, text = run(a.nmd, args, not a.no_memory_limit)
            except subprocess.TimeoutExpired:
                rc, text = None, "(timed out after %d s)" % TIMEOUT_S
            if rc != code:
                why.append("exit %s, expected %d" % (rc, code))
            if needle not in text:
                why.append("the output lacks %r" % needle)
        for check in checks:
            ok = check()
            if ok is not True:
                why.append(str(ok))
        line = "%-58s %5.2f s  %s" % (name, time.monotonic() - t0,
                                       "ok" if not why else "FAILED: " + "; ".join(why))
        print(line, flush=True)
        if a.show and args is not None and text.strip():
            print("    -> exit %s: %s" % (rc, text.strip().splitlines()[-1][:160]), flush=True)
        if why:
            failures.append(name)
            if args is not None:
                print("    nmd " + " ".join(args) + "\n    " +
                      "\n    ".join(text.strip().splitlines()[-6:]), flush=True)
    print("%d cases, %d failed, %.1f s" % (len(cases), len(failures), time.monotonic() - start))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""SIGINT and SIGTERM against long nmd commands, from outside (issue 17).

  signal_test.py --nmd build/dev/bin/nmd --repo . --data ../shared/data --work DIR

- `nmd train` on a tiny run: SIGINT ends it with exit 130 and a checkpoint
  that resumes (and counts the iterations it had); SIGTERM gives 143. While a
  folder blocks its temporary, periodic checkpoints fail with a warning, the
  last good file stays loadable, and the next period writes again.
- `nmd train --resume` with a changed --hidden is refused, naming the option.
- `nmd transfer --pairs`: SIGTERM ends it with 143; the outputs written are
  whole, the rest are not written, no temporary is left.

No timing is asserted: the script waits for log lines (generous timeouts) and
only then sends the signal.
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

WAIT_S = 300  # for a log line or an exit; far above what any step takes


class Proc:
    """A command whose output (the log is on standard output, errors on
    standard error) is collected line by line."""

    def __init__(self, args):
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, text=True)
        self.lines, self.lock = [], threading.Lock()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.p.stdout:
            with self.lock:
                self.lines.append(line)

    def text(self):
        with self.lock:
            return "".join(self.lines)

    def wait_for(self, pattern, after=0):
        """The first match of pattern in the log after `after` characters."""
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            m = re.compile(pattern).search(self.text(), after)
            if m:
                return m
            if self.p.poll() is not None:
                self.reader.join(5)
                m = re.compile(pattern).search(self.text(), after)
                if m:
                    return m
                fail("exited %s before %r\n%s" % (self.p.returncode, pattern, self.text()))
            time.sleep(0.05)
        self.p.kill()
        fail("no %r within %d s\n%s" % (pattern, WAIT_S, self.text()))

    def end(self):
        try:
            rc = self.p.wait(WAIT_S)
        except subprocess.TimeoutExpired:
            self.p.kill()
            fail("did not exit within %d s of the signal\n%s" % (WAIT_S, self.text()))
        self.reader.join(5)
        return rc


def fail(why):
    print("FAILED: " + why, flush=True)
    sys.exit(1)


def expect(cond, why):
    if not cond:
        fail(why)


def nmd_run(nmd, args):
    p = subprocess.run([nmd] + args, capture_output=True, text=True, timeout=WAIT_S)
    return p.returncode, p.stdout + p.stderr


def train_args(a, out, *more):
    # A tiny model on the Bandai-Namco set (the Xia test clips have too few
    # contents for a batch grid); a resumed run takes the checkpoint's sizes.
    fresh = [] if "--resume" in more else ["--hidden", "8", "--batch", "16", "--epochs", "1000"]
    return [a.nmd, "train", "--data", a.data, "--set", "bandai2", "--threads", "1",
            "--no-progress", "--log-level", "debug", "--out", out] + fresh + list(more)


def test_train_sigint(a, w):
    ck = os.path.join(w, "sigint.safetensors")
    t = Proc(train_args(a, ck, "--checkpoint-minutes", "0"))
    t.wait_for(r"iteration 3: ")
    t.p.send_signal(signal.SIGINT)
    rc = t.end()
    expect(rc == 130, "train after SIGINT: exit %s, expected 130\n%s" % (rc, t.text()))
    m = re.search(r"training interrupted after (\d+) iterations", t.text())
    expect(m, "no 'training interrupted' line\n" + t.text())
    done = int(m.group(1))
    expect(os.path.isfile(ck), "no checkpoint after SIGINT")
    # --resume refuses a changed model option and names it (before the data
    # set is read); the same value passes.
    rc, text = nmd_run(a.nmd, train_args(a, ck, "--resume", ck)[1:] + ["--hidden", "16"])
    expect(rc == 2 and "--hidden 16 differs from the resumed checkpoint's 8" in text,
           "resume --hidden 16: exit %s\n%s" % (rc, text))
    print("train --resume --hidden 16: exit 2, the option named", flush=True)
    rc, text = nmd_run(a.nmd, train_args(a, ck, "--resume", ck, "--max-iterations",
                                         str(done + 2), "--checkpoint-minutes", "0",
                                         "--hidden", "8")[1:])
    expect(rc == 0, "resume: exit %s\n%s" % (rc, text))
    expect("(%d iterations done)" % done in text, "resume did not start at %d\n%s" % (done, text))
    expect("after %d iterations" % (done + 2) in text, "resume did not run on\n" + text)
    print("train SIGINT: exit 130, checkpoint of %d iterations resumed (with --hidden 8, its "
          "own)" % done, flush=True)


def test_train_sigterm_and_failed_checkpoints(a, w):
    ck = os.path.join(w, "sigterm.safetensors")
    t = Proc(train_args(a, ck, "--checkpoint-minutes", "0.0001"))  # after every iteration
    seen = t.wait_for(r"checkpoint written: ").end()
    in_way = "%s.tmp.%d" % (ck, t.p.pid)  # the writer's temporary: a folder blocks it
    deadline = time.monotonic() + WAIT_S
    while True:  # the writer's own temporary may be there for a moment
        try:
            os.mkdir(in_way)
            break
        except FileExistsError:
            expect(time.monotonic() < deadline, "the writer's temporary stays at " + in_way)
            time.sleep(0.001)
    warned = t.wait_for(r"checkpoint not written \(.*cannot create", seen).end()
    # The last good checkpoint is whole while the writes fail.
    rc, text = nmd_run(a.nmd, ["export", ck, os.path.join(w, "copy.safetensors")])
    expect(rc == 0 and "dropped the training state" in text,
           "the last good checkpoint does not load: exit %s\n%s" % (rc, text))
    os.rmdir(in_way)
    t.wait_for(r"checkpoint written: ", warned)  # retried at the next period
    t.p.send_signal(signal.SIGTERM)
    rc = t.end()
    expect(rc == 143, "train after SIGTERM: exit %s, expected 143\n%s" % (rc, t.text()))
    expect("training interrupted" in t.text(), "no 'training interrupted' line\n" + t.text())
    rc, text = nmd_run(a.nmd, ["export", ck, os.path.join(w, "copy.safetensors")])
    expect(rc == 0, "the checkpoint after SIGTERM does not load\n" + text)
    left = [f for f in os.listdir(w) if ".tmp." in f]
    expect(not left, "temporaries left: %s" % left)
    print("train SIGTERM: exit 143; failed periodic checkpoints warned, kept the last good "
          "one and retried", flush=True)


def test_transfer_pairs_sigterm(a, w):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import hostile_corpus
    model = os.path.join(a.repo, "docs", "models", "nmd-bandai2.safetensors")
    meta = hostile_corpus.read_safetensors(model)[0]["__metadata__"]
    clip = os.path.join(w, "long.bvh")
    with open(clip, "w") as f:
        f.write(hostile_corpus.clip_from_skeleton(meta["skeleton.bvh"], 3000))
    n = 200
    csv = os.path.join(w, "pairs.csv")
    with open(csv, "w") as f:
        f.write("content,style,out\n" + "".join("long.bvh,long.bvh,o%03d.bvh\n" % k
                                                for k in range(n)))
    out = os.path.join(w, "pairs-out")
    t = Proc([a.nmd, "transfer", "--model", model, "--pairs", csv, "--out-dir", out,
              "--threads", "1"])
    t.wait_for(r"-> .*o000\.bvh")
    t.p.send_signal(signal.SIGTERM)
    rc = t.end()
    expect(rc == 143, "transfer --pairs after SIGTERM: exit %s, expected 143\n%s" % (rc, t.text()))
    written = sorted(f for f in os.listdir(out) if f.endswith(".bvh"))
    left = [f for f in os.listdir(out) if ".tmp." in f]
    expect(not left, "temporaries left: %s" % left)
    expect(0 < len(written) < n, "%d of %d outputs written" % (len(written), n))
    for name in written:  # each one whole: nmd reads it back
        rc, text = nmd_run(a.nmd, ["convert", os.path.join(out, name), os.path.join(w, "x.bvh")])
        expect(rc == 0, "%s is not a whole clip: %s" % (name, text))
    print("transfer --pairs SIGTERM: exit 143, %d whole outputs of %d, no temporary"
          % (len(written), n), flush=True)


def main():
    ap = argparse.ArgumentParser()
    for k in ("--nmd", "--repo", "--data", "--work"):
        ap.add_argument(k, required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    w = os.path.abspath(a.work)
    test_train_sigint(a, w)
    test_train_sigterm_and_failed_checkpoints(a, w)
    test_transfer_pairs_sigterm(a, w)
    return 0


if __name__ == "__main__":
    sys.exit(main())

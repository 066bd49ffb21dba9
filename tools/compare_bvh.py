#!/usr/bin/env python3
# Compares every BVH (and codes CSV) under two output trees, file by file: whether
# they are byte-identical, whether the BVH headers are the same, and the largest
# |difference| of the MOTION values (degrees and length units) or CSV numbers.
# Used to show that a refactoring leaves `nmd transfer` / `nmd encode` output
# unchanged: run both builds into two folders, then
#   /usr/bin/python3 tools/compare_bvh.py OUT_BEFORE OUT_AFTER
import sys, os, numpy as np
a, b = sys.argv[1], sys.argv[2]
def motion(p):
    t = open(p).read().split('\n'); i = [k for k,l in enumerate(t) if l.startswith('Frame Time')][0]
    return '\n'.join(t[:i+1]), np.array([[float(x) for x in l.split()] for l in t[i+1:] if l.strip()])
worst = 0
for root, _, files in os.walk(a):
    for f in sorted(files):
        pa = os.path.join(root, f); pb = os.path.join(b, os.path.relpath(pa, a))
        same = open(pa,'rb').read() == open(pb,'rb').read()
        if f.endswith('.bvh'):
            ha, ma = motion(pa); hb, mb = motion(pb)
            d = np.abs(ma - mb).max() if ma.shape == mb.shape else float('inf')
        else:
            ra = [l.split(',') for l in open(pa).read().split('\n')[1:] if l]
            rb = [l.split(',') for l in open(pb).read().split('\n')[1:] if l]
            d = max(abs(float(x)-float(y)) for p,q in zip(ra,rb) for x,y in zip(p[3:],q[3:]))
            ha = hb = ''
        worst = max(worst, d)
        print(f"{os.path.relpath(pa, a):55s} identical={same!s:5s} header_same={ha==hb!s:5s} max|diff|={d:.3g}")
print("worst", worst)

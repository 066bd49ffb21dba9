#!/usr/bin/env python3
"""Tests of `nmd view` (docs/viewer.md), run by ctest.

browser: a real walk is transferred to another style with the shipped model,
  `nmd view --content --style --result` writes the page, and headless Chromium
  opens it from a file:// URL in #selftest mode (which plays, then seeks with
  the slider, and writes what it saw as JSON into the DOM). Twice, at two seek
  points; each run also takes a screenshot. Checked: each skeleton loaded with
  the joint and frame counts of its file (counted here from the text), playing
  advanced every clip, the slider put every clip on the expected frame and the
  figure moved there, and each panel of the screenshot shows its skeleton's
  colour. Exit 77 (ctest SKIP) only when chromium is not installed.
  NMD_VIEW_SCREENSHOTS=DIR also copies the two screenshots there (docs/viewer/).
refuse: `nmd view` refuses a BVH that does not parse, with its file and line,
  exit 1, before writing any page (also with --index); usage errors exit 2.
"""
import argparse
import json
import html
import os
import re
import shutil
import struct
import subprocess
import sys
import time
import zlib

SKIP = 77
CONTENT = 'dataset-2_walk_normal_001.bvh'
STYLE = 'dataset-2_walk_elderly_001.bvh'
WINDOW = (1500, 560)


def fail(msg):
    print('FAIL: ' + msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)
    print('ok: ' + msg)


def run(cmd, **kw):
    t = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    print('$ %s  (%.1f s, exit %d)' % (' '.join(cmd), time.time() - t, p.returncode))
    return p


def bvh_counts(path):
    """Joints (ROOT and JOINT entries, not End Sites) and frames, from the text."""
    text = open(path).read()
    joints = len(re.findall(r'^\s*(?:ROOT|JOINT)\s', text, re.M))
    frames = int(re.search(r'^\s*Frames:\s*(\d+)', text, re.M).group(1))
    return joints, frames


def read_png(path):
    """RGB(A) 8-bit non-interlaced PNG -> (width, height, channels, rows of bytes)."""
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        fail(path + ': not a PNG')
    pos, idat, head = 8, b'', None
    while pos < len(data):
        n, kind = struct.unpack('>I4s', data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b'IHDR':
            head = struct.unpack('>IIBBBBB', body)
        elif kind == b'IDAT':
            idat += body
        pos += 12 + n
    w, h, depth, colour, _, _, interlace = head
    if depth != 8 or colour not in (2, 6) or interlace:
        fail('%s: unsupported PNG (depth %d, colour %d)' % (path, depth, colour))
    ch = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = w * ch
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(h):
        f = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - ch] if x >= ch else 0
            b = prev[x]
            c = prev[x - ch] if x >= ch else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + ((a + b) >> 1)) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, ch, rows


def chroma(r, g, b):
    s = r + g + b
    return (r / s, g / s, b / s) if s else (0.0, 0.0, 0.0)


def colour_counts(png, rect, colours, dpr):
    """Pixels in rect whose chromaticity is near each colour (brightness > 90)."""
    w, h, ch, rows = png
    targets = [chroma(*bytes.fromhex(c[1:])) for c in colours]
    counts = [0] * len(colours)
    x0, y0 = int(rect['x'] * dpr) + 2, int(rect['y'] * dpr) + 2
    x1 = min(w, int((rect['x'] + rect['width']) * dpr) - 2)
    y1 = min(h, int((rect['y'] + rect['height']) * dpr) - 2)
    for y in range(y0, y1):
        row = rows[y]
        for x in range(x0, x1):
            r, g, b = row[x * ch], row[x * ch + 1], row[x * ch + 2]
            if r + g + b < 90:
                continue
            c = chroma(r, g, b)
            for k, t in enumerate(targets):
                if max(abs(c[0] - t[0]), abs(c[1] - t[1]), abs(c[2] - t[2])) < 0.07:
                    counts[k] += 1
    return counts


def find_chromium():
    for name in ('chromium', 'chromium-browser', 'google-chrome'):
        p = shutil.which(name)
        if p:
            return p
    return None


def ensure_data(repo):
    d = os.path.join(repo, 'data', 'bandai-namco-2', 'data')
    if not os.path.isfile(os.path.join(d, CONTENT)):
        p = run(['bash', os.path.join(repo, 'tools', 'extract-data.sh')])
        if p.returncode != 0:
            fail('tools/extract-data.sh failed: ' + p.stderr)
    for f in (CONTENT, STYLE):
        if not os.path.isfile(os.path.join(d, f)):
            fail('the Bandai-Namco clip %s is missing in %s' % (f, d))
    return d


def selftest(chromium, page, seek, shot):
    url = 'file://' + os.path.abspath(page) + '#selftest&seek=%g' % seek
    # On a loaded machine (the CI runs two builds' tests at once) the page may
    # not have parsed its 0.6 MB script within the virtual time budget: try
    # again with a longer one. A page that reports an error fails at once.
    for budget in (4000, 12000, 30000):
        p = run([chromium, '--headless', '--no-sandbox', '--use-gl=swiftshader',
                 '--enable-unsafe-swiftshader', '--hide-scrollbars', '--mute-audio',
                 '--no-first-run', '--disable-extensions', '--user-data-dir=' + os.path.dirname(shot) + '/profile',
                 '--window-size=%d,%d' % WINDOW, '--virtual-time-budget=%d' % budget,
                 '--screenshot=' + shot, '--dump-dom', url], timeout=180)
        m = re.search(r'<pre id="nmd-selftest"[^>]*>(.*?)</pre>', p.stdout, re.S)
        if m and m.group(1).strip():
            break
        print('no #selftest result with a virtual time budget of %d ms; trying a longer one' % budget)
    if not m or not m.group(1).strip():
        fail('no #selftest result in the page (chromium exit %d):\n%s' % (p.returncode, p.stderr[-3000:]))
    report = json.loads(html.unescape(m.group(1)))
    if 'error' in report:
        fail('the page failed: ' + report['error'])
    if not os.path.isfile(shot):
        fail('chromium wrote no screenshot ' + shot)
    return report


def browser(args):
    chromium = find_chromium()
    if not chromium:
        print('SKIP: chromium is not installed (tools/install-deps.sh installs it)')
        return SKIP
    os.makedirs(args.work, exist_ok=True)
    d = ensure_data(args.repo)
    content, style = os.path.join(d, CONTENT), os.path.join(d, STYLE)
    result = os.path.join(args.work, 'walk_normal_as_elderly.bvh')
    model = os.path.join(args.repo, 'docs', 'models', 'nmd-bandai2.safetensors')
    p = run([args.nmd, 'transfer', '--model', model, '--content', content, '--style', style,
             '--out', result])
    check(p.returncode == 0, 'nmd transfer wrote the walk in the elderly style' + p.stderr[-2000:])
    page = os.path.join(args.work, 'walk.html')
    if os.path.exists(page):
        os.remove(page)
    p = run([args.nmd, 'view', '--content', content, '--style', style, '--result', result,
             '--title', 'walk (normal) in the elderly style', '--out', page])
    check(p.returncode == 0 and os.path.isfile(page), 'nmd view wrote the page ' + p.stderr)
    text = open(page).read()
    check(not re.search(r'<(script|link|img|iframe)[^>]*\bsrc=|@import|\bhref="http', text),
          'the page loads nothing from outside')

    files = [content, style, result]
    expected = [bvh_counts(f) for f in files]
    shots = []
    for n, seek in enumerate((0.4, 0.75)):
        shot = os.path.join(args.work, 'viewer-%d.png' % (n + 1))
        if os.path.exists(shot):
            os.remove(shot)
        r = selftest(chromium, page, seek, shot)
        clips = r['clips']
        check(len(clips) == 3, 'three skeletons loaded')
        for f, c, (joints, frames) in zip(files, clips, expected):
            check(c['name'] == os.path.basename(f), 'clip %s is in its place' % c['name'])
            check(c['joints'] == joints and c['parsed_joints'] == joints,
                  '%s: %d joints loaded (file: %d)' % (c['name'], c['joints'], joints))
            check(c['frames'] == frames and c['parsed_frames'] == frames,
                  '%s: %d frames loaded (file: %d)' % (c['name'], c['frames'], frames))
            check(c['foot_joints'] == ['Foot_L', 'Toes_L', 'Foot_R', 'Toes_R'],
                  '%s: foot joints %s' % (c['name'], c['foot_joints']))
        # The two captured clips stand on their toes for much of the walk.
        for c in clips[:2]:
            check(c['contacts'] > c['frames'] // 4, '%s: %d contact frames' % (c['name'], c['contacts']))
        play = r['play']
        check(all(a > s for s, a in zip(play['start'], play['after'])),
              'playing advanced every clip: %s -> %s' % (play['start'], play['after']))
        seek_r = r['seek']
        step_time = min(c['frame_time'] for c in clips)
        steps = round(max((c['frames'] - 1) * c['frame_time'] for c in clips) / step_time) + 1
        step = int((steps - 1) * seek)
        check(seek_r['step'] == step, 'the slider was set to step %d' % step)
        want = [min(round(step * step_time / c['frame_time']), c['frames'] - 1) for c in clips]
        check(seek_r['frames'] == want, 'the slider put the clips on frames %s (%s)' % (want, seek_r['frames']))
        check(all(e < 1e-3 for e in seek_r['follow_error']), 'the figures are drawn at those frames')
        check(all(m > 50 for m in seek_r['follow_moved']),
              'the walkers moved by %s cm between frame 1 and there' % [round(m) for m in seek_r['follow_moved']])
        png = read_png(shot)
        dpr = r['device_pixel_ratio']
        colours = [pn['colour'] for pn in r['panels']]
        for k, pn in enumerate(r['panels']):
            counts = colour_counts(png, pn, colours, dpr)
            own, others = counts[k], max(counts[:k] + counts[k + 1:] + [0])
            check(own > 1500 and own > 10 * others,
                  'panel %d shows its %s skeleton (pixels of each colour below its label: %s)'
                  % (k + 1, pn['colour'], counts))
        shots.append(shot)
    copy = os.environ.get('NMD_VIEW_SCREENSHOTS')
    if copy:
        os.makedirs(copy, exist_ok=True)
        for s in shots:
            shutil.copy(s, copy)
        print('copied the screenshots to ' + copy)
    print('PASS')
    return 0


BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Foot_L
  {
    OFFSET 0 -80 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 0 0 0 0 0 0
"""


def refuse(args):
    os.makedirs(args.work, exist_ok=True)
    good = os.path.join(args.work, 'good.bvh')
    bad = os.path.join(args.work, 'bad.bvh')
    open(good, 'w').write(BVH)
    lines = BVH.splitlines(True)
    lines[16] = 'Frames: two\n'  # line 17
    open(bad, 'w').write(''.join(lines))
    page = os.path.join(args.work, 'page.html')
    for f in (page,):
        if os.path.exists(f):
            os.remove(f)
    p = run([args.nmd, 'view', '--content', good, '--style', bad, '--out', page])
    check(p.returncode == 1, 'a BVH that does not parse: exit 1')
    check((bad + ':17') in p.stderr, 'the error names the file and line: ' + p.stderr.strip())
    check(not os.path.exists(page), 'no page written')
    p = run([args.nmd, 'view', good, bad, '--out', page])
    check(p.returncode == 1 and (bad + ':17') in p.stderr and not os.path.exists(page),
          'the same for a list of files')
    # --index: every pair checked before any page is written.
    out_dir = os.path.join(args.work, 'pairs')
    shutil.rmtree(out_dir, ignore_errors=True)
    os.makedirs(out_dir)
    shutil.copy(good, os.path.join(out_dir, 'r1.bvh'))
    shutil.copy(bad, os.path.join(out_dir, 'r2.bvh'))
    csv = os.path.join(args.work, 'pairs.csv')
    open(csv, 'w').write('content,style,out\ngood.bvh,good.bvh,r1.bvh\ngood.bvh,good.bvh,r2.bvh\n')
    p = run([args.nmd, 'view', '--index', csv, '--out-dir', out_dir])
    check(p.returncode == 1 and 'r2.bvh:17' in p.stderr, '--index refuses the bad result: ' + p.stderr.strip())
    check(sorted(os.listdir(out_dir)) == ['r1.bvh', 'r2.bvh'], 'no page written by --index')
    p = run([args.nmd, 'view', '--content', good])
    check(p.returncode == 2, 'no --out: usage error, exit 2')
    p = run([args.nmd, 'view', '--out', page])
    check(p.returncode == 2 and not os.path.exists(page), 'no clips: usage error, exit 2')
    print('PASS')
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('mode', choices=['browser', 'refuse'])
    ap.add_argument('--nmd', required=True)
    ap.add_argument('--repo', required=True)
    ap.add_argument('--work', required=True)
    a = ap.parse_args()
    return browser(a) if a.mode == 'browser' else refuse(a)


if __name__ == '__main__':
    sys.exit(main())

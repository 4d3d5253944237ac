#!/usr/bin/python3
"""ROC of the tracker's failure signal on a rendered sequence with injected failures (issue #5).

  /usr/bin/python3 scripts/failure_roc.py --deeptam build/host-release/deeptam [--model deeptam-edge]
      [--precision int8] [--out build/failure_roc] [--frames 600] [--seed 5]

1. `deeptam render` renders one handheld sequence (exact depth and poses, 30 Hz).
2. A copy gets injected failures, each at its own frames (these are the positives):
   blank  the image replaced by uniform grey;
   occlusion  a dark box over 60 % of the image;
   noise  the image replaced by uniform random noise;
   jump   12 frames dropped before the frame (a large, sudden motion).
   Depth is left as rendered, so keyframes still get depth.
   (Needs deeptam_py, built with the binary: BUILD/python, or DEEPTAM_PY_DIR.)
3. `deeptam run --tracking-only --frame-log` tracks it; every tracked frame is a sample. The score
   is 1 - quality (the hypothesis spreads of all levels, docs/tracking.md). The binary flag is
   TrackResult::failed. It also prints the AUC of each level's spread alone.
4. The script prints the ROC AUC of the score and the flag's true- and false-positive rates
   (AUC: Mann-Whitney, ties counted half), and writes roc.json.
"""
import argparse
import json
import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np


def write_png_rgb8(path, img):
    h, w, _ = img.shape
    raw = b''.join(b'\x00' + img[y].tobytes() for y in range(h))

    def chunk(t, b):
        return struct.pack('>I', len(b)) + t + b + struct.pack('>I', zlib.crc32(t + b) & 0xffffffff)
    png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0))
    png += chunk(b'IDAT', zlib.compress(raw, 6)) + chunk(b'IEND', b'')
    open(path, 'wb').write(png)


def auc(pos, neg):
    pos, neg = np.asarray(pos, float), np.asarray(neg, float)
    if len(pos) == 0 or len(neg) == 0:
        return float('nan')
    greater = (pos[:, None] > neg[None, :]).sum()
    ties = (pos[:, None] == neg[None, :]).sum()
    return float((greater + 0.5 * ties) / (len(pos) * len(neg)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--deeptam', default='build/host-release/deeptam')
    ap.add_argument('--model', default='deeptam-edge')
    ap.add_argument('--precision', default='int8')
    ap.add_argument('--out', default='build/failure_roc')
    ap.add_argument('--frames', type=int, default=600)
    ap.add_argument('--seed', type=int, default=5)
    a = ap.parse_args()
    if not os.path.exists(a.deeptam):
        sys.exit('failure_roc: no deeptam binary at %s (build deeptam_cli, or give --deeptam)' % a.deeptam)
    # The project's PNG decoder: deeptam_py, built beside the binary (BUILD/python) with it.
    sys.path.insert(0, os.environ.get('DEEPTAM_PY_DIR') or os.path.join(os.path.dirname(a.deeptam), 'python'))
    import deeptam_py  # noqa: E402
    os.makedirs(a.out, exist_ok=True)
    src = os.path.join(a.out, 'render')
    if not os.path.exists(os.path.join(src, 'scene_0000', 'groundtruth.txt')):
        subprocess.run([a.deeptam, 'render', '--out', src, '--scenes', '1', '--frames', str(a.frames),
                        '--size', '320x240', '--seed', str(a.seed), '--fps', '30', '--trajectory', 'handheld',
                        '--png-level', '1', '--quiet'], check=True, stdout=subprocess.DEVNULL)
    scene = os.path.join(src, 'scene_0000')
    seq = os.path.join(a.out, 'injected')
    shutil.rmtree(seq, ignore_errors=True)
    shutil.copytree(scene, seq)
    assoc = [l.split() for l in open(os.path.join(scene, 'associations.txt')) if l.strip() and l[0] != '#']
    rng = np.random.default_rng(a.seed)
    # One injection every 20 frames from frame 20, cycling through the kinds; frames 0-19 bootstrap.
    kinds = ['blank', 'occlusion', 'noise', 'jump']
    inject, dropped = {}, set()
    for n, f in enumerate(range(20, len(assoc) - 5, 20)):
        k = kinds[n % len(kinds)]
        inject[f] = k
        if k == 'jump':
            dropped.update(range(f - 12, f))
    for f, k in inject.items():
        if k == 'jump':
            continue
        path = os.path.join(seq, assoc[f][1])
        img = np.array(deeptam_py.read_png_rgb8(path), dtype=np.uint8)
        if k == 'blank':
            img[:] = 128
        elif k == 'occlusion':
            h, w, _ = img.shape
            y0, x0 = int(rng.integers(0, h // 5)), int(rng.integers(0, w // 5))
            img[y0:y0 + int(0.775 * h), x0:x0 + int(0.775 * w)] = 20
        else:
            img[:] = rng.integers(0, 256, img.shape, dtype=np.uint8)
        write_png_rgb8(path, img)
    # Dropped frames: remove them from the index files (rgb.txt, depth.txt, associations.txt).
    for name in ('associations.txt', 'rgb.txt', 'depth.txt'):
        p = os.path.join(seq, name)
        if not os.path.exists(p):
            continue
        lines = open(p).read().splitlines()
        data_rows = [i for i, l in enumerate(lines) if l.strip() and l[0] != '#']
        keep = [l for i, l in enumerate(lines) if i not in {data_rows[d] for d in dropped}]
        open(p, 'w').write('\n'.join(keep) + '\n')
    kept = [f for f in range(len(assoc)) if f not in dropped]    # original frame of each output frame
    run = os.path.join(a.out, 'run')
    log = os.path.join(a.out, 'frames.csv')
    subprocess.run([a.deeptam, 'run', '--tracking-only', '--sequence', seq, '--model', a.model,
                    '--precision', a.precision, '--out', run, '--frame-log', log, '--quiet'], check=True)
    rows = [l.split(',') for l in open(log).read().splitlines()[1:]]
    pos, neg, flag_pos, flag_neg = [], [], [], []
    level_pos, level_neg = [], []  # per frame: each level's normalized spread sigma_t/0.01 + sigma_r/0.01
    per_kind = {k: [] for k in kinds}
    for r in rows:
        idx, tracked, failed, quality = int(r[0]), int(r[2]), int(r[4]), float(r[6])
        if not tracked:
            continue
        original = kept[idx]
        score = 1.0 - quality
        spreads = [(float(r[c]) + float(r[c + 1])) / 0.01 for c in range(11, len(r), 2)]
        (level_pos if original in inject else level_neg).append(spreads)
        if original in inject:
            pos.append(score)
            flag_pos.append(failed)
            per_kind[inject[original]].append(score)
        else:
            neg.append(score)
            flag_neg.append(failed)
    res = dict(model=a.model, precision=a.precision, frames=len(rows), positives=len(pos), negatives=len(neg),
               auc=auc(pos, neg), flag_tpr=float(np.mean(flag_pos)) if flag_pos else None,
               flag_fpr=float(np.mean(flag_neg)) if flag_neg else None,
               auc_per_kind={k: auc(v, neg) for k, v in per_kind.items()})
    # What each level's spread alone would give (levels the model lacks log 0 and score 0.5).
    res['auc_per_level'] = [auc([p[l] for p in level_pos], [n[l] for n in level_neg])
                            for l in range(len(level_pos[0]))] if level_pos and level_neg else []
    json.dump(res, open(os.path.join(a.out, 'roc.json'), 'w'), indent=1)
    print('failure signal on %d tracked frames (%d injected failures, %d normal), %s %s:' % (
        len(pos) + len(neg), len(pos), len(neg), a.model, a.precision))
    print('  ROC AUC of 1 - quality: %.3f   (%s)' % (res['auc'], ', '.join(
        '%s %.3f' % kv for kv in res['auc_per_kind'].items())))
    print('  each level\'s spread alone: %s' % ', '.join(
        'level %d %.3f' % (l + 1, v) for l, v in enumerate(res['auc_per_level'])))
    print('  failure flag: true-positive rate %.3f, false-positive rate %.3f' % (res['flag_tpr'], res['flag_fpr']))


if __name__ == '__main__':
    main()

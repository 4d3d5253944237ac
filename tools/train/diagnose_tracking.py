#!/usr/bin/python3
"""Where the tracking drift comes from (docs/training.md, session 6).

  diagnose_tracking.py traj --gt SEQ/groundtruth.txt --est OUT/trajectory.txt
      RPE drift (1 s, m/s) of the estimate, of estimated rotations with true positions and of true
      rotations with estimated positions; per camera axis, the least-squares slope and correlation
      of the estimated frame-to-frame translation against the true one, and the error RMS.
  diagnose_tracking.py pairs --level L --npz WEIGHTS.npz [--width 0.5] [--pairs 128]
      Pair errors of one level alone (fixed pairs, guesses from the level's training noise) on
      7-Scenes 0-399 (training), 400-499 (selection) and the synthetic cache.
      Needs deeptam_py (DEEPTAM_PY_DIR).
  diagnose_tracking.py response --level L --npz WEIGHTS.npz [--width 0.5] [--pairs 96]
      How much of the residual motion one level recovers, on 7-Scenes 400-499 with guesses at
      0.0001, 0.1, 0.3 and 1 times the level's training noise: per component the least-squares
      slope of the predicted increment against the true one (1 = all of it, 0 = none), the mean
      predicted translation (its bias) and the RMS of the predicted and remaining translation.
      At 0.0001 the truth is the guess, so the prediction is the level's own noise.
"""
import argparse
import json

import numpy as np

import train_tracking as tt


def quat_to_matrix(q):
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_tum(path):
    """{timestamp (rounded to 0.1 ms): camera-to-world 4x4}."""
    poses = {}
    for line in open(path):
        if line.startswith('#') or not line.strip():
            continue
        v = [float(f) for f in line.split()]
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = quat_to_matrix(v[4:8]), v[1:4]
        poses[round(v[0], 4)] = M
    return poses


def traj(a):
    gt, est = read_tum(a.gt), read_tum(a.est)
    stamps = sorted(t for t in est if t in gt)
    P, Q = [est[t] for t in stamps], [gt[t] for t in stamps]

    def mixed(rot_from, pos_from):
        out = []
        for A, B in zip(rot_from, pos_from):
            M = np.eye(4)
            M[:3, :3], M[:3, 3] = A[:3, :3], B[:3, 3]
            out.append(M)
        return out

    def drift(c2w, c2w_gt):  # rpe_drift takes world-to-camera poses
        return tt.rpe_drift([np.linalg.inv(M) for M in c2w], [np.linalg.inv(M) for M in c2w_gt])
    print('%d frames: drift %.4f m/s; estimated rotations + true positions %.4f; true rotations + '
          'estimated positions %.4f' % (len(stamps), drift(P, Q), drift(mixed(P, Q), Q), drift(mixed(Q, P), Q)))
    est_t = np.array([(np.linalg.inv(P[i + 1]) @ P[i])[:3, 3] for i in range(len(P) - 1)])
    true_t = np.array([(np.linalg.inv(Q[i + 1]) @ Q[i])[:3, 3] for i in range(len(Q) - 1)])
    for axis, name in enumerate('xyz'):
        e, t = est_t[:, axis], true_t[:, axis]
        print('  %s: slope est/true %.3f, correlation %.3f, error RMS %.1f mm, true motion RMS %.1f mm' % (
            name, np.dot(e, t) / np.dot(t, t), np.corrcoef(e, t)[0, 1],
            1000 * np.sqrt(np.mean((e - t) ** 2)), 1000 * np.sqrt(np.mean(t ** 2))))


class Opts:
    channels_last, bf16 = 1, 0


def load_level(a):
    import torch
    import tracking_data as td
    torch.set_num_threads(1)
    model = tt.TrackingLevel(a.level, a.width)
    tt.load_npz(model, a.npz, allow_unknown=True)
    return td, td.import_deeptam_py(), model.to(memory_format=torch.channels_last)


def pairs(a):
    td, dp, model = load_level(a)
    stores = {}
    for split in ('train', 'select'):
        data = td.load_7scenes(split, dp=dp, cache_dir=td.DEFAULT_CACHE)
        stores['7-Scenes ' + split] = td.seven_scenes_store(a.level, split, td.DEFAULT_CACHE, dp=dp, data=data)
    stores['synthetic'] = td.synthetic_store(a.level, td.DEFAULT_CACHE)
    for name, store in stores.items():
        r = tt.evaluate_pairs(model, tt.make_val_set(dp, a.level, store, n=a.pairs), Opts)
        print('level %d %-16s %s' % (a.level, name, json.dumps({k: round(v, 4) for k, v in r.items()})))


def translation_rms_mm(x):
    return 1e3 * np.sqrt(np.mean(x[:, 3:] ** 2))


def response(a):
    import torch
    td, dp, model = load_level(a)
    model.eval()
    store = td.seven_scenes_store(a.level, 'select', td.DEFAULT_CACHE, dp=dp)
    print('level %d: slope of predicted vs true increment (rx ry rz | tx ty tz), bias and RMS in mm' % a.level)
    for scale in (1e-4, 0.1, 0.3, 1.0):
        noise = dict(td.GUESS_NOISE[a.level], scale_min=scale, scale_max=scale)
        val = tt.make_val_set(dp, a.level, store, n=a.pairs, noise=noise)
        with torch.no_grad():
            pred = tt.forward(model, tt.to_torch(val, Opts.channels_last), Opts)['predict_motion'].numpy()
        true = val['target']
        # no slope where the truth is the guess (nothing to recover)
        slope = ['%5.2f' % v for v in (pred * true).sum(0) / (true * true).sum(0)] if scale > 1e-3 else ['  -  '] * 6
        print('  level %d, guess %6.4f x noise: slope %s | %s  bias t %s  true t %5.2f  predicted t %5.2f  left t %5.2f' % (
            a.level, scale, ' '.join(slope[:3]), ' '.join(slope[3:]),
            ' '.join('%5.2f' % v for v in 1e3 * pred[:, 3:].mean(0)), translation_rms_mm(true), translation_rms_mm(pred),
            translation_rms_mm(pred - true)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='cmd', required=True)
    t = sub.add_parser('traj', help='drift decomposition of a tracked trajectory')
    t.add_argument('--gt', required=True)
    t.add_argument('--est', required=True)
    for name, help_text, default_pairs in (('pairs', 'pair errors of one level per split', 128),
                                           ('response', 'share of the residual motion one level recovers', 96)):
        p = sub.add_parser(name, help=help_text)
        p.add_argument('--level', type=int, required=True, choices=(1, 2, 3))
        p.add_argument('--npz', required=True)
        p.add_argument('--width', type=float, default=0.5)
        p.add_argument('--pairs', type=int, default=default_pairs)
    a = ap.parse_args()
    {'traj': traj, 'pairs': pairs, 'response': response}[a.cmd](a)


if __name__ == '__main__':
    main()

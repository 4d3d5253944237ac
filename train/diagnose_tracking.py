"""Where the tracking drift comes from (docs/training.md, session 6).

  /usr/bin/python3 -m train.diagnose_tracking traj --gt SEQ/groundtruth.txt --est OUT/trajectory.txt
      RPE drift (1 s, m/s) of the estimate, of estimated rotations with true positions and of true
      rotations with estimated positions; per camera axis, the least-squares slope and correlation
      of the estimated frame-to-frame translation against the true one, and the error RMS.
  /usr/bin/python3 -m train.diagnose_tracking pairs --level L --npz WEIGHTS.npz [--width 0.5] [--pairs 128]
      Pair errors of one level alone (fixed pairs, guesses from the level's training noise) on
      7-Scenes 0-399 (training), 400-499 (selection) and the synthetic cache.
      Needs deeptam_py (DEEPTAM_PY_DIR).
  /usr/bin/python3 -m train.diagnose_tracking response --level L --npz WEIGHTS.npz [--width 0.5] [--pairs 96]
      How much of the residual motion one level recovers, on 7-Scenes 400-499 with guesses at
      0.0001, 0.1, 0.3 and 1 times the level's training noise: per component the least-squares
      slope of the predicted increment against the true one (1 = all of it, 0 = none), the mean
      predicted translation (its bias) and the RMS of the predicted and remaining translation.
      At 0.0001 the truth is the guess, so the prediction is the level's own noise.
  /usr/bin/python3 -m train.diagnose_tracking fit --level L --npz WEIGHTS.npz [--pairs 256] [--online] [--steps 400]
      Can the motion block learn from the flow block's features? The flow block is frozen and only
      the motion block is trained (motion loss, Adam), starting from WEIGHTS, on --pairs fixed
      samples of 7-Scenes frames 0-299 (memorisation) or, with --online, on fresh samples every
      step. Every --every steps: translation error, rotation error and per-axis translation slope
      on the training samples and on 128 held-out samples of frames 320-399. Writes no file.
"""
import argparse
import json

import numpy as np

from . import train_tracking as tt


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
    from . import tracking_data as td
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


def fit(a):
    import torch
    td, dp, model = load_level(a)
    torch.set_num_threads(2)
    model.eval()                                     # no dropout or batch norm: eval == train here
    data = td.load_7scenes('train', dp=dp, cache_dir=td.DEFAULT_CACHE)
    store = td.seven_scenes_store(a.level, 'train', td.DEFAULT_CACHE, dp=dp, data=data)
    k, rng = td.canonical_intrinsics(dp), np.random.default_rng(a.seed)
    noise = dict(td.GUESS_NOISE[a.level], scale_max=1.0)

    def draw(n, lo, hi):
        inside = [p for p in store.pairs if lo <= p[1] < hi and lo <= p[2] < hi]
        picks = [inside[i] for i in rng.integers(len(inside), size=n)]
        return td.collate([td.make_sample(dp, store, int(q), int(i), int(j), rng, noise, k) for q, i, j in picks])

    def features(batch):                             # frozen flow block -> (concat0, depth_input, target)
        b = tt.to_torch(batch, Opts.channels_last)
        with torch.no_grad():
            c0 = torch.cat([model(b['flow_input'][s:s + 16], b['depth_input'][s:s + 16], with_aux=False)['concat0']
                            for s in range(0, len(b['target']), 16)])
        return c0, b['depth_input'], b['target']

    def motion(c0, dep):                             # the motion block of TrackingLevel.forward
        m = model
        x = torch.cat([m.motion_conv2_a(m.motion_conv1_a(c0)), m.motion_conv2_b(m.motion_conv1_b(dep))], 1)
        fc1 = m.motion_fc1(m.motion_conv5(m.motion_conv4(m.motion_conv3(x))))
        o = m.motion_predict(m.motion_conv7(m.motion_conv6(fc1.reshape(len(fc1), m.values_per_hypothesis, 64, 1))))
        return 0.1 * o.reshape(len(fc1), 6, 64).mean(2)

    def report(name, c0, dep, y):
        with torch.no_grad():
            p = torch.cat([motion(c0[s:s + 32], dep[s:s + 32]) for s in range(0, len(y), 32)]).numpy()
        y = y.numpy()
        slope = (p[:, 3:] * y[:, 3:]).sum(0) / (y[:, 3:] ** 2).sum(0)
        return '%s t %.5f (guess %.5f) r %.5f slope t %s' % (
            name, np.linalg.norm(p[:, 3:] - y[:, 3:], axis=1).mean(), np.linalg.norm(y[:, 3:], axis=1).mean(),
            np.linalg.norm(p[:, :3] - y[:, :3], axis=1).mean(), ' '.join('%.2f' % v for v in slope))

    fixed, held = features(draw(a.pairs, 0, 300)), features(draw(128, 320, 400))
    params = [p for n, p in model.named_parameters() if n.startswith('motion_')]
    opt = torch.optim.Adam(params, lr=a.lr)
    for step in range(a.steps + 1):
        if step % a.every == 0:
            print('step %4d samples %6d | %s | %s' % (step, step * a.batch, report('train', *fixed),
                                                      report('held-out', *held)), flush=True)
        if step == a.steps:
            break
        if a.online:
            c0, dep, y = features(draw(a.batch, 0, 300))
        else:
            idx = torch.from_numpy(rng.integers(a.pairs, size=a.batch))
            c0, dep, y = fixed[0][idx], fixed[1][idx], fixed[2][idx]
        p = motion(c0, dep)
        loss = (torch.linalg.norm(p[:, :3] - y[:, :3], dim=1) + torch.linalg.norm(p[:, 3:] - y[:, 3:], dim=1)).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='cmd', required=True)
    t = sub.add_parser('traj', help='drift decomposition of a tracked trajectory')
    t.add_argument('--gt', required=True)
    t.add_argument('--est', required=True)
    for name, help_text, default_pairs in (('pairs', 'pair errors of one level per split', 128),
                                           ('response', 'share of the residual motion one level recovers', 96),
                                           ('fit', 'train the motion block alone on frozen flow features', 256)):
        p = sub.add_parser(name, help=help_text)
        p.add_argument('--level', type=int, required=True, choices=(1, 2, 3))
        p.add_argument('--npz', required=True)
        p.add_argument('--width', type=float, default=0.5)
        p.add_argument('--pairs', type=int, default=default_pairs)
    p.add_argument('--online', action='store_true', help='fresh samples every step instead of --pairs fixed ones')
    p.add_argument('--steps', type=int, default=400)
    p.add_argument('--batch', type=int, default=32)
    p.add_argument('--lr', type=float, default=5e-4)
    p.add_argument('--every', type=int, default=50)
    p.add_argument('--seed', type=int, default=5)
    a = ap.parse_args()
    {'traj': traj, 'pairs': pairs, 'response': response, 'fit': fit}[a.cmd](a)


if __name__ == '__main__':
    main()

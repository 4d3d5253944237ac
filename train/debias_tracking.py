"""Zero-residual bias calibration of one tracking level (docs/training.md, session 8).

  /usr/bin/python3 -m train.debias_tracking --level L --npz IN.npz --out OUT.npz [--width 0.5] [--pairs 1024]
      [--data 7scenes|mix] [--cache train_runs/cache_mix] [--real-fraction 0.25]

When the guess equals the truth, a level should predict no motion. The trained levels do not: they
predict a constant offset (level 1: about 1.3 mm forward). In the tracker each frame starts from
the last estimate, so that offset is added again on every pass. With the offset, a second pass per
frame made the drift worse (docs/training.md, session 6); without it, a second pass helps.

This script measures the mean predicted increment at zero residual. With `--data 7scenes` (the
session-8 calibration) on 7-Scenes frames 0-399 only (the training split), on the trainer's fixed
validation pairs (i, j = i+1..10). With `--data mix` on the whole training mix, as the batches draw
it: a share `--real-fraction` of the pairs from 7-Scenes 0-399, the rest from the synthetic cache
`--cache` (every depth-sensor model and motion profile it holds, still included), each pair in
both directions, so no one domain or direction of motion sets the correction (issue #20, scope 4).
The guesses are 1e-4 of the level's training noise. It then subtracts that mean from motion_predict's bias. The
increment is 0.1 x the mean over the 64 hypotheses of motion_predict, a 1x1 convolution without
activation, so the bias shifts the increment exactly. It writes OUT.npz (fp16, like the trainer's
exports) and OUT.json (the offset removed, and the one left after fp16 rounding, measured again).
Needs deeptam_py (DEEPTAM_PY_DIR).
"""
import argparse
import os

import numpy as np
import torch

from . import tracking_data as td
from . import train_tracking as tt
from .deeptam_nets import MOTION_SCALE  # increment = MOTION_SCALE * mean_j motion_predict (5.4)


class Opts:
    channels_last, bf16 = 1, 0


def mean_offset(model, val):
    """Mean of (predicted increment - true increment) over the samples."""
    with torch.no_grad():
        pred = np.concatenate([
            tt.forward(model, tt.to_torch({k: v[s:s + 32] for k, v in val.items()}, Opts.channels_last),
                       Opts)['predict_motion'].numpy() for s in range(0, len(val['target']), 32)])
    return (pred - val['target']).mean(0).astype(np.float64)


def mix_pairs(dp, level, real, synth, n_real, n_synth, noise, seed=1234):
    """n_real 7-Scenes and n_synth synthetic samples: half as many pairs, each in both directions."""
    rng = np.random.default_rng(seed)
    k = td.canonical_intrinsics(dp)
    samples = []
    for store, n in ((real, n_real), (synth, n_synth)):
        for _ in range(n // 2):
            q, i, j = (int(v) for v in store.pairs[rng.integers(len(store.pairs))])
            for a, b in ((i, j), (j, i)):
                samples.append(td.make_sample(dp, store, q, a, b, rng, noise, k))
    return td.collate(samples)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--level', type=int, required=True, choices=(1, 2, 3))
    ap.add_argument('--npz', required=True, help='trained weights (TF names, fp16 or fp32)')
    ap.add_argument('--out', required=True, help='output .npz (fp16); OUT.json beside it')
    ap.add_argument('--width', type=float, default=0.5)
    ap.add_argument('--pairs', type=int, default=1024)
    ap.add_argument('--data', choices=('7scenes', 'mix'), default='7scenes',
                    help='where the offset is measured (see above)')
    ap.add_argument('--cache', default=os.path.join(td.ROOT, 'train_runs', 'cache_mix'),
                    help='synthetic cache of --data mix (tracking_data --cache)')
    ap.add_argument('--real-fraction', type=float, default=0.25, help='7-Scenes share of --data mix')
    a = ap.parse_args()
    torch.set_num_threads(2)
    dp = td.import_deeptam_py()
    model = tt.TrackingLevel(a.level, a.width)
    tt.load_npz(model, a.npz, allow_unknown=True)
    model = model.to(memory_format=torch.channels_last).eval()
    store = td.seven_scenes_store(a.level, 'train', td.DEFAULT_CACHE, dp=dp)
    noise = dict(td.GUESS_NOISE[a.level], scale_min=1e-4, scale_max=1e-4)
    if a.data == '7scenes':
        val = tt.make_val_set(dp, a.level, store, n=a.pairs, noise=noise)
        where = '7-Scenes 0-399'
    else:
        n_real = int(round(a.pairs * a.real_fraction))
        val = mix_pairs(dp, a.level, store, td.synthetic_store(a.level, a.cache), n_real, a.pairs - n_real, noise)
        where = 'the training mix: %d 7-Scenes 0-399 and %d synthetic pairs of %s, both directions' % (
            n_real, a.pairs - n_real, os.path.relpath(a.cache, td.ROOT))
    offset = mean_offset(model, val)
    with torch.no_grad():
        model.motion_predict.bias -= torch.as_tensor(offset / MOTION_SCALE, dtype=torch.float32)
        for p in model.parameters():      # measure what the fp16 export will hold
            p.copy_(p.half().float())
    left = mean_offset(model, val)
    fmt = lambda v: 'r %s mrad, t %s mm' % (np.round(1e3 * v[:3], 3), np.round(1e3 * v[3:], 3))
    print('level %d offset at zero residual (%s): %s' % (a.level, where, fmt(offset)))
    print('level %d after the correction (fp16 weights): %s' % (a.level, fmt(left)))
    tt.export_fp16(model, a.out, dict(level=a.level, width=a.width, source=os.path.relpath(a.npz, td.ROOT),
                                      pairs=a.pairs, data=where, offset_removed=offset.tolist(), offset_left=left.tolist()))
    print('wrote %s' % a.out)


if __name__ == '__main__':
    main()

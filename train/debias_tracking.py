"""Zero-residual bias calibration of one tracking level (docs/training.md, session 8).

  /usr/bin/python3 -m train.debias_tracking --level L --npz IN.npz --out OUT.npz [--width 0.5] [--pairs 1024]

When the guess equals the truth, a level should predict no motion. The trained levels do not: they
predict a constant offset (level 1: about 1.3 mm forward). In the tracker each frame starts from
the last estimate, so that offset is added again on every pass. With the offset, a second pass per
frame made the drift worse (docs/training.md, session 6); without it, a second pass helps.

This script measures the mean predicted increment at zero residual on 7-Scenes frames 0-399 (the
training split). The guesses are 1e-4 of the level's training noise, on the trainer's fixed
validation pairs (i, j = i+1..10). It then subtracts that mean from motion_predict's bias. The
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--level', type=int, required=True, choices=(1, 2, 3))
    ap.add_argument('--npz', required=True, help='trained weights (TF names, fp16 or fp32)')
    ap.add_argument('--out', required=True, help='output .npz (fp16); OUT.json beside it')
    ap.add_argument('--width', type=float, default=0.5)
    ap.add_argument('--pairs', type=int, default=1024)
    a = ap.parse_args()
    torch.set_num_threads(2)
    dp = td.import_deeptam_py()
    model = tt.TrackingLevel(a.level, a.width)
    tt.load_npz(model, a.npz, allow_unknown=True)
    model = model.to(memory_format=torch.channels_last).eval()
    store = td.seven_scenes_store(a.level, 'train', td.DEFAULT_CACHE, dp=dp)
    noise = dict(td.GUESS_NOISE[a.level], scale_min=1e-4, scale_max=1e-4)
    val = tt.make_val_set(dp, a.level, store, n=a.pairs, noise=noise)
    offset = mean_offset(model, val)
    with torch.no_grad():
        model.motion_predict.bias -= torch.as_tensor(offset / MOTION_SCALE, dtype=torch.float32)
        for p in model.parameters():      # measure what the fp16 export will hold
            p.copy_(p.half().float())
    left = mean_offset(model, val)
    fmt = lambda v: 'r %s mrad, t %s mm' % (np.round(1e3 * v[:3], 3), np.round(1e3 * v[3:], 3))
    print('level %d offset at zero residual (7-Scenes 0-399, %d pairs): %s' % (a.level, a.pairs, fmt(offset)))
    print('level %d after the correction (fp16 weights): %s' % (a.level, fmt(left)))
    tt.export_fp16(model, a.out, dict(level=a.level, width=a.width, source=os.path.relpath(a.npz, td.ROOT),
                                      pairs=a.pairs, offset_removed=offset.tolist(), offset_left=left.tolist()))
    print('wrote %s' % a.out)


if __name__ == '__main__':
    main()

"""Tracking calibration samples for `deeptam quantize --model FILE.dtq --calib FILE.npz` from the
selection split (7-Scenes redkitchen 400-499 only; never 500-599): the level's two inputs
(flow_input, depth_input) for pairs i, j = i+1..10 with the level's guess noise, exactly what
tracking_data.make_sample gives the trainer.

  /usr/bin/python3 -m train.export_calibration --level 1 --out calib_tracking1.npz

Used where the pipeline calibration (`deeptam quantize --model-dir`, which runs all three tracking
levels) does not apply: a coarse model with fewer than three levels.
"""
import argparse

import numpy as np

from . import tracking_data as td
from . import train_tracking as tt


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--level', type=int, choices=(1, 2, 3), required=True)
    ap.add_argument('--samples', type=int, default=64)
    ap.add_argument('--seed', type=int, default=4321)
    ap.add_argument('--cache', default=td.DEFAULT_CACHE)
    ap.add_argument('--out', required=True)
    a = ap.parse_args()
    dp = td.import_deeptam_py()
    data = td.load_7scenes('select', dp=dp, cache_dir=a.cache)   # asserts 400-499
    store = td.seven_scenes_store(a.level, 'select', a.cache, dp=dp, data=data)
    # The same pairs and guesses as the trainer's validation set (with this seed).
    b = tt.make_val_set(dp, a.level, store, n=a.samples, seed=a.seed)
    fi, di = b['flow_input'], b['depth_input']
    np.savez(a.out, flow_input=fi.astype(np.float32), depth_input=di.astype(np.float32))
    print('%s: %d tracking%d samples, flow_input %s' % (a.out, a.samples, a.level, fi.shape))


if __name__ == '__main__':
    main()

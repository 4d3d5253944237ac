#!/usr/bin/env python3
"""Independent numpy implementation of the TUM RGB-D benchmark trajectory metrics.

Follows evaluate_ate.py / evaluate_rpe.py / associate.py (Sturm et al. 2012) as described in
docs/datasets.md: ATE after Horn alignment (no scale) of positions associated with
|t_gt - t_est| < max_difference, and RPE with --fixed_delta for a 1-frame delta and a 1-second
delta (all pairs, no random subsampling). Prints `key value` lines for
tests/cli/eval_traj_test.cc.

usage: eval_traj_reference.py GT EST [max_difference] [delta_s]
"""
import sys

import numpy as np


def read(path):
    out = {}
    for raw in open(path):
        line = raw.replace(",", " ").replace("\t", " ").strip()
        if not line or line.startswith("#"):
            continue
        v = [float(x) for x in line.split()]
        assert len(v) == 8, line
        out[v[0]] = v[1:]
    return out


def associate(first, second, max_difference):
    a_keys = list(first.keys())
    b_keys = list(second.keys())
    cand = [(abs(a - b), a, b) for a in a_keys for b in b_keys if abs(a - b) < max_difference]
    cand.sort()
    used_a, used_b, matches = set(), set(), []
    for _, a, b in cand:
        if a in used_a or b in used_b:
            continue
        used_a.add(a)
        used_b.add(b)
        matches.append((a, b))
    matches.sort()
    return matches


def pose_matrix(v):
    t = np.array(v[0:3])
    x, y, z, w = np.array(v[3:7]) / np.linalg.norm(v[3:7])
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    return m


def closest(stamps, t):
    # evaluate_rpe.py find_closest_index
    beginning, end = 0, len(stamps)
    difference = abs(stamps[0] - t)
    best = 0
    while beginning < end:
        middle = int((end + beginning) / 2)
        if abs(stamps[middle] - t) < difference:
            difference = abs(stamps[middle] - t)
            best = middle
        if t == stamps[middle]:
            return middle
        elif stamps[middle] > t:
            end = middle
        else:
            beginning = middle + 1
    return best


def stats(prefix, e):
    e = np.asarray(e, dtype=np.float64)
    print(prefix + "count", len(e))
    if len(e) == 0:
        return
    print(prefix + "rmse", repr(float(np.sqrt(np.dot(e, e) / len(e)))))
    print(prefix + "mean", repr(float(np.mean(e))))
    print(prefix + "median", repr(float(np.median(e))))
    print(prefix + "std", repr(float(np.std(e))))
    print(prefix + "min", repr(float(np.min(e))))
    print(prefix + "max", repr(float(np.max(e))))


def rpe(gt, est, index, delta, prefix):
    se = sorted(est.keys())
    sg = sorted(gt.keys())
    gt_max = 2 * np.median(np.diff(sg))
    te, re = [], []
    for i in range(len(se)):
        j = closest(index, index[i] + delta)
        if j == len(se) - 1:
            continue
        g0 = sg[closest(sg, se[i])]
        g1 = sg[closest(sg, se[j])]
        if abs(g0 - se[i]) > gt_max or abs(g1 - se[j]) > gt_max:
            continue
        p0, p1 = pose_matrix(est[se[i]]), pose_matrix(est[se[j]])
        q0, q1 = pose_matrix(gt[g0]), pose_matrix(gt[g1])
        e = np.linalg.inv(np.linalg.inv(p1) @ p0) @ (np.linalg.inv(q1) @ q0)
        te.append(np.linalg.norm(e[:3, 3]))
        re.append(np.degrees(np.arccos(min(1.0, max(-1.0, (np.trace(e[:3, :3]) - 1) / 2)))))
    stats(prefix + "trans_", te)
    stats(prefix + "rot_", re)
    return te


def main():
    gt, est = read(sys.argv[1]), read(sys.argv[2])
    max_difference = float(sys.argv[3]) if len(sys.argv) > 3 else 0.02
    delta = float(sys.argv[4]) if len(sys.argv) > 4 else 1.0
    m = associate(gt, est, max_difference)
    data = np.array([gt[a][0:3] for a, b in m]).T     # gt, 3xN
    model = np.array([est[b][0:3] for a, b in m]).T   # est, 3xN
    mc = model - model.mean(1, keepdims=True)
    dc = data - data.mean(1, keepdims=True)
    w = mc @ dc.T
    u, _, vh = np.linalg.svd(w.T)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vh) < 0:
        s[2, 2] = -1
    rot = u @ s @ vh
    trans = data.mean(1, keepdims=True) - rot @ model.mean(1, keepdims=True)
    err = np.sqrt(np.sum((rot @ model + trans - data) ** 2, 0))
    stats("ate_", err)
    se = sorted(est.keys())
    rpe(gt, est, list(range(len(se))), 1, "rpe1f_")
    te = rpe(gt, est, se, delta, "rpe1s_")
    if te:
        print("drift", repr(float(np.sqrt(np.dot(te, te) / len(te)) / delta)))


if __name__ == "__main__":
    main()

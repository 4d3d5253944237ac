"""Train the DeepTAM mapping networks (docs/design.md 7, 9.2) on CPU, one stage at a time, in the paper's order:

  fb      fixed band (net_D_fb) on the cached fixed-band cost volumes
  nb      narrow band (net_D_iter_D_refine), FB frozen (--fb NPZ): cost volume around D_fb, output D_nb1
  refine  refinement (net_D_iter_D_refine/net_D_single_refine), FB and NB frozen (--fb, --nb): output D_nb2

  /usr/bin/python3 -m train.train_mapping --stage fb --width 1.0 --labels 32 --resolution 128x96 \
      --steps 20000 --batch 8 --out train_runs/mapping_fb_w1.0 --resume

Loss (per stage, on that stage's inverse-depth output D against the GT inverse depth, pixels with a GT only):
  w_l1 * mean |D - D_gt|  +  w_grad * sum_{h in 1,2,4} mean ||g_h[D] - g_h[D_gt]||_2      (9.2)
  g_h[D](i,j) = ((D(i+h,j) - D(i,j)) / (|D(i+h,j)| + |D(i,j)|), (D(i,j+h) - D(i,j)) / (|D(i,j+h)| + |D(i,j)|)),
  on the pixels where (i,j), (i+h,j) and (i,j+h) all have a GT. Means instead of the paper's sums (the weights are
  not given; means keep them independent of the resolution). Defaults w_l1 = w_grad = 1: both terms are O(0.05) on
  the first batches. Gradients stop at the inputs (9.2): the frozen networks run under no_grad.
The paper's third stage (NB + refine unrolled 3 times, trained jointly) is not implemented.
Optimiser: Adam, warm-up, SGDR (train_tracking.sgdr_factor), gradient-norm clip.
"""

import argparse
import csv
import json
import math
import os
import signal
import time

import numpy as np
import torch

from . import mapping_data as md
from . import tracking_data as td
from .deeptam_nets import MappingFB, MappingNB, MappingRefine, export_npz, load_npz, nb_labels
from .train_tracking import append_csv, atomic_torch_save, export_fp16, sgdr_cycle_ends, sgdr_factor

ROOT = td.ROOT
STAGES = {'fb': ('mapping_fb', MappingFB), 'nb': ('mapping_nb', MappingNB), 'refine': ('mapping_refine', MappingRefine)}


# ---------------------------------------------------------------------------------------------------------
# Losses
# ---------------------------------------------------------------------------------------------------------

def gt_mask(gt):
    return torch.isfinite(gt) & (gt > 0)


def l1_inverse_depth(pred, gt):
    m = gt_mask(gt)
    gt0 = torch.where(m, gt, torch.zeros_like(gt))
    return ((pred - gt0).abs() * m).sum() / m.sum().clamp(min=1)


def _grad_h(D, h, eps):
    c = D[:, :, :-h, :-h]
    dy = D[:, :, h:, :-h]
    dx = D[:, :, :-h, h:]
    return (dy - c) / (dy.abs() + c.abs() + eps), (dx - c) / (dx.abs() + c.abs() + eps)


def sc_inv_gradient(pred, gt, scales=(1, 2, 4), eps=1e-6):
    """Scale-invariant gradient loss of 9.2 (sum over h of the mean over the valid pixels)."""
    m = gt_mask(gt)
    gt0 = torch.where(m, gt, torch.zeros_like(gt))
    total = pred.new_zeros(())
    for h in scales:
        if h >= pred.shape[2] or h >= pred.shape[3]:
            continue
        mh = m[:, :, :-h, :-h] & m[:, :, h:, :-h] & m[:, :, :-h, h:]
        py, px = _grad_h(pred, h, eps)
        gy, gx = _grad_h(gt0, h, eps)
        e = torch.sqrt((py - gy) ** 2 + (px - gx) ** 2 + 1e-12)
        total = total + (e * mh).sum() / mh.sum().clamp(min=1)
    return total


def depth_loss(pred, gt, w_l1=1.0, w_grad=1.0):
    l1 = l1_inverse_depth(pred, gt)
    grad = sc_inv_gradient(pred, gt)
    loss = w_l1 * l1 + w_grad * grad
    return loss, dict(loss=loss.item(), l1=l1.item(), grad=grad.item())


# ---------------------------------------------------------------------------------------------------------
# Forward of one stage (frozen networks under no_grad)
# ---------------------------------------------------------------------------------------------------------

def stage_forward(stage, model, b, frozen_nb=None):
    """b: torch tensors image, cv_fb, gt (+ dprev, cv_nb). Returns the stage's inverse-depth output [B,1,h,w]."""
    if stage == 'fb':
        return model(b['image'], b['cv_fb'])['predict_depth']
    Z = nb_labels(b['dprev'], model.labels)
    if stage == 'nb':
        return model(b['image'], b['cv_nb'], Z)['predict_depth']
    with torch.no_grad():
        d1 = frozen_nb(b['image'], b['cv_nb'], Z)['predict_depth']
    return model(b['image'], d1, b['cv_nb'])['predict_depth']


def to_torch(batch):
    return {k: torch.from_numpy(v) for k, v in batch.items()}


# ---------------------------------------------------------------------------------------------------------
# Validation: the mapping pipeline of 8.2 on 7-Scenes 400-499 keyframes, GT poses
# ---------------------------------------------------------------------------------------------------------

class Validator:
    """Keyframes of the selection split with their frames; FB (and, with a frozen FB, the first narrow-band) cost
    volumes computed once. run() maps every keyframe with the networks present: FB, then `iters` x (NB [+ refine]),
    recomputing the narrow-band cost volume around the latest estimate (C++, as the mapper) from iteration 2 on."""

    def __init__(self, dp, args, size, log):
        data = td.load_7scenes('select', dp=dp, cache_dir=args.cache)
        st = td.seven_scenes_store(3, 'select', args.cache, dp=dp, data=data)
        pairs = [(int(i), int(j)) for _, i, j in st.pairs]
        self.dp, self.labels = dp, args.labels
        self.sets = md.validation_sets(data, pairs, size, max_frames=args.frames, every=args.val_every_frames)
        t0 = time.time()
        for v in self.sets:
            v['cv_fb'], _ = md.cost_volume(dp, v['key'], v['frames'], v['Rs'], v['ts'], self.labels, 'fixed')
        self.image = torch.from_numpy(md.unit_image(np.stack([v['key'] for v in self.sets])))
        self.cv_fb = torch.from_numpy(np.stack([v['cv_fb'] for v in self.sets]))
        self.cv_nb0 = None
        log('validation: %d keyframes of 7-Scenes %d-%d (frames %s...), %.0f s' % (
            len(self.sets), md.SELECT_RANGE[0], md.SELECT_RANGE[1], [v['frame'] for v in self.sets[:4]],
            time.time() - t0))

    def _cv_nb(self, D):
        cvs = [md.cost_volume(self.dp, v['key'], v['frames'], v['Rs'], v['ts'], self.labels, 'narrow',
                              base=D[n, 0].numpy())[0] for n, v in enumerate(self.sets)]
        return torch.from_numpy(np.stack(cvs))

    @torch.no_grad()
    def run(self, fb, nb=None, refine=None, iters=1, fb_frozen=True):
        outs = {}
        D = fb(self.image, self.cv_fb)['predict_depth']
        outs['fb'] = D
        if nb is not None:
            for it in range(iters):
                if it == 0 and fb_frozen:
                    if self.cv_nb0 is None:
                        self.cv_nb0 = self._cv_nb(D)
                    cv = self.cv_nb0
                else:
                    cv = self._cv_nb(D)
                d1 = nb(self.image, cv, nb_labels(D, nb.labels))['predict_depth']
                outs['nb%d' % (it + 1)] = d1
                D = d1
                if refine is not None:
                    D = refine(self.image, d1, cv)['predict_depth']
                    outs['refine%d' % (it + 1)] = D
        row = {}
        for name, pred in outs.items():
            ms = [md.depth_metrics(pred[n, 0].numpy(), v['gt']) for n, v in enumerate(self.sets)]
            for key in ('l1_rel', 'sc_inv', 'l1_inv', 'coverage'):
                vals = [m[key] for m in ms if m['n'] > 0]
                row['%s_%s' % (name, key)] = float(np.mean(vals)) if vals else float('nan')
        row['final'] = list(outs)[-1]
        return row


# ---------------------------------------------------------------------------------------------------------
# Logs
# ---------------------------------------------------------------------------------------------------------

def plot_curves(out_dir, train_csv, val_csv, final):
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except Exception:
        return

    def read(p):
        if not os.path.exists(p):
            return {}
        with open(p) as f:
            rows = list(csv.DictReader(f))
        out = {}
        for k in (rows[0].keys() if rows else []):
            try:
                out[k] = np.asarray([float(r[k]) for r in rows])
            except ValueError:
                pass
        return out
    tr, va = read(train_csv), read(val_csv)
    if not tr:
        return
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))

    def ema(x, a=0.05):
        y, s = np.empty_like(x), x[0]
        for i, v in enumerate(x):
            s = (1 - a) * s + a * v
            y[i] = s
        return y
    for key in ('loss', 'l1', 'grad'):
        ax[0].plot(tr['step'], ema(tr[key]), label=key)
    ax[0].set_yscale('log'); ax[0].set_xlabel('step'); ax[0].set_title('training losses (EMA)'); ax[0].legend()
    if va:
        for key in ('l1_rel', 'sc_inv', 'l1_inv'):
            k = '%s_%s' % (final, key)
            if k in va:
                ax[1].plot(va['step'], va[k], 'o-', label='%s %s' % (final, key))
        ax[1].set_xlabel('step'); ax[1].legend(); ax[1].set_title('validation (7-Scenes 400-499)')
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'loss.png'), dpi=80)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------------------------

def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--stage', required=True, choices=tuple(STAGES))
    ap.add_argument('--width', type=float, default=1.0)
    ap.add_argument('--labels', type=int, default=md.DEFAULT_LABELS, help='32, 16 or 8')
    ap.add_argument('--resolution', default='128x96', help='WxH, both divisible by 16')
    ap.add_argument('--frames', type=int, default=md.DEFAULT_FRAMES, help='frames per keyframe (at most)')
    ap.add_argument('--samples', type=int, default=6000, help='cached frame sets')
    ap.add_argument('--data-seed', type=int, default=1)
    ap.add_argument('--steps', type=int, required=True)
    ap.add_argument('--batch', type=int, default=8)
    ap.add_argument('--out', required=True)
    ap.add_argument('--resume', action='store_true')
    ap.add_argument('--init-from', default=None, help='.npz (TF names, fp16 or fp32) for this stage\'s network')
    ap.add_argument('--fb', default=None, help='frozen fixed-band weights (.npz), stages nb and refine')
    ap.add_argument('--nb', default=None, help='frozen narrow-band weights (.npz), stage refine')
    ap.add_argument('--lr', type=float, default=2e-4)
    ap.add_argument('--cycles', type=int, default=3)
    ap.add_argument('--warmup', type=int, default=300)
    ap.add_argument('--w-l1', type=float, default=1.0)
    ap.add_argument('--w-grad', type=float, default=1.0)
    ap.add_argument('--clip', type=float, default=10.0)
    ap.add_argument('--no-flip', action='store_true')
    ap.add_argument('--real-fraction', type=float, default=0.25)
    ap.add_argument('--min-baseline', type=float, default=0.0,
                    help='metres: frames closer to the keyframe are not drawn into frame sets (the still and '
                         'rotation-in-place sequences of a generalization cache have no baseline)')
    ap.add_argument('--cache', default=td.DEFAULT_CACHE)
    ap.add_argument('--workers', type=int, default=2, help='processes that build the cost-volume cache')
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--channels-last', type=int, default=1)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--log-every', type=int, default=50)
    ap.add_argument('--val-every', type=int, default=1000)
    ap.add_argument('--val-every-frames', type=int, default=5, help='validation keyframe spacing in 400-499')
    ap.add_argument('--val-iters', type=int, default=2, help='narrow-band iterations in the refine validation')
    ap.add_argument('--ckpt-minutes', type=float, default=5.0)
    ap.add_argument('--milestone-every', type=int, default=10000)
    ap.add_argument('--run-name', default=None, help='models/_training/<run>/ (default: basename of --out)')
    ap.add_argument('--validate-only', action='store_true')
    ap.add_argument('--bench', type=int, default=0, help='only time N training steps on one fixed batch')
    a = ap.parse_args(argv)
    if a.labels < 2:
        ap.error('--labels must be >= 2')
    try:
        a.size = md.parse_resolution(a.resolution)
    except ValueError as e:
        ap.error(str(e))
    if a.stage in ('nb', 'refine') and not a.fb:
        ap.error('--stage %s needs the frozen fixed-band weights: --fb NPZ' % a.stage)
    if a.stage == 'refine' and not a.nb:
        ap.error('--stage refine needs the frozen narrow-band weights: --nb NPZ')
    for p in (a.fb, a.nb, a.init_from):
        if p and not os.path.exists(p):
            ap.error('no such file: %s' % p)
    return a


def make_net(cls, args):
    m = cls(args.width, args.labels, args.size)
    return m.to(memory_format=torch.channels_last) if args.channels_last else m


def frozen(cls, path, args):
    m = make_net(cls, args)
    load_npz(m, path)
    m.eval()
    for p in m.parameters():
        p.requires_grad_(False)
    return m


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    run = args.run_name or os.path.basename(os.path.normpath(args.out))
    arch, cls = STAGES[args.stage]
    milestone_path = os.path.join(ROOT, 'models', '_training', run, arch + '.npz')
    ckpt_path = os.path.join(args.out, 'checkpoint.pt')
    train_csv, val_csv = os.path.join(args.out, 'train.csv'), os.path.join(args.out, 'val.csv')
    log_f = open(os.devnull if args.validate_only else os.path.join(args.out, 'train.log'), 'a')

    def log(msg):
        line = '%s %s' % (time.strftime('%H:%M:%S'), msg)
        print(line, flush=True)
        log_f.write(line + '\n')
        log_f.flush()

    dp = td.import_deeptam_py()
    torch.manual_seed(args.seed)
    model = make_net(cls, args)
    if args.init_from:
        load_npz(model, args.init_from)
        log('initialised from %s' % args.init_from)
    fb = model if args.stage == 'fb' else frozen(MappingFB, args.fb, args)
    nb = model if args.stage == 'nb' else (frozen(MappingNB, args.nb, args) if args.stage == 'refine' else None)
    refine = model if args.stage == 'refine' else None
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    step = 0
    if (args.resume or args.validate_only) and os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path)
        model.load_state_dict(ck['model'])
        opt.load_state_dict(ck['optimizer'])
        step = ck['step']
        log('resumed from %s at step %d' % (ckpt_path, step))
    elif args.resume:
        log('no checkpoint at %s: starting from scratch' % ckpt_path)
    if not args.validate_only:
        with open(os.path.join(args.out, 'args.json'), 'w') as f:
            json.dump({k: v for k, v in vars(args).items()}, f, indent=1)

    val = None if args.bench else Validator(dp, args, args.size, log)
    last_val = {'r': None}

    def validate(write=True):
        t0 = time.time()
        model.eval()
        r = dict(step=step)
        r.update(val.run(fb, nb, refine, iters=args.val_iters if args.stage == 'refine' else 1,
                         fb_frozen=args.stage != 'fb'))
        model.train()
        r['seconds'] = time.time() - t0
        if write:
            append_csv(val_csv, r)
        last_val['r'] = r
        f = r['final']
        log('validation step %d (%s): L1-rel %.4f sc-inv %.4f L1-inv %.4f coverage %.3f (%.0f s)%s' % (
            step, f, r[f + '_l1_rel'], r[f + '_sc_inv'], r[f + '_l1_inv'], r[f + '_coverage'], r['seconds'],
            '' if f == 'fb' else '; fb: L1-rel %.4f sc-inv %.4f' % (r['fb_l1_rel'], r['fb_sc_inv'])))
        return r

    if args.validate_only:
        print(json.dumps(validate(write=False)))
        return

    path = md.build_cache(args.cache, args.size, args.labels, args.frames, args.samples, args.data_seed,
                          args.real_fraction, workers=args.workers, dp=dp, log=log, min_baseline=args.min_baseline)
    tag = None
    if args.stage != 'fb':
        tag = md.build_nb_cache(path, fb, args.fb, workers=args.workers, log=log)
    cache = md.MappingCache(path, 'r', nb=tag)
    log('cache %s%s: %d samples, %d with 7-Scenes keyframes' % (
        path, '' if tag is None else ' (narrow band %s)' % tag, cache.S,
        sum(1 for s in cache.meta['samples'] if cache.meta['stores'][s[0]].startswith('7scenes'))))
    batches = md.CacheBatches(cache, args.batch, seed=args.seed + step, flip=not args.no_flip)

    def prep(b):
        t = to_torch(b)
        if args.channels_last:
            t = {k: v.contiguous(memory_format=torch.channels_last) for k, v in t.items()}
        return t

    if args.bench:
        b = prep(next(batches))
        t0 = c0 = None
        for s in range(args.bench + 1):
            if s == 1:
                t0, c0 = time.time(), time.process_time()
            loss, _ = depth_loss(stage_forward(args.stage, model, b, nb), b['gt'], args.w_l1, args.w_grad)
            opt.zero_grad()
            loss.backward()
            opt.step()
        n = args.bench * args.batch
        # CPU seconds of this process: what the step costs on an idle core (with --threads 1), whatever the load
        log('bench stage %s width %g labels %d %dx%d batch %d channels_last %d: %.4f s/sample wall, %.4f CPU s/sample'
            % (args.stage, args.width, args.labels, args.size[0], args.size[1], args.batch, args.channels_last,
               (time.time() - t0) / n, (time.process_time() - c0) / n))
        return

    def save():
        atomic_torch_save(dict(model=model.state_dict(), optimizer=opt.state_dict(), step=step,
                               args={k: v for k, v in vars(args).items()}), ckpt_path)
        export_npz(model, os.path.join(args.out, arch + '.npz'))

    def milestone(final=False):
        info = dict(step=step, stage=args.stage, arch=arch, width=args.width, labels=args.labels,
                    resolution='%dx%d' % args.size, run=run, args={k: v for k, v in vars(args).items()},
                    validation=last_val['r'])
        if final:
            info['final'] = True
        export_fp16(model, milestone_path, info)
        log('milestone fp16 export -> %s' % milestone_path)

    stop = {'flag': False}

    def on_signal(sig, frame):
        stop['flag'] = True
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    log('stage %s width %g labels %d %dx%d batch %d steps %d (from %d), params %d' % (
        args.stage, args.width, args.labels, args.size[0], args.size[1], args.batch, args.steps, step,
        sum(p.numel() for p in model.parameters())))
    if step == 0:
        validate()
    cycle_end_steps = set(sgdr_cycle_ends(args.steps, args.cycles))
    last_ckpt = time.time()
    acc, n_acc, t_log, c_log, wait = {}, 0, time.time(), time.process_time(), 0.0
    while step < args.steps and not stop['flag']:
        for g in opt.param_groups:
            g['lr'] = args.lr * sgdr_factor(step, args.steps, args.cycles, args.warmup)
        tw = time.time()
        b = prep(next(batches))
        wait += time.time() - tw
        loss, parts = depth_loss(stage_forward(args.stage, model, b, nb), b['gt'], args.w_l1, args.w_grad)
        opt.zero_grad()
        if not math.isfinite(parts['loss']):
            log('non-finite loss at step %d, batch skipped: %s' % (step, parts))
            step += 1
            continue
        loss.backward()
        if args.clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        step += 1
        for k_, v in parts.items():
            acc[k_] = acc.get(k_, 0.0) + v
        n_acc += 1
        if step % args.log_every == 0:
            dt = time.time() - t_log
            row = dict(step=step, time=time.time(), lr=opt.param_groups[0]['lr'])
            row.update({k_: v / n_acc for k_, v in acc.items()})
            row['samples_per_s'] = n_acc * args.batch / dt
            row['cpu_s_per_sample'] = (time.process_time() - c_log) / (n_acc * args.batch)
            row['data_wait'] = wait / dt
            append_csv(train_csv, row)
            log('step %d lr %.2e loss %.4f l1 %.4f grad %.4f %.2f samples/s, %.3f CPU s/sample (data %.0f%%)' % (
                step, row['lr'], row['loss'], row['l1'], row['grad'], row['samples_per_s'], row['cpu_s_per_sample'],
                100 * row['data_wait']))
            acc, n_acc, t_log, c_log, wait = {}, 0, time.time(), time.process_time(), 0.0
        if step % args.val_every == 0:
            validate()
            plot_curves(args.out, train_csv, val_csv, last_val['r']['final'])
            # every validated step's weights stay in the run folder, so selection can pick any of them
            export_fp16(model, os.path.join(args.out, '%s_step%d.npz' % (arch, step)),
                        dict(step=step, stage=args.stage, run=run, validation=last_val['r']))
        if time.time() - last_ckpt > 60 * args.ckpt_minutes:
            save()
            last_ckpt = time.time()
            log('checkpoint step %d -> %s' % (step, ckpt_path))
        if step % args.milestone_every == 0 or step in cycle_end_steps:
            save()
            milestone()
    save()
    if step >= args.steps:
        if last_val['r'] is None or last_val['r']['step'] != step:
            validate()
        plot_curves(args.out, train_csv, val_csv, last_val['r']['final'])
        milestone(final=True)
        log('done: %d steps; fp16 weights -> %s' % (step, milestone_path))
    else:
        plot_curves(args.out, train_csv, val_csv, last_val['r']['final'] if last_val['r'] else 'fb')
        log('stopped at step %d (checkpoint saved; --resume continues)' % step)


if __name__ == '__main__':
    main()

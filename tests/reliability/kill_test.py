"""Kills `deeptam run` with SIGKILL at random moments and checks what it left (issue #22,
docs/reliability.md "Outputs"): every file on disk parses (trajectory lines, summary.json,
keyframe PNGs, PLY point clouds) and every trajectory is a byte-identical prefix of an
uninterrupted run's. Hidden '.NAME.partial' files are the writes a kill interrupted; no other
file may be incomplete.

  python3 tests/reliability/kill_test.py --cli build/host-release/deeptam [--kills 50]
      [--frames 40] [--seed 1] [--work DIR]

Half of the kills hit a tracking-only run, half the full loop (keyframe depth, previews and
PLY written as they are made). The moment of each kill is uniform over the run's duration,
which is measured on the uninterrupted run. Exit status 0 when every check holds."""
import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'cli'))
import run_files  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--cli', required=True, help='the deeptam binary')
    ap.add_argument('--kills', type=int, default=50)
    ap.add_argument('--frames', type=int, default=40, help='frames of the rendered sequence')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--work', help='working folder (default: a temporary one, removed)')
    a = ap.parse_args()
    rng = random.Random(a.seed)
    work = a.work or tempfile.mkdtemp(prefix='deeptam_kill_')
    seq = work + '/render/scene_0000'
    if not os.path.isdir(seq):
        subprocess.run([a.cli, 'render', '--out', work + '/render', '--scenes', '1', '--frames',
                        str(a.frames), '--size', '320x240', '--seed', '3', '--fps', '30',
                        '--trajectory', 'handheld', '--quiet'], check=True,
                       stdout=subprocess.DEVNULL)
    modes = {
        'tracking-only': ['--tracking-only'],
        'full-loop': ['--export-ply', None],  # None: OUT/ply
    }
    reference, duration = {}, {}
    for mode, extra in modes.items():
        out = '%s/ref_%s' % (work, mode)
        t0 = time.time()
        subprocess.run([a.cli, 'run', '--sequence', seq, '--out', out, '--quiet'] +
                       [x if x is not None else out + '/ply' for x in extra],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        duration[mode] = time.time() - t0
        lines, summary = run_files.check_folder(out)
        assert summary['status'] == 'complete', summary
        reference[mode] = lines
        print('reference %-13s %d poses, %.1f s' % (mode, len(lines), duration[mode]))
    failures, partial_seen, poses_seen = 0, 0, 0
    for k in range(a.kills):
        mode = list(modes)[k % len(modes)]
        out = '%s/kill_%03d' % (work, k)
        shutil.rmtree(out, ignore_errors=True)
        proc = subprocess.Popen([a.cli, 'run', '--sequence', seq, '--out', out, '--quiet'] +
                                [x if x is not None else out + '/ply' for x in modes[mode]],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        delay = rng.uniform(0, duration[mode])
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        try:
            lines, _ = run_files.check_folder(out) if os.path.isdir(out) else (None, None)
            lines = lines or []
            if lines != reference[mode][:len(lines)]:
                raise ValueError('trajectory is not a prefix of the uninterrupted run')
            partial = sum(1 for _, _, fs in os.walk(out) for f in fs if f.endswith('.partial'))
            partial_seen += partial > 0
            poses_seen += len(lines)
            print('kill %2d %-13s at %5.2f s: %3d poses, whole%s' %
                  (k, mode, delay, len(lines), ', an interrupted write left' if partial else ''))
        except (ValueError, OSError, KeyError) as e:
            failures += 1
            print('kill %2d %-13s at %5.2f s: FAILED: %s' % (k, mode, delay, e))
    print('%d kills: %d with damaged or diverging files, %d interrupted mid-write, %d poses '
          'checked' % (a.kills, failures, partial_seen, poses_seen))
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())

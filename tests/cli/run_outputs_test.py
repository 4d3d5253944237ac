"""`deeptam run` writes as it goes (issue #22, docs/reliability.md "Outputs"): a stop by signal
keeps every pose so far, a bad recorded frame is skipped, a full disk gives one clear error and
no partial file. Runs on a rendered sequence; the 7-Scenes cases (a truncated JPEG) run when
DEEPTAM_DATA_DIR has the sequence and are skipped, named, otherwise.

Environment: DEEPTAM_CLI (the deeptam binary), DEEPTAM_DATA_DIR (optional)."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_files  # noqa: E402

CLI = os.environ.get('DEEPTAM_CLI', 'deeptam')
DATA = os.environ.get('DEEPTAM_DATA_DIR', os.path.join(
    os.path.dirname(os.path.abspath(__file__)), '..', '..', '..', 'shared', 'data'))
KITCHEN = os.path.join(DATA, 'rgbd', '7scenes_redkitchen_0000-0599')
FRAMES = 36


def run(args, **kw):
    return subprocess.run([CLI] + args, capture_output=True, text=True, **kw)


def copy_sequence(src, dst, replace=None, drop=None):
    """A copy of sequence `src` made of symlinks, with the file `replace[0]` (a path relative
    to src) replaced by the bytes replace[1], and the lines of rgb.txt and associations.txt
    that name the file `drop` removed (the sequence without that frame)."""
    for root, dirs, files in os.walk(src):
        rel = os.path.relpath(root, src)
        os.makedirs(os.path.join(dst, rel), exist_ok=True)
        for name in files:
            r = os.path.normpath(os.path.join(rel, name))
            target = os.path.join(dst, r)
            if replace and r == replace[0]:
                with open(target, 'wb') as f:
                    f.write(replace[1])
            elif drop and rel == '.' and name in ('rgb.txt', 'associations.txt'):
                with open(os.path.join(root, name)) as f:
                    kept = [l for l in f if drop not in l]
                with open(target, 'w') as f:
                    f.writelines(kept)
            else:
                os.symlink(os.path.abspath(os.path.join(root, name)), target)


def rgb_files(seq):
    with open(os.path.join(seq, 'rgb.txt')) as f:
        return [l.split()[1] for l in f if l.strip() and not l.startswith('#')]


def wait_for_lines(path, n, proc, timeout=120):
    end = time.time() + timeout
    while time.time() < end and proc.poll() is None:
        try:
            with open(path) as f:
                if sum(1 for _ in f) >= n:
                    return True
        except FileNotFoundError:
            pass
        time.sleep(0.01)
    return False


class RunOutputs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix='deeptam_run_outputs_')
        r = run(['render', '--out', cls.tmp + '/render', '--scenes', '1', '--frames', str(FRAMES),
                 '--size', '320x240', '--seed', '5', '--fps', '30', '--trajectory', 'handheld',
                 '--quiet'])
        assert r.returncode == 0, r.stderr
        cls.seq = cls.tmp + '/render/scene_0000'
        cls.ref = cls.track(cls.seq, cls.tmp + '/ref')

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @staticmethod
    def track(seq, out, *extra):
        r = run(['run', '--tracking-only', '--sequence', seq, '--out', out, '--quiet'] +
                list(extra))
        assert r.returncode == 0, r.stderr
        return run_files.trajectory_lines(out + '/trajectory.txt')

    def summary(self, out):
        with open(out + '/summary.json') as f:
            return json.load(f)

    def test_complete_run_says_complete(self):
        s = self.summary(self.tmp + '/ref')
        self.assertEqual(s['status'], 'complete')
        self.assertEqual(s['frames_done'], FRAMES)
        self.assertEqual(s['bad_frames'], 0)
        self.assertEqual(len(self.ref), FRAMES)

    def stop_with(self, sig, code):
        out = '%s/stop_%d' % (self.tmp, sig)
        proc = subprocess.Popen([CLI, 'run', '--tracking-only', '--sequence', self.seq, '--out',
                                 out, '--quiet'], stderr=subprocess.PIPE, text=True)
        n = 10
        self.assertTrue(wait_for_lines(out + '/trajectory.txt', n, proc), 'run ended early')
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        self.assertEqual(proc.returncode, code, err)
        lines = run_files.trajectory_lines(out + '/trajectory.txt')
        self.assertGreaterEqual(len(lines), n - 1)
        self.assertLess(len(lines), FRAMES)
        self.assertEqual(lines, self.ref[:len(lines)])  # byte-identical prefix
        s = self.summary(out)
        self.assertEqual(s['status'], 'interrupted')
        self.assertEqual(s['frames_done'], len(lines))
        self.assertIn('stopped after %d frames' % len(lines), err)

    def test_sigterm_keeps_every_pose_and_exits_143(self):
        self.stop_with(signal.SIGTERM, 143)

    def test_sigint_keeps_every_pose_and_exits_130(self):
        self.stop_with(signal.SIGINT, 130)

    def test_second_signal_exits_at_once_with_whole_files(self):
        out = self.tmp + '/twice'
        proc = subprocess.Popen([CLI, 'run', '--tracking-only', '--sequence', self.seq, '--out',
                                 out, '--quiet'], stderr=subprocess.PIPE, text=True)
        self.assertTrue(wait_for_lines(out + '/trajectory.txt', 5, proc))
        proc.send_signal(signal.SIGTERM)
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
        self.assertEqual(proc.returncode, 143)
        lines, summary = run_files.check_folder(out)
        self.assertEqual(lines, self.ref[:len(lines)])
        self.assertIn(summary['status'], ('running', 'interrupted'))

    def bad_frame_sequence(self, name, index, content):
        seq = '%s/%s' % (self.tmp, name)
        bad = rgb_files(self.seq)[index]
        copy_sequence(self.seq, seq, replace=(bad, content))
        return seq, bad

    def test_truncated_frame_is_skipped_and_the_rest_unchanged(self):
        bad_rel = rgb_files(self.seq)[10]
        with open(os.path.join(self.seq, bad_rel), 'rb') as f:
            png = f.read()
        seq, bad = self.bad_frame_sequence('truncated', 10, png[:len(png) // 2])
        out = self.tmp + '/skipped'
        r = run(['run', '--tracking-only', '--sequence', seq, '--out', out, '--quiet'])
        self.assertEqual(r.returncode, 0, r.stderr)
        warnings = [l for l in r.stderr.splitlines() if 'skipping a bad frame' in l]
        self.assertEqual(len(warnings), 1, r.stderr)
        self.assertIn(bad, warnings[0])
        # The same poses as a run on the sequence without that frame.
        without = self.tmp + '/without'
        copy_sequence(self.seq, without, drop=bad)
        expected = self.track(without, self.tmp + '/without_out')
        self.assertEqual(run_files.trajectory_lines(out + '/trajectory.txt'), expected)
        s = self.summary(out)
        self.assertEqual((s['status'], s['bad_frames'], s['frames_done']),
                         ('complete', 1, FRAMES - 1))
        self.assertIn(bad, s['bad_frame_messages'][0])

    def test_stop_policy_stops_at_the_bad_frame_and_keeps_the_frames_before(self):
        seq, bad = self.bad_frame_sequence('garbage', 10, b'not an image at all')
        out = self.tmp + '/stopped'
        r = run(['run', '--tracking-only', '--sequence', seq, '--out', out, '--quiet',
                 '--on-bad-frame', 'stop'])
        self.assertEqual(r.returncode, 1)
        self.assertIn(bad, r.stderr)
        self.assertEqual(run_files.trajectory_lines(out + '/trajectory.txt'), self.ref[:10])
        self.assertTrue(self.summary(out)['status'].startswith('error: sequence: '))

    def test_too_many_bad_frames_is_an_error(self):
        seq = self.tmp + '/many_bad'
        copy_sequence(self.seq, seq)
        for rel in rgb_files(self.seq)[5:10]:  # 5 of 36 frames: 14 % > 10 %
            os.unlink(os.path.join(seq, rel))
        out = self.tmp + '/many_bad_out'
        r = run(['run', '--tracking-only', '--sequence', seq, '--out', out, '--quiet'])
        self.assertEqual(r.returncode, 1)
        self.assertIn('4 of %d frames are bad (more than 10 %%)' % FRAMES, r.stderr)
        self.assertEqual(run_files.trajectory_lines(out + '/trajectory.txt'), self.ref[:5])
        r = run(['run', '--tracking-only', '--sequence', seq, '--out', out, '--quiet',
                 '--max-bad-frames', '0.2'])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(self.summary(out)['bad_frames'], 5)

    def test_full_disk_gives_one_error_naming_the_file_and_no_partial_file(self):
        mnt = self.tmp + '/small_disk'
        os.makedirs(mnt)
        if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=96k', 'tmpfs', mnt],
                          capture_output=True).returncode != 0:
            self.skipTest('cannot mount a tmpfs (needs root)')
        try:
            # The full loop writes keyframe PNGs of ~70 KiB: the disk fills at the first ones.
            r = run(['run', '--sequence', self.seq, '--out', mnt + '/out', '--quiet'])
            self.assertEqual(r.returncode, 1)
            lines = r.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertRegex(lines[0], r'^deeptam run: output: %s/out/\S+: No space left on '
                                       r'device( \(summary.json not updated either\))?$' % mnt)
            self.assertNotIn('libpng', r.stderr)
            names = [n for _, _, files in os.walk(mnt) for n in files]
            self.assertFalse([n for n in names if n.endswith('.partial')], names)
            run_files.check_folder(mnt + '/out')
        finally:
            subprocess.run(['umount', mnt])


@unittest.skipUnless(os.path.isdir(KITCHEN), 'needs %s (DEEPTAM_DATA_DIR)' % KITCHEN)
class KitchenTruncatedJpeg(unittest.TestCase):
    """Acceptance 3 of issue #22 on real data: 7-Scenes frames 400-429, frame 410's JPEG cut."""

    def test_truncated_jpeg_is_skipped(self):
        tmp = tempfile.mkdtemp(prefix='deeptam_kitchen_')
        try:
            bad = rgb_files(KITCHEN)[410]
            with open(os.path.join(KITCHEN, bad), 'rb') as f:
                jpeg = f.read()
            seq = tmp + '/cut'
            copy_sequence(KITCHEN, seq, replace=(bad, jpeg[:len(jpeg) // 3]))
            r = run(['run', '--tracking-only', '--sequence', seq, '--frames', '400:429', '--out',
                     tmp + '/out', '--quiet'])
            self.assertEqual(r.returncode, 0, r.stderr)
            skipped = [l for l in r.stderr.splitlines() if 'skipping a bad frame' in l]
            self.assertEqual(len(skipped), 1, r.stderr)
            self.assertIn(bad, skipped[0])
            without = tmp + '/without'
            copy_sequence(KITCHEN, without, drop=bad)
            r2 = run(['run', '--tracking-only', '--sequence', without, '--frames', '400:428',
                      '--out', tmp + '/without_out', '--quiet'])
            self.assertEqual(r2.returncode, 0, r2.stderr)
            self.assertEqual(run_files.trajectory_lines(tmp + '/out/trajectory.txt'),
                             run_files.trajectory_lines(tmp + '/without_out/trajectory.txt'))
            r3 = run(['run', '--tracking-only', '--sequence', seq, '--frames', '400:429', '--out',
                      tmp + '/stop', '--quiet', '--on-bad-frame', 'stop'])
            self.assertEqual(r3.returncode, 1)
            self.assertEqual(len(run_files.trajectory_lines(tmp + '/stop/trajectory.txt')), 10)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == '__main__':
    unittest.main()

"""examples/full_loop.cc against `deeptam run` (the full loop) on the same recording: one trajectory
line per frame, and trajectory.txt and every keyframe depth PNG byte for byte the same.

Rendered: the kind of sequence the README's main job runs (`deeptam render`, scripts/demo.sh's
settings, fewer frames), always. Kitchen: 7-Scenes redkitchen frames 150-159 when DEEPTAM_DATA_DIR
has them; skipped, named, otherwise.

Environment: DEEPTAM_CLI (the deeptam binary), DEEPTAM_EXAMPLE (example_full_loop), DEEPTAM_MODEL
(a model folder, default models/deeptam-edge/int8), DEEPTAM_DATA_DIR (optional)."""
import os
import shutil
import subprocess
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
CLI = os.environ.get('DEEPTAM_CLI', 'deeptam')
EXAMPLE = os.environ.get('DEEPTAM_EXAMPLE', 'example_full_loop')
MODEL = os.environ.get('DEEPTAM_MODEL', os.path.join(REPO, 'models', 'deeptam-edge', 'int8'))
DATA = os.environ.get('DEEPTAM_DATA_DIR', os.path.join(REPO, '..', 'shared', 'data'))
KITCHEN = os.path.join(DATA, 'rgbd', '7scenes_redkitchen_0150-0159_pngcolor')


def check(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError('%s failed (exit %d):\n%s' % (' '.join(cmd), r.returncode, r.stderr))
    return r


def frame_count(seq):
    with open(os.path.join(seq, 'rgb.txt')) as f:
        return sum(1 for line in f if line.strip() and not line.startswith('#'))


class FullLoop:
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='full_loop_test_')

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def compare(self, seq):
        example, run = os.path.join(self.tmp, 'example'), os.path.join(self.tmp, 'run')
        check([EXAMPLE, seq, MODEL, example])
        check([CLI, 'run', '--sequence', seq, '--model', MODEL, '--threads', '1', '--quiet', '--out', run])
        with open(os.path.join(example, 'trajectory.txt'), 'rb') as f:
            trajectory = f.read()
        self.assertEqual(len(trajectory.splitlines()), frame_count(seq))
        with open(os.path.join(run, 'trajectory.txt'), 'rb') as f:
            self.assertEqual(trajectory, f.read(), 'trajectory.txt differs from deeptam run')
        depths = sorted(n for n in os.listdir(os.path.join(run, 'keyframes')) if n.endswith('.depth.png'))
        self.assertTrue(depths, 'deeptam run wrote no keyframe')
        self.assertEqual(sorted(os.listdir(os.path.join(example, 'keyframes'))), depths)
        for n in depths:
            with open(os.path.join(example, 'keyframes', n), 'rb') as a, \
                    open(os.path.join(run, 'keyframes', n), 'rb') as b:
                self.assertEqual(a.read(), b.read(), 'keyframes/%s differs from deeptam run' % n)


class Rendered(FullLoop, unittest.TestCase):
    def test_matches_deeptam_run(self):
        out = os.path.join(self.tmp, 'sequence')
        check([CLI, 'render', '--out', out, '--scenes', '1', '--frames', '30', '--size', '320x240',
               '--seed', '11', '--fps', '30', '--trajectory', 'handheld', '--quiet'])
        self.compare(os.path.join(out, 'scene_0000'))


@unittest.skipUnless(os.path.isdir(KITCHEN), 'needs %s (DEEPTAM_DATA_DIR)' % KITCHEN)
class Kitchen(FullLoop, unittest.TestCase):
    def test_matches_deeptam_run(self):
        self.compare(KITCHEN)


if __name__ == '__main__':
    unittest.main()

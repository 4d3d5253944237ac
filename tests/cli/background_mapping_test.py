"""`deeptam run --background-mapping` (docs/mapping.md "Full system", item 4): keyframes mapped
on their own thread while tracking goes on. With a lag the outputs are byte-identical for any
--threads; summary.json says how the threads were split; bad values are named. Runs the shipped
int8 model on a rendered sequence.

Environment: DEEPTAM_CLI (the deeptam binary)."""
import filecmp
import json
import os
import shutil
import subprocess
import tempfile
import unittest

CLI = os.environ.get('DEEPTAM_CLI', 'deeptam')


def run(args):
    return subprocess.run([CLI] + args, capture_output=True, text=True)


class BackgroundMapping(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix='deeptam_background_')
        r = run(['render', '--out', cls.tmp + '/render', '--scenes', '1', '--frames', '24',
                 '--size', '320x240', '--seed', '5', '--fps', '30', '--trajectory', 'handheld',
                 '--quiet'])
        assert r.returncode == 0, r.stderr
        cls.seq = cls.tmp + '/render/scene_0000'

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def full_loop(self, name, *extra):
        out = os.path.join(self.tmp, name)
        # Small keyframe distance: several keyframes (and background mappings) in 24 frames.
        r = run(['run', '--sequence', self.seq, '--keyframe-distance', '0.02', '--quiet',
                 '--out', out] + list(extra))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, 'summary.json')) as f:
            return out, json.load(f)

    def assertSameOutputs(self, a, b):
        with open(os.path.join(a, 'trajectory.txt'), 'rb') as f:
            ta = f.read()
        with open(os.path.join(b, 'trajectory.txt'), 'rb') as f:
            self.assertEqual(ta, f.read())
        d = filecmp.dircmp(os.path.join(a, 'keyframes'), os.path.join(b, 'keyframes'))
        self.assertEqual(d.left_only + d.right_only, [])
        _, mismatch, errors = filecmp.cmpfiles(d.left, d.right, d.common_files, shallow=False)
        self.assertEqual(mismatch + errors, [])

    def test_a_lag_gives_the_same_bytes_for_any_thread_count(self):
        one, s1 = self.full_loop('lag_t1', '--threads', '1', '--background-mapping', '2')
        four, s4 = self.full_loop('lag_t4', '--threads', '4', '--background-mapping', '2')
        self.assertSameOutputs(one, four)
        self.assertEqual(s1['status'], 'complete')
        self.assertEqual(s1['background_mapping'], '2')
        self.assertEqual((s1['tracking_threads'], s1['mapping_threads']), (1, 1))
        self.assertEqual((s4['tracking_threads'], s4['mapping_threads']), (2, 2))
        self.assertGreaterEqual(s1['mappings'], 2)
        self.assertGreater(s1['frames_beside_mapping'], 0)
        self.assertEqual(len(s1['frame_wall_ms']), 24)
        self.assertEqual(s1['frame_wall_ms_max'], max(s1['frame_wall_ms']))

    def test_without_the_option_mapping_stays_inside_the_frame(self):
        _, s = self.full_loop('sync', '--threads', '2')
        self.assertEqual(s['background_mapping'], 'off')
        self.assertNotIn('mapping_threads', s)
        self.assertGreaterEqual(s['mappings'], 2)

    def test_ready_runs(self):
        _, s = self.full_loop('ready', '--threads', '2', '--background-mapping', 'ready')
        self.assertEqual(s['background_mapping'], 'ready')
        self.assertEqual(s['frames_waited_for_mapping'], 0)

    def test_bad_values_are_named(self):
        for value in ('0', '-3', 'soon', '2x'):
            r = run(['run', '--sequence', self.seq, '--quiet', '--out', self.tmp + '/bad',
                     '--background-mapping', value])
            self.assertEqual(r.returncode, 1, value)
            self.assertIn("--background-mapping: '%s' is not ready or a frame count" % value,
                          r.stderr)
        r = run(['run', '--sequence', self.seq, '--quiet', '--out', self.tmp + '/bad',
                 '--tracking-only', '--background-mapping', '2'])
        self.assertEqual(r.returncode, 1)
        self.assertIn('--background-mapping: is for the full loop', r.stderr)


if __name__ == '__main__':
    unittest.main()

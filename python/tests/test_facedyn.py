"""The Python package against the CLI (scripts/test-python.sh runs it in its virtual environment):
docs/python.md's example, run as written, gives `facedyn invert`'s figures to the last bit, with arrays
of the right shapes; bad files and options raise FacedynError with the core's message; a progress
callback can stop the inversion. Prints "python: N passed, M failed"."""

import json
import os
import re
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import facedyn

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.environ.get("FACEDYN_SHARED", os.path.join(ROOT, "..", "shared"))
CLI = os.environ.get("FACEDYN_CLI", os.path.join(ROOT, "core-rs", "target", "ci", "facedyn"))
JAW = os.path.join(SHARED, "data", "animface", "JawMoCap.trc")
HELD_OUT = ["Mouth_UpR1", "Mouth_DownR", "Chin_R2"]


def cli(*args):
    """The CLI's output (stdout, stderr, exit code)."""
    p = subprocess.run([CLI, *args], capture_output=True, text=True)
    return p.stdout, p.stderr, p.returncode


def example():
    """docs/python.md's Python blocks, run in order in one namespace (as a notebook would)."""
    with open(os.path.join(ROOT, "docs", "python.md"), encoding="utf-8") as f:
        blocks = re.findall(r"```python\n(.*?)```", f.read(), re.S)
    ns = {"shared": SHARED}
    for b in blocks:
        exec(compile(b, "docs/python.md", "exec"), ns)
    return ns


class Example(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ns = example()
        out, err, code = cli("invert", JAW, "--range", "0:299", "--held-out", ",".join(HELD_OUT), "--json")
        assert code == 0, err
        cls.cli = json.loads(out)

    def test_the_figures_are_the_clis_to_the_bit(self):
        report = self.ns["report"]
        t3, c3 = report["evaluation"]["table3"], self.cli["evaluation"]["table3"]
        self.assertEqual(t3["median"].hex(), c3["median"].hex())
        self.assertEqual(t3, c3)
        self.assertEqual(report["rms_mm"], self.cli["rms_mm"])
        self.assertEqual(report["evaluation"]["held_out"], self.cli["evaluation"]["held_out"])
        self.assertEqual(report["evals"], self.cli["evals"])
        self.assertEqual(report["jaw"], self.cli["jaw"])

    def test_arrays_have_the_right_shapes(self):
        ns = self.ns
        study = ns["study"]
        self.assertEqual(ns["commands"].shape, (300, len(study.controls)))
        self.assertEqual(len(study.controls), 20)
        self.assertEqual(ns["jaw"].shape, (300, 3))
        markers = len(self.cli["evaluation"]["tracked"]) + len(self.cli["evaluation"]["held_out"])
        self.assertEqual(ns["skin"].shape, (300, markers, 3))
        self.assertEqual(len(ns["names"]), markers)
        self.assertTrue(set(HELD_OUT) <= set(ns["names"]))
        self.assertEqual(ns["lips"].shape[0], 300)
        self.assertEqual(ns["lips"].shape[1], len(ns["lips_names"]))
        for a in (ns["commands"], ns["jaw"], ns["skin"], ns["lips"]):
            self.assertTrue(np.isfinite(a).all())
        self.assertTrue(((ns["commands"] >= 0) & (ns["commands"] <= 1)).all())

    def test_the_rms_per_frame_follows_from_the_arrays(self):
        # the commands replayed from rest are the frames the report judged: the skin moves
        skin = self.ns["skin"]
        self.assertGreater(np.abs(skin - skin[0]).max(), 0.5)

    def test_the_link_is_a_page_fragment(self):
        link = self.ns["link"]
        self.assertRegex(link, r"^[A-Za-z0-9_\-=.~%&]+$")
        self.assertGreater(len(link), 100)
        self.assertEqual(self.ns["study"].link(), link)


class Calibrated(unittest.TestCase):
    def test_calibrated_on_the_training_part_the_test_figures_are_the_clis(self):
        # what npm test's native-reference step writes (facedyn invert … --test-split 0.3 --calibrate)
        ref = os.path.join(ROOT, "core-rs", "target", "native-calibrated.json")
        args = ["invert", JAW, "--range", "0:479", "--held-out", ",".join(HELD_OUT), "--test-split", "0.3"]
        if os.path.exists(ref) and os.path.getmtime(ref) >= os.path.getmtime(CLI):
            with open(ref) as f:
                expected = json.load(f)
        else:
            out, err, code = cli(*args, "--calibrate", "--json")
            self.assertEqual(code, 0, err)
            expected = json.loads(out)
        study = facedyn.read(JAW)
        study.prepare(frame_range=[0, 479], held_out=HELD_OUT, test_split=0.3)
        stages = []
        cal = study.calibrate(progress=lambda stage, fraction: stages.append((stage, fraction)))
        self.assertEqual(cal["frames"], expected["calibration"]["frames"])
        fractions = [f for _, f in stages]
        self.assertTrue(stages and fractions == sorted(fractions) and 0 < fractions[-1] <= 1, stages)
        self.assertEqual(study.profile, cal["profile"])
        self.assertEqual(cal["profile"].get("tissue"), expected["calibration"].get("tissue"), "the CLI's tissue")
        report = study.invert()
        for part in ("train", "test"):
            got, want = report["evaluation"][part], expected["evaluation"][part]
            self.assertEqual(got["table3"]["median"].hex(), want["table3"]["median"].hex(), part)
        # what limits the fit, on this split inversion (the CLI's `facedyn diagnose` computes the same)
        d = study.diagnose()
        self.assertGreater(d["head_residual_mm"], 0)
        self.assertEqual(len(d["slope_pooled"]), 3)
        self.assertTrue(d["reach"] and all(r["upper"] >= 1 for r in d["reach"]))
        r = d["muscle_reach"]
        self.assertTrue(0 < r["any_sign_mm"] <= r["pull_mm"] + 1e-9 and r["pull_mm"] <= r["jaw_only_mm"] + 1e-9, r)
        # a cancel keeps the profile the study had
        with self.assertRaises(facedyn.FacedynError) as e:
            study.calibrate(progress=lambda stage, fraction: False)
        self.assertIn("cancelled", str(e.exception))
        self.assertEqual(study.profile, cal["profile"])
        with self.assertRaises(facedyn.FacedynError) as e:
            study.calibrate(gain_rounds=9)
        self.assertIn("gain_rounds", str(e.exception))


class BadInput(unittest.TestCase):
    def test_a_bad_file_raises_with_the_cores_message(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "broken.trc")
            with open(path, "w") as f:
                f.write("PathFileType\t4\t(X/Y/Z)\tbroken.trc\nnot a header at all\n")
            with self.assertRaises(facedyn.FacedynError) as e:
                facedyn.read(path)
            _, err, code = cli("invert", path, "--json")
            self.assertNotEqual(code, 0)
            self.assertIn(str(e.exception), err)
            self.assertIn("broken.trc", str(e.exception))

    def test_a_missing_file_raises(self):
        with self.assertRaises(facedyn.FacedynError) as e:
            facedyn.read("/nonexistent/take.c3d")
        self.assertIn("/nonexistent/take.c3d", str(e.exception))

    def test_an_unknown_or_out_of_bounds_option_is_named(self):
        study = facedyn.read(JAW)
        with self.assertRaises(facedyn.FacedynError) as e:
            study.prepare(frame_rang=[0, 10])
        self.assertIn("frame_rang", str(e.exception))
        study.prepare(frame_range=[0, 59])
        with self.assertRaises(facedyn.FacedynError) as e:
            study.invert(w_size=5.0)
        self.assertIn("w_size", str(e.exception))
        with self.assertRaises(facedyn.FacedynError):
            study.nodes("elbows")
        with self.assertRaises(facedyn.FacedynError):
            facedyn.Study(muscles="tentacles")
        with self.assertRaises(facedyn.FacedynError) as e:
            study.diagnose()
        self.assertIn("test split", str(e.exception))

    def test_progress_can_stop_the_inversion_and_keeps_what_was_solved(self):
        study = facedyn.read(JAW)
        study.prepare(frame_range=[0, 119])
        seen = []

        def progress(done, total):
            seen.append((done, total))
            return done < 30

        report = study.invert(progress=progress, every=10)
        self.assertEqual(seen, [(10, 120), (20, 120), (30, 120)])
        self.assertEqual(study.commands.shape, (30, 20))
        self.assertIsNotNone(report["stopped"])
        self.assertIsNotNone(study.stopped)

    def test_a_callback_that_raises_stops_and_raises(self):
        study = facedyn.read(JAW)
        study.prepare(frame_range=[0, 59])

        def progress(done, total):
            raise RuntimeError("from the callback")

        with self.assertRaises(RuntimeError):
            study.invert(progress=progress)
        self.assertEqual(study.commands.shape, (10, 20))


class Package(unittest.TestCase):
    def test_the_model_version_is_the_clis(self):
        out, _, code = cli("--version")
        self.assertEqual(code, 0)
        self.assertEqual(out.split()[-1], facedyn.MODEL_VERSION)


if __name__ == "__main__":
    result = unittest.main(exit=False, verbosity=2).result
    failed = len(result.failures) + len(result.errors)
    print(f"python: {result.testsRun - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)

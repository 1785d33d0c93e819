"""Tests of scripts/results.py: python3 -m unittest scripts/test_results.py

Each test works on a copy of README.md and the three JSON reports in a temporary folder, so
the tree is never written. The expected figures are read from the JSON here, by this file's own
lookups, never through the generator's functions.
"""

import json
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "results.py"
REPORTS = ["docs/synth-baselines.json", "docs/network-results.json", "docs/network-real.json"]

# README row label → (report, method name in the report). Written out here on purpose: a row
# that the generator labels or sources differently makes the table test fail.
README_ROWS = {
    "gyro field (SLERP, the core)": ("docs/synth-baselines.json", "gyro-slerp"),
    "DIS (image only)": ("docs/synth-baselines.json", "DIS"),
    "Farneback (image only)": ("docs/synth-baselines.json", "Farneback"),
    "SIFT+RANSAC (image only)": ("docs/synth-baselines.json", "SIFT+RANSAC"),
    "DIS on frame b warped by the gyro field": (
        "docs/synth-baselines.json", "DIS on gyro-warped b"),
    "GyroFlow+ fused flow, f32": ("docs/network-results.json", "GyroFlow+ f32 flow"),
    "GyroFlow+ fused flow, int8": ("docs/network-results.json", "GyroFlow+ int8 flow"),
}


def run(root, *args):
    return subprocess.run([sys.executable, str(SCRIPT), "--root", str(root), *args],
                          capture_output=True, text=True)


def scores(report, method):
    for m in report["methods"]:
        if m["name"] == method:
            return m["scores"]
    raise AssertionError(f"{method!r} not in the report")


def readme_table(text):
    """Rows of the README's generated table as {label: [cells]}, bold marks removed."""
    block = text.split("<!-- results:begin -->", 1)[1].split("<!-- results:end -->", 1)[0]
    rows = [line for line in block.splitlines() if line.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    body = {}
    for line in rows[2:]:
        cells = [c.strip().strip("*") for c in line.strip("|").split("|")]
        body[cells[0]] = cells[1:]
    return header[1:], body


class Copy(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = Path(self.tmp.name)
        (self.root / "docs").mkdir()
        for rel in REPORTS + ["README.md"]:
            shutil.copy(ROOT / rel, self.root / rel)
        if (ROOT / "docs/results.md").exists():
            shutil.copy(ROOT / "docs/results.md", self.root / "docs/results.md")
        written = run(self.root)
        self.assertEqual(written.returncode, 0, written.stderr)

    def tearDown(self):
        self.tmp.cleanup()

    def edit_report(self, rel, change):
        path = self.root / rel
        report = json.loads(path.read_text())
        change(report)
        path.write_text(json.dumps(report))

    def test_check_passes_on_what_it_wrote(self):
        checked = run(self.root, "--check")
        self.assertEqual(checked.returncode, 0, checked.stderr)

    def test_a_changed_figure_makes_check_fail_naming_both_outputs(self):
        def worse(report):
            scores(report, "GyroFlow+ f32 flow")["aepe"]["Fog"] += 0.1
        self.edit_report("docs/network-results.json", worse)
        checked = run(self.root, "--check")
        self.assertEqual(checked.returncode, 1)
        self.assertIn("docs/results.md is stale", checked.stderr)
        self.assertIn("README.md (the results table) is stale", checked.stderr)

    def test_a_real_recording_figure_reaches_both_outputs(self):
        def brighter(report):
            scores(report, "gyro-slerp")["psnr"]["real"] = 30.0
        self.edit_report("docs/network-real.json", brighter)
        self.assertEqual(run(self.root).returncode, 0)
        self.assertIn("| gyro-slerp | 30.000 |", (self.root / "docs/results.md").read_text())
        _, body = readme_table((self.root / "README.md").read_text())
        self.assertEqual(body["gyro field (SLERP, the core)"][-1], "30.00")

    def test_an_edited_readme_table_makes_check_fail(self):
        path = self.root / "README.md"
        text = path.read_text()
        self.assertIn("| 0.728 |", text)  # the int8 flow's average, not bold
        path.write_text(text.replace("| 0.728 |", "| 0.700 |", 1))
        checked = run(self.root, "--check")
        self.assertEqual(checked.returncode, 1)
        self.assertIn("README.md", checked.stderr)
        self.assertNotIn("docs/results.md", checked.stderr)

    def test_the_readme_outside_the_markers_is_left_alone(self):
        path = self.root / "README.md"
        before = path.read_text()
        self.edit_report("docs/synth-baselines.json",
                         lambda r: scores(r, "DIS")["aepe"].update(RE=9.0))
        self.assertEqual(run(self.root).returncode, 0)
        after = path.read_text()
        def outside(text):
            return (text.split("<!-- results:begin -->")[0]
                    + text.split("<!-- results:end -->")[1])
        self.assertEqual(outside(before), outside(after))
        self.assertNotEqual(before, after)

    def test_the_reports_in_docs_are_summaries(self):
        # docs/ keeps `gyrofuse eval --summary` reports: means and counts, no per-sample
        # records, well under the 1 MB the house allows a JSON report in git.
        for rel in REPORTS:
            path = ROOT / rel
            self.assertLess(path.stat().st_size, 1_000_000, rel)
            for method in json.loads(path.read_text())["methods"]:
                self.assertNotIn("per_sample", method, f"{rel}: {method['name']}")

    def test_benchmark_reports_of_different_data_are_refused(self):
        self.edit_report("docs/network-results.json", lambda r: r.update(data="elsewhere"))
        checked = run(self.root, "--check")
        self.assertEqual(checked.returncode, 2)
        self.assertIn("score different data", checked.stderr)

    def test_missing_markers_fail_check(self):
        path = self.root / "README.md"
        path.write_text(path.read_text().replace("<!-- results:end -->", ""))
        checked = run(self.root, "--check")
        self.assertEqual(checked.returncode, 1)
        self.assertIn("results:begin", checked.stderr)


class Committed(unittest.TestCase):
    def test_the_committed_outputs_are_current(self):
        checked = run(ROOT, "--check")
        self.assertEqual(checked.returncode, 0, checked.stderr)

    def test_the_readme_table_matches_the_json(self):
        header, body = readme_table((ROOT / "README.md").read_text())
        self.assertEqual(set(body), set(README_ROWS))
        real = json.loads((ROOT / "docs/network-real.json").read_text())
        real_names = {m["name"] for m in real["methods"]}
        for label, (rel, method) in README_ROWS.items():
            report = json.loads((ROOT / rel).read_text())
            aepe = scores(report, method)["aepe"]
            for col, cell in zip(header, body[label]):
                if col in aepe:
                    self.assertAlmostEqual(float(cell), aepe[col], delta=5e-4, msg=(label, col))
                else:
                    self.assertTrue(col.startswith("real recording"), col)
                    if method in real_names:
                        want = scores(real, method)["psnr"]["real"]
                        self.assertAlmostEqual(float(cell), want, delta=5e-3, msg=label)
                    else:
                        self.assertEqual(cell, "–", label)

    def test_the_lowest_aepe_of_each_column_is_bold(self):
        text = (ROOT / "README.md").read_text()
        block = text.split("<!-- results:begin -->", 1)[1].split("<!-- results:end -->", 1)[0]
        rows = [line for line in block.splitlines() if line.startswith("|")][2:]
        header, body = readme_table(text)
        for i, col in enumerate(header):
            if col.startswith("real recording"):
                continue
            values = {label: float(cells[i]) for label, cells in body.items()}
            best = min(values.values())
            for line in rows:
                cell = [c.strip() for c in line.strip("|").split("|")][i + 1]
                self.assertEqual(cell.startswith("**"), float(cell.strip("*")) == best,
                                 (col, line))


if __name__ == "__main__":
    unittest.main()

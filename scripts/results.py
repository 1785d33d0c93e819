#!/usr/bin/env python3
"""Writes the headline figures of gyrofuse from the committed evaluation reports.

    python3 scripts/results.py           # writes docs/results.md and README.md's results table
    python3 scripts/results.py --check   # exits 1, naming the file, when either is stale

Inputs: the `gyrofuse eval` reports docs/synth-baselines.json (the image-only baselines and the
gyro fields on the synthetic benchmark's test split, ./scripts/synth-baselines.sh),
docs/network-results.json (the shipped network on the same split) and docs/network-real.json
(the real recording, photometric), both written by ./scripts/train-mobile.sh.

Outputs: docs/results.md (whole file) and the table of README.md between the lines
`<!-- results:begin -->` and `<!-- results:end -->`. Nothing else in README.md is touched.

Only the summary of each report is read (format, version, mode, data, split, categories and,
per method, name, kind, details, samples, failures, non_finite, scores); `per_sample` is never
read: the reports in docs/ are `gyrofuse eval --summary` ones. Python 3 standard library only, so that the
test scripts can call it with the system python3 before any venv exists.
"""

import argparse
import json
import sys
import textwrap
from pathlib import Path

BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"

SYNTH = "docs/synth-baselines.json"
NETWORK = "docs/network-results.json"
REAL = "docs/network-real.json"

# Where each report comes from, for the sources table.
WRITTEN_BY = {
    SYNTH: "`./scripts/synth-baselines.sh`",
    NETWORK: "`./scripts/train-mobile.sh`",
    REAL: "`./scripts/train-mobile.sh`",
}

GYRO = "gyro-slerp"  # the core's default field: the reference every change is measured against
IMAGE_ONLY = ["DIS", "Farneback", "SIFT+RANSAC", "ORB+RANSAC"]
GYRO_AND_IMAGE = ["DIS on gyro-warped b"]  # not a paper baseline: DIS after the gyro warp
NET_FLOW = ["GyroFlow+ f32 flow", "GyroFlow+ int8 flow"]
NET_HD = ["GyroFlow+ f32 HD field", "GyroFlow+ int8 HD field", "GyroFlow+ f32 HD 3x3"]

# Row labels of the README table: what a reader should see instead of the report's names.
README_ROWS = [
    (SYNTH, GYRO, "gyro field (SLERP, the core)"),
    (SYNTH, "DIS", "DIS (image only)"),
    (SYNTH, "Farneback", "Farneback (image only)"),
    (SYNTH, "SIFT+RANSAC", "SIFT+RANSAC (image only)"),
    (SYNTH, "DIS on gyro-warped b", "DIS on frame b warped by the gyro field"),
    (NETWORK, "GyroFlow+ f32 flow", "**GyroFlow+ fused flow, f32**"),
    (NETWORK, "GyroFlow+ int8 flow", "GyroFlow+ fused flow, int8"),
]


class ReportError(Exception):
    """A report is missing, malformed or disagrees with another: the figures cannot be written."""


class Report:
    """The summary of one `gyrofuse eval` report; its per-sample records are left unread."""

    def __init__(self, rel, root):
        path = root / rel
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ReportError(f"{rel}: missing") from None
        except json.JSONDecodeError as err:
            raise ReportError(f"{rel}: not JSON ({err})") from None
        if raw.get("format") != "gyrofuse-eval" or raw.get("version") != 1:
            raise ReportError(f"{rel}: not a gyrofuse-eval version 1 report")
        self.rel = rel
        self.mode = raw["mode"]
        self.data = raw["data"]
        self.split = raw.get("split")
        self.categories = list(raw["categories"])
        self.methods = {}
        summary = ("name", "kind", "details", "samples", "failures", "non_finite", "scores")
        for m in raw["methods"]:
            self.methods[m["name"]] = {key: m.get(key) for key in summary}

    def score(self, method, metric, category):
        try:
            return self.methods[method]["scores"][metric][category]
        except KeyError:
            raise ReportError(f"{self.rel}: no {metric} of {method!r} in {category}") from None

    def method(self, name):
        try:
            return self.methods[name]
        except KeyError:
            raise ReportError(f"{self.rel}: no method {name!r}") from None


def load(root):
    reports = {rel: Report(rel, root) for rel in (SYNTH, NETWORK, REAL)}
    synth, net, real = reports[SYNTH], reports[NETWORK], reports[REAL]
    if synth.mode != "dataset" or net.mode != "dataset" or real.mode != "real":
        raise ReportError(f"{SYNTH} and {NETWORK} must be dataset reports, {REAL} a real one")
    # The two benchmark reports are read as one table, so they must score the same pairs; the
    # gyro field, scored in both, must then agree to the last digit.
    if (synth.data, synth.split) != (net.data, net.split):
        raise ReportError(
            f"{SYNTH} ({synth.data}, {synth.split}) and {NETWORK} ({net.data}, {net.split}) "
            "score different data: rerun one of them"
        )
    for cat in synth.categories + ["Avg"]:
        a, b = synth.score(GYRO, "aepe", cat), net.score(GYRO, "aepe", cat)
        if f"{a:.3f}" != f"{b:.3f}":
            raise ReportError(
                f"{SYNTH} and {NETWORK} disagree on {GYRO}'s AEPE in {cat} ({a:.3f} vs "
                f"{b:.3f}): the same data scored by different code; rerun one of them"
            )
    return reports


def prose(text):
    """One paragraph wrapped at 100 columns, never inside a word or a link's address."""
    wrapped = textwrap.fill(text, width=100, break_long_words=False, break_on_hyphens=False)
    return wrapped.split("\n")


def px(value):
    return f"{value:.3f}"


def change(value, reference):
    # U+2212 for the minus, as the rest of the docs write it.
    pct = (value - reference) / reference * 100
    return f"{pct:+.1f} %".replace("-", "−")


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def bold_lowest(cells_by_row, column):
    """Bolds the lowest figure of a column (several when tied at the shown precision)."""
    shown = [row[column] for row in cells_by_row if row[column] not in ("–", "")]
    if not shown:
        return
    best = min(float(c) for c in shown)
    for row in cells_by_row:
        if row[column] not in ("–", "") and float(row[column]) == best:
            row[column] = f"**{row[column]}**"


def readme_block(reports):
    synth, real = reports[SYNTH], reports[REAL]
    cats = synth.categories + ["Avg"]
    real_cat = real.categories[0]
    rows = []
    for rel, name, label in README_ROWS:
        rep = reports[rel]
        cells = [px(rep.score(name, "aepe", c)) for c in cats]
        psnr = f"{real.score(name, 'psnr', real_cat):.2f}" if name in real.methods else "–"
        rows.append([label] + cells + [psnr])
    for col in range(1, len(cats) + 1):
        bold_lowest(rows, col)
    header = ["AEPE (px), lower is better"] + cats + ["real recording, PSNR (dB)"]
    n_synth = synth.method(GYRO)["samples"]
    n_real = real.method(GYRO)["samples"]
    lines = [BEGIN, "<!-- written by scripts/results.py from docs/*.json: do not edit -->", ""]
    lines += table(header, rows)
    lines += [""] + prose(
        f"Synthetic benchmark ([docs/synth.md](docs/synth.md)): the {synth.split} split, "
        f"{n_synth} pairs with exact ground truth. Real recording: {n_real} pairs of "
        "a Mi CC9 Pro, frame a warped onto b, no ground truth. Every figure, where it comes from "
        "and how to reproduce it: [docs/results.md](docs/results.md)."
    ) + [END]
    return lines


def results_md(reports):
    synth, net, real = reports[SYNTH], reports[NETWORK], reports[REAL]
    cats = synth.categories + ["Avg"]
    real_cat = real.categories[0]
    gyro_avg = synth.score(GYRO, "aepe", "Avg")
    out = [
        "# Results",
        "",
        "<!-- written by scripts/results.py from the JSON reports below: do not edit; run",
        "     `python3 scripts/results.py` after a report changes (`--check` fails until then) -->",
        "",
    ]
    out += prose(
        "The current headline figures of gyrofuse, written from the committed `gyrofuse eval` "
        "reports; the full tables of every metric are in the Markdown written beside each report. "
        "Metrics as in the paper ([eval.md](eval.md#metrics-exactly))."
    )
    out += ["", "## Where they come from", ""]
    src_rows = []
    for rel, rep in reports.items():
        md = Path(rel).with_suffix(".md").name
        n = rep.method(GYRO)["samples"]
        what = f"`{rep.data}`" + (f", split {rep.split}" if rep.split else "")
        src_rows.append([f"[{Path(rel).name}]({Path(rel).name}) ([tables]({md}))", what,
                         str(n), WRITTEN_BY[rel]])
    out += table(["report", "data", "pairs", "written by"], src_rows)

    out += ["", "## Optical flow on the synthetic benchmark", ""]
    out += prose(
        f"AEPE (px) on the {synth.split} split, lower is better; the last column is the change of "
        f"the average against the gyro field ({GYRO}, {px(gyro_avg)} px)."
    ) + [""]
    groups = [
        (synth, ["identity"], "no motion"),
        (synth, [GYRO, "gyro-banded"], "gyro only"),
        (synth, IMAGE_ONLY, "image only"),
        (synth, GYRO_AND_IMAGE, "gyro + image, not a paper baseline"),
        (net, NET_FLOW + NET_HD, "the shipped network"),
    ]
    rows = []
    for rep, names, kind in groups:
        for name in names:
            cells = [px(rep.score(name, "aepe", c)) for c in cats]
            rows.append([name, kind] + cells + [change(rep.score(name, "aepe", "Avg"), gyro_avg)])
    out += table(["method", "kind"] + cats + ["Avg vs gyro"], rows)
    failed = [
        f"{name} {m['failures']} of {m['samples']}"
        for rep, names, _ in groups
        for name in names
        for m in [rep.method(name)]
        if m["failures"]
    ]
    if failed:
        out += [""] + prose("Pairs where a method gave no answer are scored as identity: "
                            + "; ".join(failed) + ".")

    out += ["", "The fused flow against the gyro field, per category (f32; int8 in brackets):", ""]
    rows = []
    for c in cats:
        g = synth.score(GYRO, "aepe", c)
        f32 = net.score("GyroFlow+ f32 flow", "aepe", c)
        i8 = net.score("GyroFlow+ int8 flow", "aepe", c)
        rows.append([c, px(g), f"{px(f32)} ({px(i8)})", f"{change(f32, g)} ({change(i8, g)})"])
    out += table(["category", "gyro field", "fused flow", "change"], rows)

    out += ["", "## Camera motion on the synthetic benchmark", ""]
    out += prose(
        "PME (px): the error of the homography a method gives (or one fitted to its flow) "
        "against the true camera motion, lower is better."
    ) + [""]
    rows = []
    for rep, name in [(synth, GYRO)] + [(net, n) for n in NET_HD + NET_FLOW]:
        cells = [px(rep.score(name, "pme", c)) for c in cats]
        rows.append([name] + cells + [change(rep.score(name, "pme", "Avg"),
                                             synth.score(GYRO, "pme", "Avg"))])
    out += table(["method"] + cats + ["Avg vs gyro"], rows)

    n_real = real.method(GYRO)["samples"]
    out += ["", "## The real recording", ""]
    out += prose(
        f"`{real.data}`, {n_real} pairs: frame a warped onto b by each method's motion, scored "
        "over the pixels that every method's mask keeps (no ground truth)."
    ) + [""]
    rows = []
    g_psnr = real.score(GYRO, "psnr", real_cat)
    for name, m in real.methods.items():
        rows.append([name, f"{real.score(name, 'psnr', real_cat):.3f}",
                     f"{real.score(name, 'psnr', real_cat) - g_psnr:+.2f} dB".replace("-", "−"),
                     f"{real.score(name, 'l1', real_cat):.3f}",
                     f"{100 * real.score(name, 'scored', real_cat):.2f}"])
    out += table(["method", "PSNR (dB)", "vs gyro", "L1 (0..255)", "scored pixels (%)"], rows)
    out += [""] + prose(
        "How the network got there, and what its learned layers do not yet do: "
        "[network.md](network.md#results-of-the-shipped-weights-and-what-their-learned-"
        "layers-do-not-learn), [network-log.md](network-log.md)."
    )
    return "\n".join(out) + "\n"


def splice(readme, block):
    """README.md's text with the lines between the markers replaced; None without markers."""
    lines = readme.split("\n")
    try:
        start, end = lines.index(BEGIN), lines.index(END)
    except ValueError:
        return None
    if end < start:
        return None
    return "\n".join(lines[:start] + block + lines[end + 1:])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 naming each output that differs")
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent,
                        help="the repository root (default: this script's parent folder)")
    args = parser.parse_args(argv)
    root = args.root

    try:
        reports = load(root)
        results = results_md(reports)
        block = readme_block(reports)
    except ReportError as err:
        print(f"scripts/results.py: {err}", file=sys.stderr)
        return 2

    readme_path = root / "README.md"
    readme = readme_path.read_text(encoding="utf-8")
    new_readme = splice(readme, block)
    if new_readme is None:
        print(f"scripts/results.py: README.md has no {BEGIN} … {END} lines to write between",
              file=sys.stderr)
        return 1
    results_path = root / "docs" / "results.md"
    old_results = results_path.read_text(encoding="utf-8") if results_path.exists() else None

    if args.check:
        stale = []
        if old_results != results:
            stale.append("docs/results.md")
        if new_readme != readme:
            stale.append("README.md (the results table)")
        for name in stale:
            print(f"scripts/results.py --check: {name} is stale: it differs from what "
                  f"{', '.join((SYNTH, NETWORK, REAL))} give; run python3 scripts/results.py",
                  file=sys.stderr)
        return 1 if stale else 0

    if old_results != results:
        results_path.write_text(results, encoding="utf-8")
    if new_readme != readme:
        readme_path.write_text(new_readme, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

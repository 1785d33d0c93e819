//! The evaluation report: per-sample scores of every method, their means per category and the
//! mean of the category means ("Avg"), as JSON (read back by `--compare`) and as Markdown
//! tables laid out like the paper's (one table per metric, rows = methods, columns =
//! categories then Avg). An absent metric is `null` in JSON and "–" in Markdown, never 0.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::dataset::malformed;
use crate::error::EvalError;
use crate::sequence::SequenceSync;

/// The value of `format` in every report.
pub const FORMAT: &str = "gyrofuse-eval";
/// The report version.
pub const VERSION: u32 = 1;

/// A metric's key in the JSON, its table title, and whether it is a share (shown in %).
#[derive(Clone, Copy, Debug)]
pub struct Metric {
    /// JSON key.
    pub key: &'static str,
    /// Markdown title.
    pub title: &'static str,
    /// A share in 0..=1, printed as a percentage.
    pub share: bool,
    /// Whether lower is better (for the reader; printed in the title).
    pub lower_is_better: bool,
}

/// The dataset metrics, in table order.
pub const DATASET_METRICS: [Metric; 8] = [
    Metric { key: "aepe", title: "Optical flow AEPE (px)", share: false, lower_is_better: true },
    Metric {
        key: "aepe_static",
        title: "Optical flow AEPE, static scene (px)",
        share: false,
        lower_is_better: true,
    },
    Metric {
        key: "aepe_moving",
        title: "Optical flow AEPE, moving objects (px)",
        share: false,
        lower_is_better: true,
    },
    Metric { key: "pck1", title: "Optical flow PCK-1px (%)", share: true, lower_is_better: false },
    Metric { key: "pck5", title: "Optical flow PCK-5px (%)", share: true, lower_is_better: false },
    Metric { key: "pme", title: "Homography PME (px)", share: false, lower_is_better: true },
    Metric {
        key: "pme_pck1",
        title: "Homography PCK-1px, matched points (%)",
        share: true,
        lower_is_better: false,
    },
    Metric {
        key: "camera_epe",
        title: "Camera-motion field EPE (px)",
        share: false,
        lower_is_better: true,
    },
];

/// The real-recording metrics, in table order.
pub const REAL_METRICS: [Metric; 4] = [
    Metric {
        key: "psnr",
        title: "PSNR over the common mask, frame a warped onto b (dB)",
        share: false,
        lower_is_better: false,
    },
    Metric {
        key: "l1",
        title: "L1 over the common mask, frame a warped onto b (0..255)",
        share: false,
        lower_is_better: true,
    },
    Metric {
        key: "scored",
        title: "Scored pixels, common to every method's mask (% of the frame)",
        share: true,
        lower_is_better: false,
    },
    Metric {
        key: "coverage",
        title: "The method's own mask (% of the frame)",
        share: true,
        lower_is_better: false,
    },
];

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// `dataset`, `sequence` or `real`.
    pub mode: String,
    /// The dataset folder or the log scored.
    pub data: String,
    /// The split scored (dataset mode).
    pub split: Option<String>,
    /// Column order: categories (or `real`).
    pub categories: Vec<String>,
    /// Metric keys in table order.
    pub metrics: Vec<String>,
    /// One entry per method, in the order given.
    pub methods: Vec<MethodReport>,
    /// Sequence mode with a `-synced` method: each sequence's sync against its truth, in index
    /// order (absent otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sequences: Vec<SequenceSync>,
}

/// One method's scores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodReport {
    /// Its name.
    pub name: String,
    /// identity, gyro, flow or homography.
    pub kind: String,
    /// Where its predictions come from.
    pub details: Option<String>,
    /// Samples scored.
    pub samples: usize,
    /// Samples without a prediction (scored as identity).
    pub failures: usize,
    /// A `-synced` method on sequences: samples whose sequence's sync refused, so scored with
    /// the declared recording's field (absent for every other method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallbacks: Option<usize>,
    /// Metric → how many per-sample values were not finite (a PSNR of identical pixels), so
    /// left out of the means and written `null`; only metrics with some.
    #[serde(default)]
    pub non_finite: BTreeMap<String, usize>,
    /// Metric → column (category or `Avg`) → mean; `None` where absent.
    pub scores: BTreeMap<String, BTreeMap<String, Option<f64>>>,
    /// Every sample's scores, in index order; empty in a summary ([`Report::summary`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_sample: Vec<SampleScores>,
}

/// One sample's scores under one method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleScores {
    /// `sample_<N>`, `sequence_<S>/pair_<k>` or (real mode) `pair_<N>`.
    pub sample: String,
    /// Its category.
    pub category: String,
    /// Why the method had no prediction (then scored as identity).
    pub failure: Option<String>,
    /// Why a `-synced` method used the declared recording instead (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
    /// Metric → value; `None` where the sample lacks what the metric needs.
    pub values: BTreeMap<String, Option<f64>>,
}

impl MethodReport {
    /// Aggregates `per_sample` over `categories`: the mean per category over samples that have
    /// the metric, then `Avg`, the mean of the category means that exist. A non-finite value
    /// is counted in `non_finite`, made `None` and left out of the means.
    pub fn aggregate(
        name: String,
        kind: String,
        details: Option<String>,
        metrics: &[Metric],
        categories: &[String],
        mut per_sample: Vec<SampleScores>,
    ) -> Self {
        let mut non_finite = BTreeMap::new();
        for s in &mut per_sample {
            for (key, value) in &mut s.values {
                if value.is_some_and(|v| !v.is_finite()) {
                    *value = None;
                    *non_finite.entry(key.clone()).or_insert(0) += 1;
                }
            }
        }
        let mut scores = BTreeMap::new();
        for m in metrics {
            let mut row = BTreeMap::new();
            let mut means = Vec::new();
            for c in categories {
                let values: Vec<f64> = per_sample
                    .iter()
                    .filter(|s| &s.category == c)
                    .filter_map(|s| s.values.get(m.key).copied().flatten())
                    .collect();
                let mean =
                    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64);
                means.extend(mean);
                row.insert(c.clone(), mean);
            }
            let avg = (!means.is_empty()).then(|| means.iter().sum::<f64>() / means.len() as f64);
            row.insert("Avg".to_string(), avg);
            scores.insert(m.key.to_string(), row);
        }
        let failures = per_sample.iter().filter(|s| s.failure.is_some()).count();
        Self {
            name,
            kind,
            details,
            samples: per_sample.len(),
            failures,
            fallbacks: None,
            non_finite,
            scores,
            per_sample,
        }
    }
}

impl Report {
    /// The report without its per-sample records: the means, counts and metadata only (what
    /// docs/ keeps; the per-sample records of a benchmark run are megabytes).
    pub fn summary(&self) -> Self {
        let methods = self
            .methods
            .iter()
            .map(|m| MethodReport { per_sample: Vec::new(), ..m.clone() })
            .collect();
        Self { methods, ..self.clone() }
    }

    /// Reads a report written by [`Report::save`].
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        let bytes = gyrofuse_io::read_file(path)?;
        let report: Self = serde_json::from_slice(&bytes)
            .map_err(|e| malformed(path, format!("not a gyrofuse eval report: {e}")))?;
        if report.format != FORMAT || report.version != VERSION {
            return Err(malformed(
                path,
                format!(
                    "format {:?} version {}, expected {FORMAT} {VERSION}",
                    report.format, report.version
                ),
            ));
        }
        Ok(report)
    }

    /// Writes the report as pretty JSON.
    pub fn save(&self, path: &Path) -> Result<(), EvalError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| malformed(path, format!("report: {e}")))?
            + "\n";
        Ok(gyrofuse_io::write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?)
    }

    /// The Markdown tables of this report.
    pub fn markdown(&self) -> String {
        compare_markdown(std::slice::from_ref(self))
    }
}

/// The metric description of a key, from either list.
fn metric(key: &str) -> Metric {
    DATASET_METRICS.iter().chain(&REAL_METRICS).copied().find(|m| m.key == key).unwrap_or(Metric {
        key: "",
        title: "",
        share: false,
        lower_is_better: true,
    })
}

/// Several reports side by side: one table per metric (rows = every report's methods, columns =
/// the union of their categories, then Avg), preceded by a table of sample and failure counts.
pub fn compare_markdown(reports: &[Report]) -> String {
    let mut categories: Vec<String> = Vec::new();
    let mut metrics: Vec<String> = Vec::new();
    for r in reports {
        for c in &r.categories {
            if !categories.contains(c) {
                categories.push(c.clone());
            }
        }
        for m in &r.metrics {
            if !metrics.contains(m) {
                metrics.push(m.clone());
            }
        }
    }
    let categories = crate::dataset::category_order(categories.iter().map(String::as_str));
    let rows: Vec<&MethodReport> = reports.iter().flat_map(|r| &r.methods).collect();
    let mut out = String::new();
    let sources: Vec<&str> = reports.iter().map(|r| r.data.as_str()).collect();
    let _ = writeln!(out, "# gyrofuse eval\n\nData: {}\n", sources.join("; "));
    // Sequence reports add a column, so that pair reports' tables stay as they were.
    let sequences = reports.iter().any(|r| r.mode == "sequence");
    let _ = writeln!(
        out,
        "| method | kind | samples | failures (scored as identity) | non-finite values left out |{}\n|---|---|---|---|---|{}",
        if sequences { " sync refused (declared field used) |" } else { "" },
        if sequences { "---|" } else { "" }
    );
    for m in &rows {
        let left_out: Vec<String> = m.non_finite.iter().map(|(k, n)| format!("{k}: {n}")).collect();
        let left_out = if left_out.is_empty() { "0".to_string() } else { left_out.join(", ") };
        let fallbacks = match (sequences, m.fallbacks) {
            (false, _) => String::new(),
            (true, Some(n)) => format!(" {n} |"),
            (true, None) => " – |".to_string(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {left_out} |{fallbacks}",
            m.name, m.kind, m.samples, m.failures
        );
    }
    for key in &metrics {
        let info = metric(key);
        let better = if info.lower_is_better { "lower is better" } else { "higher is better" };
        let title = if info.title.is_empty() { key.as_str() } else { info.title };
        let _ = writeln!(out, "\n## {title}, {better}\n");
        let _ = writeln!(out, "| method | {} | Avg |", categories.join(" | "));
        let _ = writeln!(out, "|---|{}---|", "---|".repeat(categories.len()));
        for m in &rows {
            let row = m.scores.get(key);
            let cell = |c: &str| match row.and_then(|r| r.get(c)).copied().flatten() {
                Some(v) if info.share => format!("{:.2}", 100.0 * v),
                Some(v) => format!("{v:.3}"),
                None => "–".to_string(),
            };
            let cells: Vec<String> = categories.iter().map(|c| cell(c)).collect();
            let _ = writeln!(out, "| {} | {} | {} |", m.name, cells.join(" | "), cell("Avg"));
        }
    }
    for r in reports.iter().filter(|r| !r.sequences.is_empty()) {
        out.push_str(&sync_markdown(&r.sequences));
    }
    out
}

/// The table of each sequence's sync against its truth.
pub fn sync_markdown(sequences: &[SequenceSync]) -> String {
    let mut out = String::new();
    let refused = sequences.iter().filter(|s| s.refused.is_some()).count();
    let seconds: f64 = sequences.iter().map(|s| s.seconds).sum();
    let model = sequences.first().map_or("", |s| s.model.as_str());
    let _ = writeln!(
        out,
        "\n## Sync per sequence ({model} model): {refused} of {} refused, {seconds:.1} s of syncing\n",
        sequences.len()
    );
    // The accepted estimates' errors: median, 95th percentile (nearest rank) and worst.
    let mut offsets: Vec<f64> =
        sequences.iter().filter_map(|s| s.offset_error_ns).map(|e| e.abs() as f64 * 1e-6).collect();
    let mut readouts: Vec<f64> =
        sequences.iter().filter_map(|s| s.readout_error_pct).map(f64::abs).collect();
    if let (Some(o), Some(r)) = (spread(&mut offsets), spread(&mut readouts)) {
        let _ = writeln!(
            out,
            "Accepted: |offset error| median {:.3} ms, 95th percentile {:.3}, worst {:.3}; |readout error| median {:.2} %, worst {:.2} %.\n",
            o.0, o.1, o.2, r.0, r.2
        );
    }
    let _ = writeln!(
        out,
        "| sequence | category | offset error (ms) | readout error (%) | declared: offset error (ms), readout error (%) | pairs used / fed | points | time (s) | refused |\n|---|---|---|---|---|---|---|---|---|"
    );
    let ms = |ns: i64| format!("{:+.3}", ns as f64 * 1e-6);
    for s in sequences {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {}, {:+.2} | {} / {} | {} | {:.2} | {} |",
            s.sequence,
            s.category,
            s.offset_error_ns.map_or("–".to_string(), ms),
            s.readout_error_pct.map_or("–".to_string(), |p| format!("{p:+.2}")),
            ms(s.declared_offset_error_ns),
            s.declared_readout_error_pct,
            s.pairs_used,
            s.pairs,
            s.points_used,
            s.seconds,
            s.refused.as_deref().unwrap_or("no"),
        );
    }
    out
}

/// Median, 95th percentile (nearest rank) and largest of `values`, or `None` when empty.
fn spread(values: &mut [f64]) -> Option<(f64, f64, f64)> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return None;
    }
    let at = |q: f64| values.get(((q * n as f64).ceil() as usize).clamp(1, n) - 1).copied();
    let median = if n % 2 == 1 {
        values.get(n / 2).copied()?
    } else {
        (values.get(n / 2 - 1).copied()? + values.get(n / 2).copied()?) / 2.0
    };
    Some((median, at(0.95)?, *values.last()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sync_spread_is_median_nearest_rank_95th_and_worst() {
        assert_eq!(spread(&mut []), None);
        assert_eq!(spread(&mut [3.0, 1.0, 2.0]), Some((2.0, 3.0, 3.0)));
        assert_eq!(spread(&mut [4.0, 1.0, 3.0, 2.0]), Some((2.5, 4.0, 4.0)));
        // 20 values: the 95th percentile's nearest rank is the 19th.
        let mut twenty: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(spread(&mut twenty), Some((10.5, 19.0, 20.0)));
    }

    fn sample(name: &str, category: &str, aepe: f64) -> SampleScores {
        let values = BTreeMap::from([("aepe".to_string(), Some(aepe))]);
        SampleScores {
            sample: name.into(),
            category: category.into(),
            failure: None,
            fallback: None,
            values,
        }
    }

    #[test]
    fn a_summary_keeps_the_means_and_reads_back_without_per_sample_records() {
        let categories = vec!["RE".to_string(), "Fog".to_string()];
        let per_sample = vec![
            sample("sample_0", "RE", 1.0),
            sample("sample_1", "RE", 3.0),
            sample("sample_2", "Fog", 6.0),
        ];
        let method = MethodReport::aggregate(
            "m".into(),
            "flow".into(),
            None,
            &DATASET_METRICS,
            &categories,
            per_sample,
        );
        let report = Report {
            format: FORMAT.into(),
            version: VERSION,
            mode: "dataset".into(),
            data: "bench".into(),
            split: Some("test".into()),
            categories,
            metrics: vec!["aepe".into()],
            methods: vec![method],
            sequences: Vec::new(),
        };
        let summary = report.summary();
        assert!(summary.methods[0].per_sample.is_empty());
        // Means by hand: RE (1 + 3) / 2 = 2, Fog 6, Avg of the category means 4.
        let aepe = &summary.methods[0].scores["aepe"];
        assert_eq!((aepe["RE"], aepe["Fog"], aepe["Avg"]), (Some(2.0), Some(6.0), Some(4.0)));
        assert_eq!(summary.methods[0].samples, 3);
        let text = serde_json::to_string(&summary).unwrap();
        assert!(!text.contains("per_sample"), "{text}");
        let back: Report = serde_json::from_str(&text).unwrap();
        assert_eq!(back, summary);
        assert_eq!(summary.markdown(), report.markdown(), "the tables come from the means alone");
    }
}

//! Where tract spends the time of one network run: every node of the optimised plan timed
//! (tract's `SimpleState::run_plan_with_eval`), summed per operator kind. The diagnostic behind
//! `gyrofuse bench-network` and the search for tract's fastest form of the network
//! (docs/runtime.md#speed). Inputs are deterministic pseudo-random frames and a smooth gyro
//! field at the network's size: the cost of every operator here does not depend on the values.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use tract_onnx::prelude::*;
use tract_onnx::tract_core::plan::{SimpleState, eval};

use crate::error::RuntimeError;
use crate::model::FlowModel;

/// The time of one node, or of every node of one operator kind.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeTime {
    /// The node's name (a per-kind entry: the kind again).
    pub name: String,
    /// The operator's name as tract prints it (`Conv`, `OptMatMul`, `Gather`, ...), without
    /// its parameters.
    pub op: String,
    /// Nodes counted (1 for a node).
    pub nodes: usize,
    /// Median over the runs of the time spent in them.
    pub time: Duration,
}

/// One run's timings: the whole run and every node.
#[derive(Clone, Debug, Default)]
pub struct RunProfile {
    /// Wall time of the whole run, median over the runs.
    pub total: Duration,
    /// Every node, slowest first (median over the runs).
    pub nodes: Vec<NodeTime>,
    /// Per operator kind, slowest first.
    pub kinds: Vec<NodeTime>,
}

/// The median of `v` (not empty).
fn median(v: &mut [Duration]) -> Duration {
    v.sort();
    v.get(v.len() / 2).copied().unwrap_or_default()
}

/// The network's inputs at its size: frames of a fixed xorshift sequence in [0, 1), a gyro field
/// of a small rotation-like motion, px.
fn inputs(w: usize, h: usize) -> Result<TVec<TValue>, RuntimeError> {
    let mut state = 0x9E37_79B9u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    let a: Vec<f32> = (0..3 * w * h).map(|_| next()).collect();
    let b: Vec<f32> = (0..3 * w * h).map(|_| next()).collect();
    let mut g = vec![0.0f32; 2 * w * h];
    for y in 0..h {
        for x in 0..w {
            g[y * w + x] = 1.5 + 0.002 * (y as f32 - h as f32 / 2.0);
            g[w * h + y * w + x] = -0.8 - 0.002 * (x as f32 - w as f32 / 2.0);
        }
    }
    let tensor = |shape: [usize; 4], data: &[f32]| {
        Tensor::from_shape(&shape, data)
            .map(IntoTValue::into_tvalue)
            .map_err(|e| RuntimeError::Run(format!("{e:#}")))
    };
    Ok(tvec![tensor([1, 3, h, w], &a)?, tensor([1, 3, h, w], &b)?, tensor([1, 2, h, w], &g)?])
}

/// Runs the network `runs` times (after one warm-up run) timing every node; `runs` ≥ 1.
pub fn profile(model: &FlowModel, runs: usize) -> Result<RunProfile, RuntimeError> {
    let (w, h) = (model.info().input_width, model.info().input_height);
    let plan = model.plan();
    let mut state = SimpleState::new(plan).map_err(|e| RuntimeError::Run(format!("{e:#}")))?;
    let mut per_node: BTreeMap<usize, (String, String, Vec<Duration>)> = BTreeMap::new();
    let mut totals = Vec::new();
    let feed = inputs(w, h)?;
    for run in 0..=runs.max(1) {
        let mut times: Vec<(usize, String, String, Duration)> = Vec::new();
        let t0 = Instant::now();
        state
            .run_plan_with_eval(feed.clone(), |ctx, op_state, node, input| {
                let t = Instant::now();
                let out = eval(ctx, op_state, node, input);
                let op = node.op.name().split(['(', '<']).next().unwrap_or_default().to_string();
                times.push((node.id, node.name.clone(), op, t.elapsed()));
                out
            })
            .map_err(|e| RuntimeError::Run(format!("{e:#}")))?;
        if run == 0 {
            continue; // warm-up
        }
        totals.push(t0.elapsed());
        for (id, name, op, t) in times {
            per_node.entry(id).or_insert_with(|| (name, op, Vec::new())).2.push(t);
        }
    }
    let mut nodes: Vec<NodeTime> = per_node
        .into_values()
        .map(|(name, op, mut t)| NodeTime { name, op, nodes: 1, time: median(&mut t) })
        .collect();
    nodes.sort_by_key(|n| std::cmp::Reverse(n.time));
    let mut kinds: BTreeMap<String, NodeTime> = BTreeMap::new();
    for n in &nodes {
        let k = kinds.entry(n.op.clone()).or_insert_with(|| NodeTime {
            name: n.op.clone(),
            op: n.op.clone(),
            nodes: 0,
            time: Duration::ZERO,
        });
        k.nodes += 1;
        k.time += n.time;
    }
    let mut kinds: Vec<NodeTime> = kinds.into_values().collect();
    kinds.sort_by_key(|k| std::cmp::Reverse(k.time));
    Ok(RunProfile { total: median(&mut totals), nodes, kinds })
}

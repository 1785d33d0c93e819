//! Where loading a graph spends its time: tract's phases one by one (parse, inference model,
//! typed, decluttered, optimised, runnable), the node count after each and the decluttered
//! graph's most frequent ops; with `--nnef`, the same decluttered graph written as tract's NNEF
//! and read and optimised back, to see whether shipping NNEF would load faster.
//!
//! ```sh
//! cargo run --release -p gyrofuse-runtime --example load_phases -- \
//!     model/weights/gyroflow-mobile-f32.onnx [WIDTH HEIGHT] [--nnef]
//! ```
//!
//! A measurement for docs/runtime.md, not a test: times vary with the machine and its load.

use std::collections::BTreeMap;
use std::time::Instant;

use gyrofuse_runtime::INPUTS;
use tract_onnx::prelude::*;

fn main() -> TractResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let nnef = args.iter().any(|a| a == "--nnef");
    let positional: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let Some(path) = positional.first() else {
        eprintln!("usage: load_phases MODEL.onnx [WIDTH HEIGHT] [--nnef]");
        std::process::exit(2);
    };
    let size = |i: usize, default: usize| -> usize {
        positional.get(i).and_then(|v| v.parse().ok()).unwrap_or(default)
    };
    let (w, h) = (size(1, 384), size(2, 288));

    let clock = Instant::now();
    let bytes = std::fs::read(path)?;
    let onnx = tract_onnx::onnx();
    let proto = onnx.proto_model_for_read(&mut &bytes[..])?;
    report("parse", clock, None);
    let clock = Instant::now();
    let model = onnx.model_for_proto_model(&proto)?;
    report("inference model", clock, Some(model.nodes().len()));
    let mut model = model.with_input_names(INPUTS)?;
    for (i, channels) in [3, 3, 2].into_iter().enumerate() {
        let shape = tvec![1, channels, h, w];
        model.set_input_fact(i, InferenceFact::dt_shape(f32::datum_type(), shape))?;
    }
    let clock = Instant::now();
    let typed = model.into_typed()?;
    report("typed", clock, Some(typed.nodes().len()));
    let clock = Instant::now();
    let decluttered = typed.into_decluttered()?;
    report("decluttered", clock, Some(decluttered.nodes().len()));
    let mut ops = BTreeMap::<String, usize>::new();
    for node in decluttered.nodes() {
        *ops.entry(node.op.name().to_string()).or_default() += 1;
    }
    let mut ops: Vec<(String, usize)> = ops.into_iter().collect();
    ops.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
    let top: Vec<String> = ops.iter().take(12).map(|(op, n)| format!("{op} {n}")).collect();
    println!("decluttered ops: {}", top.join(", "));
    let clock = Instant::now();
    let optimised = decluttered.clone().into_optimized()?;
    report("optimised", clock, Some(optimised.nodes().len()));
    let clock = Instant::now();
    let _plan = optimised.into_runnable()?;
    report("runnable", clock, None);

    if nnef {
        let nnef = tract_nnef::nnef().with_onnx();
        let clock = Instant::now();
        let mut tar = Vec::new();
        nnef.write_to_tar(&decluttered, &mut tar)?;
        report(&format!("NNEF written ({} bytes)", tar.len()), clock, None);
        let clock = Instant::now();
        let read = nnef.model_for_read(&mut &tar[..])?;
        report("NNEF read", clock, Some(read.nodes().len()));
        let clock = Instant::now();
        let optimised = read.into_optimized()?;
        report("NNEF optimised", clock, Some(optimised.nodes().len()));
    }
    Ok(())
}

fn report(phase: &str, since: Instant, nodes: Option<usize>) {
    let ms = since.elapsed().as_secs_f64() * 1e3;
    match nodes {
        Some(n) => println!("{phase:<32} {ms:>8.0} ms  {n} nodes"),
        None => println!("{phase:<32} {ms:>8.0} ms"),
    }
}

//! Prints the accuracy figures of `docs/accuracy.md` as Markdown tables: the integrators and
//! the field modes against a known continuous trajectory.
//!
//! ```text
//! cargo run --release -p gyrofuse-core --example accuracy
//! ```
//!
//! The harness (trajectory, sampling, RK4 reference, bounds) is the one `tests/accuracy.rs`
//! checks, included from there so the printed figures and the tested bounds cannot drift
//! apart.

// The test file's harness also holds what only its tests use.
#[allow(dead_code)]
#[path = "../tests/accuracy.rs"]
mod accuracy;

use accuracy::{
    F32_FIELD_PX, FRAME_PERIOD_NS, GYRO_RATES_HZ, Physics, REFERENCE_STEP_NS, SKEW_NS, Scenario,
    Stats, Trajectory, bilinear, distance, field, field_difference, flow, grid, homography,
    patch_errors, reference_field,
};
use gyrofuse_core::rotation;
use gyrofuse_core::{
    FieldDirection, FieldMode, FieldSettings, Integrator, PatchAnchor, PatchHomographies,
    PatchLayout, RateModel,
};

/// Frame pairs measured (6.7 s of video).
const PAIRS: usize = 200;

const OFFICIAL: Integrator = Integrator::Official;
const ZOH: Integrator = Integrator::Exact(RateModel::ZeroOrderHold);
const LINEAR: Integrator = Integrator::Exact(RateModel::Linear);

fn main() {
    let trajectory = Trajectory::hand_shake();
    let physics = Physics::of(&trajectory);
    let skew_s = SKEW_NS as f64 * 1e-9;
    let scenarios: Vec<Scenario> =
        GYRO_RATES_HZ.iter().map(|&rate| Scenario::new(trajectory, rate, PAIRS, SKEW_NS)).collect();
    let first = &scenarios[0];

    println!("# gyrofuse accuracy against a continuous trajectory\n");
    println!(
        "{PAIRS} frame pairs, frame period {:.3} ms, readout {:.3} ms, 14 patches; trajectory bounds \
         Ω = {:.2} rad/s, Ω′ = {:.1} rad/s², Ω″ = {:.0} rad/s³; px per rad of rotation error ≤ {:.0}.\n",
        FRAME_PERIOD_NS as f64 * 1e-6,
        SKEW_NS as f64 * 1e-6,
        physics.rate,
        physics.accel,
        physics.jerk,
        physics.px_per_rad(),
    );

    // The reference: RK4 at several steps, each compared with half its step.
    println!("## Reference convergence\n");
    println!(
        "Largest change of any patch rotation G_ref (all pairs, 14 patches) when the RK4 step is halved.\n"
    );
    println!("| RK4 step | max change (rad) |");
    println!("|---:|---:|");
    let layout = PatchLayout::new(14, PatchAnchor::BandStart).expect("14 patches are valid");
    let mut coarse = first.references(80_000.0);
    for step in [40_000.0, 20_000.0, REFERENCE_STEP_NS, 5_000.0] {
        let fine = first.references(step);
        let mut change: f64 = 0.0;
        for (((a, b), c), f) in first.pairs().zip(&coarse).zip(&fine) {
            for n in 0..layout.count() {
                let u = layout.fraction(n);
                change = change
                    .max(rotation::angle(&(c.row(a, b, u, 0.0).inverse() * f.row(a, b, u, 0.0))));
            }
        }
        println!("| {} µs → {} µs | {change:.1e} |", 2.0 * step * 1e-3, step * 1e-3);
        coarse = fine;
    }
    let tracks = first.references(REFERENCE_STEP_NS);
    println!("\nThe figures below use the {} µs reference.\n", REFERENCE_STEP_NS * 1e-3);

    // Integrators, per patch.
    println!("## Integrators: per-patch homographies against the reference\n");
    println!(
        "`PatchHomographies::compute`, 14 patches at the band starts, every pair; end-point error of \
         K G K⁻¹ against K G_ref K⁻¹ over a 51 × 51 grid spanning the 800 × 600 image (corners included), \
         and the angle of G G_refᵀ. The bound is the derived one (`Physics` in `core/tests/accuracy.rs`).\n"
    );
    println!(
        "| gyro rate | integrator | max px | mean px | max µrad | mean µrad | bound µrad | bound px |"
    );
    println!("|---:|---|---:|---:|---:|---:|---:|---:|");
    let points = grid(51, 51);
    for scenario in &scenarios {
        let rate = 1e9 / scenario.sample_period_ns;
        let t = scenario.sample_period_ns;
        let cases = [(OFFICIAL, 0.0), (ZOH, 0.0), (LINEAR, 0.0), (ZOH, -0.5 * t)];
        let errors = patch_errors(scenario, &tracks, &cases, layout, &points);
        let names = ["Official", "Exact(ZOH)", "Exact(Linear)", "Exact(ZOH) vs ref delayed T/2"];
        let bounds = [
            None,
            None,
            Some(physics.linear_bound(t * 1e-9)),
            Some(physics.zoh_delay_bound(t * 1e-9)),
        ];
        for ((name, e), bound) in names.iter().zip(&errors).zip(bounds) {
            let (b_rad, b_px) = match bound {
                Some(b) => (format!("{:.2}", b * 1e6), format!("{:.4}", b * physics.px_per_rad())),
                None => ("".into(), "".into()),
            };
            println!(
                "| {rate:.0} Hz | {name} | {:.4} | {:.4} | {:.2} | {:.2} | {b_rad} | {b_px} |",
                e.px.max,
                e.px.mean(),
                e.rad.max * 1e6,
                e.rad.mean() * 1e6
            );
        }
    }

    // The authors' order of factors alone: Official against Exact(ZOH), same samples.
    println!("\n### Order of factors: Official against Exact(ZOH)\n");
    println!("Same held rates, factors composed in the authors' order instead of time order.\n");
    println!("| gyro rate | max px | mean px | max µrad | mean µrad |");
    println!("|---:|---:|---:|---:|---:|");
    for scenario in &scenarios {
        let (mut px, mut rad) = (Stats::default(), Stats::default());
        for (a, b) in scenario.pairs() {
            let compute = |integrator| {
                PatchHomographies::compute(
                    &scenario.history,
                    &scenario.camera,
                    integrator,
                    layout,
                    a,
                    b,
                )
                .expect("the history covers every pair")
            };
            let (official, zoh) = (compute(OFFICIAL), compute(ZOH));
            for (g, g_zoh) in official.rotations().iter().zip(zoh.rotations()) {
                rad.add(rotation::angle(&(g.inverse() * g_zoh)));
                let (h, h_zoh) = (homography(g), homography(g_zoh));
                for &(x, y) in &points {
                    let ((u, v), (uz, vz)) = (flow(&h, x, y), flow(&h_zoh, x, y));
                    px.add(distance(u - uz, v - vz));
                }
            }
        }
        let rate = 1e9 / scenario.sample_period_ns;
        println!(
            "| {rate:.0} Hz | {:.4} | {:.4} | {:.2} | {:.2} |",
            px.max,
            px.mean(),
            rad.max * 1e6,
            rad.mean() * 1e6
        );
    }

    // Field modes and whole pipelines, on every pixel.
    let modes: [(&str, FieldMode, PatchAnchor); 5] = [
        ("Banded, band start", FieldMode::Banded, PatchAnchor::BandStart),
        ("Banded, band centre", FieldMode::Banded, PatchAnchor::BandCenter),
        ("Slerp, band start", FieldMode::Slerp, PatchAnchor::BandStart),
        ("Slerp, band centre", FieldMode::Slerp, PatchAnchor::BandCenter),
        ("PerRow", FieldMode::PerRow, PatchAnchor::BandStart),
    ];
    let settings = |integrator, mode, anchor| FieldSettings {
        integrator,
        layout: PatchLayout::new(14, anchor).expect("14 patches are allowed"),
        mode,
        ..FieldSettings::default()
    };
    let forward = FieldDirection::Forward;
    // [rate][integrator][mode]: against the reference's per-row field, and against `PerRow` of
    // the same integrator.
    let mut vs_reference = [[[Stats::default(); 5]; 3]; 3];
    let mut vs_per_row = [[[Stats::default(); 5]; 3]; 3];
    let integrators = [(OFFICIAL, "Official"), (ZOH, "Exact(ZOH)"), (LINEAR, "Exact(Linear)")];
    for (r, scenario) in scenarios.iter().enumerate() {
        for ((a, b), track) in scenario.pairs().zip(&tracks) {
            let reference = reference_field(track, a, b);
            for (i, &(integrator, _)) in integrators.iter().enumerate() {
                let per_row = field(
                    scenario,
                    &settings(integrator, FieldMode::PerRow, PatchAnchor::BandStart),
                    a,
                    b,
                    forward,
                );
                for (m, &(_, mode, anchor)) in modes.iter().enumerate() {
                    let f = if mode == FieldMode::PerRow {
                        per_row.clone()
                    } else {
                        field(scenario, &settings(integrator, mode, anchor), a, b, forward)
                    };
                    vs_reference[r][i][m].merge(&field_difference(&f, &reference));
                    vs_per_row[r][i][m].merge(&field_difference(&f, &per_row));
                }
            }
        }
    }

    println!("\n## Field modes at 1 kHz, Exact(Linear)\n");
    println!(
        "`write_field` at level 0, every pixel of every pair; end-point difference against the \
         `PerRow` field of the same integrator and against the reference's per-row field (row y at \
         readout fraction y/600, f64). The bound (against `PerRow`) is the derived one, f32 rounding \
         included.\n"
    );
    println!(
        "| mode | vs PerRow max px | vs PerRow mean px | bound px | vs reference max px | vs reference mean px |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    let slack = 4.0 * physics.linear_bound(1e-3);
    for (m, &(name, mode, anchor)) in modes.iter().enumerate() {
        let layout = PatchLayout::new(14, anchor).expect("14 patches are allowed");
        let bound = match mode {
            FieldMode::Banded => Some(physics.banded_bound(&layout, skew_s)),
            FieldMode::Slerp => Some(physics.slerp_bound(&layout, skew_s)),
            FieldMode::PerRow => None,
        };
        let bound = bound.map_or(String::new(), |b| {
            format!("{:.3}", (b + slack) * physics.px_per_rad() + 2.0 * F32_FIELD_PX)
        });
        let (p, q) = (&vs_per_row[2][2][m], &vs_reference[2][2][m]);
        println!(
            "| {name} | {:.4} | {:.4} | {bound} | {:.4} | {:.4} |",
            p.max,
            p.mean(),
            q.max,
            q.mean()
        );
    }

    println!("\n## Whole pipelines against the reference field\n");
    println!(
        "Integrator × mode, end-point error against the reference's per-row field, max / mean px.\n"
    );
    println!("| integrator | mode | 200 Hz | 412 Hz | 1000 Hz |");
    println!("|---|---|---:|---:|---:|");
    for (i, &(_, iname)) in integrators.iter().enumerate() {
        for (m, &(mname, _, _)) in modes.iter().enumerate() {
            let cells: Vec<String> = (0..3)
                .map(|r| {
                    format!(
                        "{:.4} / {:.4}",
                        vs_reference[r][i][m].max,
                        vs_reference[r][i][m].mean()
                    )
                })
                .collect();
            println!("| {iname} | {mname} | {} |", cells.join(" | "));
        }
    }

    // Round trip forward then backward, 1 kHz, Exact(Linear), Slerp.
    println!("\n## Backward fields: forward then backward round trip\n");
    println!(
        "|F(p) + B(p + F(p))| with B sampled bilinearly, over pixels every 4 px whose image lies \
         inside the frame; 1 kHz, Exact(Linear), Slerp at band starts.\n"
    );
    println!("| shutter | backward field | max px | mean px |");
    println!("|---|---|---:|---:|");
    for (shutter, skew_ns) in [("rolling (33.3 ms)", SKEW_NS), ("global", 0)] {
        let scenario = Scenario::new(trajectory, 1000.0, PAIRS, skew_ns);
        let s = settings(LINEAR, FieldMode::Slerp, PatchAnchor::BandStart);
        let mut stats = [Stats::default(); 2];
        for (a, b) in scenario.pairs() {
            let f = field(&scenario, &s, a, b, forward);
            for (k, dir) in
                [FieldDirection::Backward, FieldDirection::NegatedForward].into_iter().enumerate()
            {
                let back = field(&scenario, &s, a, b, dir);
                for y in (0..accuracy::HEIGHT).step_by(4) {
                    for x in (0..accuracy::WIDTH).step_by(4) {
                        let i = (y * accuracy::WIDTH + x) * 2;
                        let (u, v) = (f64::from(f[i]), f64::from(f[i + 1]));
                        let (qx, qy) = (x as f64 + u, y as f64 + v);
                        let inside = (0.0..=(accuracy::WIDTH - 1) as f64).contains(&qx)
                            && (0.0..=(accuracy::HEIGHT - 1) as f64).contains(&qy);
                        if inside {
                            let (bu, bv) = bilinear(&back, qx, qy);
                            stats[k].add(distance(u + bu, v + bv));
                        }
                    }
                }
            }
        }
        for (name, st) in ["Backward", "NegatedForward"].iter().zip(&stats) {
            println!("| {shutter} | {name} | {:.4} | {:.4} |", st.max, st.mean());
        }
    }

    // The model's own floor, from the reference alone.
    println!(
        "\n## Outside the model: same-row pairing against the exact rolling-shutter correspondence\n"
    );
    println!(
        "The paper's H_n pairs row y of frame a with row y of frame b. A point of frame a's row y_a is \
         really seen in frame b at the row y_b it lands on, exposed at t_b(y_b): the fixed point of \
         q = π(K G(t_a(y_a), t_b(q_y)) K⁻¹ p), solved here by iteration on the reference (each step \
         contracts by f Ω skew / H ≈ 0.07). Grid of 51 × 51 points of frame a whose image lies in frame b.\n"
    );
    let mut floor = Stats::default();
    let height = accuracy::HEIGHT as f64;
    for ((a, b), track) in first.pairs().zip(&tracks) {
        for &(x, y) in &points {
            let t_a = track.time(a, y / height, 0.0);
            let same_row =
                flow(&homography(&track.rotation(t_a, track.time(b, y / height, 0.0))), x, y);
            let mut q = same_row;
            for _ in 0..8 {
                let y_b = (y + q.1).clamp(0.0, height - 1.0);
                q = flow(&homography(&track.rotation(t_a, track.time(b, y_b / height, 0.0))), x, y);
            }
            if (0.0..=(accuracy::WIDTH - 1) as f64).contains(&(x + q.0))
                && (0.0..=height - 1.0).contains(&(y + q.1))
            {
                floor.add(distance(q.0 - same_row.0, q.1 - same_row.1));
            }
        }
    }
    println!("| comparison | max px | mean px |");
    println!("|---|---:|---:|");
    println!("| same-row model vs exact correspondence | {:.4} | {:.4} |", floor.max, floor.mean());
}

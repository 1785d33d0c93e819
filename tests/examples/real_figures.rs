//! Prints, as Markdown, the figures of the core on the real Mi CC9 Pro recording that
//! `docs/real-recording.md` quotes: parity with the authors' homographies, how far the physical
//! integrators move the field, how far banded and SLERP fields lie from per-row fields, and how
//! well each aligns the real frames.
//!
//! `cargo run --release -p gyrofuse-tests --example real_figures`

use gyrofuse_core::{
    Border, FieldDirection, FieldMode, FieldSettings, HistoryConfig, Integrator, PatchAnchor,
    PatchLayout, Plane, PlaneMut, RateModel, write_field,
};
use gyrofuse_eval::photometric::psnr_rgb8;
use gyrofuse_io::replay::Replay;
use gyrofuse_tests::{authors_homographies, cc9_profile, field_distance, frame_rgb, hal_dump};

fn settings(
    integrator: Integrator,
    patches: usize,
    anchor: PatchAnchor,
    mode: FieldMode,
) -> FieldSettings {
    FieldSettings {
        integrator,
        layout: PatchLayout::new(patches, anchor).unwrap(),
        mode,
        ..FieldSettings::default()
    }
}

fn main() {
    let dump = hal_dump();
    let profile = cc9_profile();
    let new_replay = || {
        Replay::new(&dump.gyro, &dump.frames, profile.clone(), HistoryConfig::default()).unwrap()
    };
    let pairs = 100..=200u64;

    // 1. Parity.
    let reference = authors_homographies();
    let mut replay = new_replay();
    let official = settings(Integrator::Official, 10, PatchAnchor::BandStart, FieldMode::Banded);
    let mut worst = [0.0f64; 9];
    let mut ours_all = Vec::new();
    for (p, a) in pairs.clone().enumerate() {
        let hs: Vec<[f64; 9]> = replay.homographies(a, &official).unwrap().homographies().collect();
        for (n, h) in hs.iter().enumerate() {
            for i in 0..9 {
                worst[i] = worst[i].max((h[i] - reference.data[(p * 10 + n) * 9 + i]).abs());
            }
        }
        ours_all.push(hs);
    }
    println!(
        "## Parity with the authors' gyro_homo_h33_source.npy (pairs 100..=200, 10 patches)\n"
    );
    println!("| element | max abs difference |\n|---|---|");
    for (i, w) in worst.iter().enumerate() {
        println!("| H[{}][{}] | {w:.2e} |", i / 3, i % 3);
    }
    let authors_field: Vec<Vec<[f64; 9]>> = (0..101)
        .map(|p| {
            (0..10).map(|n| std::array::from_fn(|i| reference.data[(p * 10 + n) * 9 + i])).collect()
        })
        .collect();
    let ours_vs_authors = ours_all
        .iter()
        .flatten()
        .zip(authors_field.iter().flatten())
        .map(|(a, b)| field_distance(a, b, 800, 600, 20))
        .fold(0.0, f64::max);
    println!(
        "\nField distance of our official homographies from the authors': {ours_vs_authors:.2e} px (max).\n"
    );

    // 2. Physical integrators against the authors' homographies.
    println!(
        "## Physical integrators beside the authors' (field end-point distance, px, 10 patches)\n"
    );
    println!("| integrator | pair 100 | max over pairs 100..=200 | mean |\n|---|---|---|---|");
    for (name, integrator) in [
        ("exact, zero-order hold", Integrator::Exact(RateModel::ZeroOrderHold)),
        ("exact, linear (default)", Integrator::Exact(RateModel::Linear)),
    ] {
        let mut replay = new_replay();
        let s = settings(integrator, 10, PatchAnchor::BandStart, FieldMode::Banded);
        let mut per_pair = Vec::new();
        for (p, a) in pairs.clone().enumerate() {
            let hs: Vec<[f64; 9]> = replay.homographies(a, &s).unwrap().homographies().collect();
            let d = hs
                .iter()
                .zip(&authors_field[p])
                .map(|(x, y)| field_distance(x, y, 800, 600, 20))
                .fold(0.0, f64::max);
            per_pair.push(d);
        }
        let max = per_pair.iter().copied().fold(0.0, f64::max);
        let mean = per_pair.iter().sum::<f64>() / per_pair.len() as f64;
        println!("| {name} | {:.4} | {max:.4} | {mean:.4} |", per_pair[0]);
    }

    // 3. Field modes against per-row.
    println!(
        "\n## Field modes against per-row on the real motion (14 patches, pairs 100..=200, px)\n"
    );
    println!("| mode | anchor | max | mean |\n|---|---|---|---|");
    let (w, h) = (800usize, 600usize);
    let mut rows = vec![0.0f32; 2 * w * h];
    let mut test = vec![0.0f32; 2 * w * h];
    for (mode, anchor) in [
        (FieldMode::Banded, PatchAnchor::BandStart),
        (FieldMode::Banded, PatchAnchor::BandCenter),
        (FieldMode::Slerp, PatchAnchor::BandStart),
        (FieldMode::Slerp, PatchAnchor::BandCenter),
    ] {
        let mut replay = new_replay();
        let (mut max, mut sum, mut n) = (0.0f32, 0.0f64, 0usize);
        for a in pairs.clone() {
            let (fa, fb) = replay.prepare_pair(a).unwrap();
            let per_row = settings(Integrator::default(), 14, anchor, FieldMode::PerRow);
            let s = settings(Integrator::default(), 14, anchor, mode);
            let cam = profile.camera;
            write_field(
                replay.history(),
                &cam,
                &per_row,
                &fa,
                &fb,
                0,
                FieldDirection::Forward,
                &mut rows,
                w,
                h,
                2 * w,
            )
            .unwrap();
            write_field(
                replay.history(),
                &cam,
                &s,
                &fa,
                &fb,
                0,
                FieldDirection::Forward,
                &mut test,
                w,
                h,
                2 * w,
            )
            .unwrap();
            for (p, q) in rows.chunks_exact(2).zip(test.chunks_exact(2)) {
                let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                max = max.max(d);
                sum += f64::from(d);
                n += 1;
            }
        }
        println!("| {mode:?} | {anchor:?} | {max:.4} | {:.4} |", sum / n as f64);
    }

    // 4. Alignment of the real frames.
    println!(
        "\n## Aligning real frame N onto N+1 (frames 99..=150, PSNR in dB over pixels 40 px from the border)\n"
    );
    println!("| alignment | mean PSNR | pairs better than unaligned |\n|---|---|---|");
    let psnr = |a: &[u8], b: &[u8]| psnr_rgb8(a, b, w, h, 40);
    let frames: Vec<Vec<u8>> = (99..=150).map(|n| frame_rgb(n).2).collect();
    let unaligned: Vec<f64> = frames.windows(2).map(|f| psnr(&f[0], &f[1])).collect();
    println!("| none | {:.2} | – |", unaligned.iter().sum::<f64>() / unaligned.len() as f64);
    for (name, mode) in
        [("banded", FieldMode::Banded), ("slerp", FieldMode::Slerp), ("per-row", FieldMode::PerRow)]
    {
        let mut replay = new_replay();
        let s = settings(Integrator::default(), 14, PatchAnchor::BandStart, mode);
        let (mut total, mut better) = (0.0, 0);
        for (i, a) in (99..150u64).enumerate() {
            let (fa, fb) = replay.prepare_pair(a).unwrap();
            let mut out = vec![0u8; w * h * 3];
            let src = Plane { data: &frames[i], width: w, height: h, stride: 3 * w, channels: 3 };
            let mut dst =
                PlaneMut { data: &mut out, width: w, height: h, stride: 3 * w, channels: 3 };
            gyrofuse_core::warp_plane(
                replay.history(),
                &profile.camera,
                &s,
                &fa,
                &fb,
                0,
                &src,
                &mut dst,
                Border::Replicate,
            )
            .unwrap();
            let p = psnr(&out, &frames[i + 1]);
            total += p;
            better += usize::from(p > unaligned[i]);
        }
        println!("| gyro field, {name} | {:.2} | {better} of {} |", total / 51.0, 51);
    }
}

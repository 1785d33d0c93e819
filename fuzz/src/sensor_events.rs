//! `sensor_events`: the binary `ASensorEvent` reader. The same bytes in one chunk, in
//! pseudo-random chunks and one byte at a time give the same records, errors and stats; these
//! match the documented layout read independently here; and every sample read, encoded again
//! with `sensor_event::encode`, reads back the same.

use gyrofuse_core::GyroSample;
use gyrofuse_core::log::sensor_event::{self, RECORD_LEN, SensorEventReader};
use gyrofuse_core::log::{GyroKind, LogError, LogErrorKind, Position, ReadStats, Record};

use crate::{Item, check_consistent, chunks, key};

/// Reads `parts` in order with a fresh reader.
pub fn read_events(parts: &[&[u8]]) -> (Vec<Item>, ReadStats) {
    crate::read_parts(SensorEventReader::new(), parts)
}

/// The layout of the module's documentation, read field by field: `version` (i32 at 0) must be
/// 104, `type` (i32 at 8) 4 or 16 gives a sample of `timestamp` (i64 at 16) and `data[0..3]`
/// (f32 at 24), any other type is skipped; a short tail is `Truncated`.
fn reference(data: &[u8]) -> (Vec<Item>, ReadStats) {
    let i32_at = |r: &[u8], at: usize| i32::from_le_bytes(r[at..at + 4].try_into().unwrap());
    let f32_at = |r: &[u8], at: usize| f32::from_le_bytes(r[at..at + 4].try_into().unwrap());
    let mut out = Vec::new();
    let mut stats = ReadStats::default();
    let mut records = data.chunks_exact(RECORD_LEN);
    for (i, r) in records.by_ref().enumerate() {
        stats.units += 1;
        let position = Position::Byte((i * RECORD_LEN) as u64);
        if i32_at(r, 0) != 104 {
            stats.rejected += 1;
            out.push(Err(LogError { position, kind: LogErrorKind::BadRecordSize }));
            continue;
        }
        let kind = match i32_at(r, 8) {
            4 => GyroKind::Calibrated,
            16 => GyroKind::Uncalibrated,
            _ => {
                stats.skipped += 1;
                continue;
            }
        };
        let t_ns = i64::from_le_bytes(r[16..24].try_into().unwrap());
        let rate = [24, 28, 32].map(|at| f64::from(f32_at(r, at)));
        stats.records += 1;
        out.push(Ok(key(&Record::Gyro(GyroSample::new(t_ns, rate), kind))));
    }
    let tail = records.remainder();
    if !tail.is_empty() {
        stats.units += 1;
        stats.rejected += 1;
        let position = Position::Byte((data.len() - tail.len()) as u64);
        out.push(Err(LogError { position, kind: LogErrorKind::Truncated { len: tail.len() } }));
    }
    (out, stats)
}

/// The `sensor_events` entry.
pub fn fuzz_sensor_events(data: &[u8]) {
    let whole = read_events(&[data]);
    check_consistent(&whole, &read_events(&chunks(data)), "chunked");
    if data.len() <= 4096 {
        let bytes: Vec<&[u8]> = data.chunks(1).collect();
        check_consistent(&whole, &read_events(&bytes), "byte by byte");
    }
    let (items, stats) = &whole;
    assert_eq!(
        stats.records + stats.rejected + stats.skipped,
        stats.units,
        "every record has one outcome"
    );
    assert_eq!(whole, reference(data), "the reader differs from the documented layout");

    // encode → read gives the samples back (rates were f32, so the f64 → f32 cast is exact).
    let mut reader = SensorEventReader::new();
    let mut samples = Vec::new();
    reader.feed(data, &mut |r| {
        if let Ok(Record::Gyro(s, k)) = r {
            samples.push((s, k));
        }
    });
    let encoded: Vec<u8> = samples
        .iter()
        .flat_map(|(s, k)| sensor_event::encode(*k, 7, s.t_ns, s.rate.map(|v| v as f32), [0.5; 3]))
        .collect();
    let (again, again_stats) = read_events(&[&encoded]);
    let want: Vec<&Item> = items.iter().filter(|i| i.is_ok()).collect();
    assert_eq!(want, again.iter().collect::<Vec<_>>(), "encode → read changed the samples");
    assert_eq!(again_stats.records, samples.len() as u64);
    if let Some((s, k)) = samples.first() {
        let event = sensor_event::encode(*k, 7, s.t_ns, s.rate.map(|v| v as f32), [0.0; 3]);
        assert!(sensor_event::looks_like(&event), "an encoded gyro event is not detected");
    }
}

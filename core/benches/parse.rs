//! Parsing throughput of the streaming log readers on one core: the real HAL dump of the Mi CC9
//! recording (2.4 MB; `GYROFUSE_DATA` or `../shared/data/xiaomi-cc9-20200109`), the same gyro
//! samples in the gyrofuse recording format, and 100k binary `ASensorEvent` records. Each
//! iteration feeds the whole input in 64 KiB chunks and counts the records.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyrofuse_core::log::hal_dump::HalDumpParser;
use gyrofuse_core::log::recording::{RecordingParser, write_header, write_record};
use gyrofuse_core::log::sensor_event::{SensorEventReader, encode};
use gyrofuse_core::log::{GyroKind, LineParser, LogError, Record, TextReader};

const CHUNK: usize = 1 << 16;

fn dump_bytes() -> Vec<u8> {
    let dir = std::env::var_os("GYROFUSE_DATA").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109")
    });
    let path = dir.join("gyro_dump.txt");
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e} (set GYROFUSE_DATA)", path.display()))
}

fn count_text<P: LineParser>(parser: P, bytes: &[u8]) -> u64 {
    let mut reader = Box::new(TextReader::<P, 4096>::new(parser));
    let mut n = 0u64;
    let mut sink = |r: Result<Record, LogError>| n += u64::from(black_box(r).is_ok());
    for chunk in bytes.chunks(CHUNK) {
        reader.feed(chunk, &mut sink);
    }
    reader.finish(&mut sink);
    n
}

fn bench_parse(c: &mut Criterion) {
    let dump = dump_bytes();
    let mut group = c.benchmark_group("parse");
    group.throughput(Throughput::Bytes(dump.len() as u64));
    group.bench_function("hal_dump", |b| {
        b.iter(|| black_box(count_text(HalDumpParser, black_box(&dump))))
    });

    let mut recording = String::new();
    write_header(&mut recording).unwrap();
    let mut sink = Vec::new();
    count_text_records(&dump, &mut sink);
    for r in &sink {
        write_record(&mut recording, r).unwrap();
    }
    group.throughput(Throughput::Bytes(recording.len() as u64));
    group.bench_function("recording", |b| {
        b.iter(|| {
            black_box(count_text(RecordingParser::default(), black_box(recording.as_bytes())))
        })
    });

    let events: Vec<u8> = (0..100_000i64)
        .flat_map(|i| {
            let rate = [0.01 * (i % 7) as f32, -0.02, 0.003];
            encode(GyroKind::Calibrated, 1, 1_000_000_000 + i * 2_500_000, rate, [0.0; 3])
        })
        .collect();
    group.throughput(Throughput::Bytes(events.len() as u64));
    group.bench_function("sensor_events", |b| {
        b.iter(|| {
            let mut reader = SensorEventReader::new();
            let mut n = 0u64;
            let mut sink = |r: Result<Record, LogError>| n += u64::from(black_box(r).is_ok());
            for chunk in black_box(&events).chunks(CHUNK) {
                reader.feed(chunk, &mut sink);
            }
            reader.finish(&mut sink);
            black_box(n)
        })
    });
    group.finish();
}

/// The dump's records, for writing the same content as a recording.
fn count_text_records(dump: &[u8], out: &mut Vec<Record>) {
    let mut reader = Box::new(TextReader::<_, 4096>::new(HalDumpParser));
    let mut sink = |r: Result<Record, LogError>| out.extend(r.ok());
    reader.feed(dump, &mut sink);
    reader.finish(&mut sink);
}

criterion_group!(benches, bench_parse);
criterion_main!(benches);

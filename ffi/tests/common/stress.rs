//! What `tests/c/stress.c` must report, shared by its runs on the host (`tests/c_stress.rs`)
//! and on aarch64 under qemu-user (`tests/c_aarch64.rs`).

use std::collections::HashMap;

/// The stress run's length: 4 s of samples, as long as the queue (4096 samples) lasts at 1 kHz.
pub const SECONDS: u64 = 4;
/// stress.c's backlog (`BURST`) and the queue's capacity.
const BURST: u64 = 6000;
const QUEUE_CAPACITY: u64 = 4096;

/// stress.c's `stress key=value ...` line, checked again: every sample is counted once, and
/// every counter is where the kinds pushed put it.
pub fn check_summary(stdout: &str, who: &str) {
    eprintln!("{who}: {stdout}");
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("stress "))
        .unwrap_or_else(|| panic!("{who}: {stdout}"));
    let v: HashMap<&str, f64> = line
        .split_ascii_whitespace()
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap_or_else(|| panic!("{who}: {kv}"));
            (k, v.parse().unwrap_or_else(|e| panic!("{who}: {kv}: {e}")))
        })
        .collect();
    let get = |k: &str| *v.get(k).unwrap_or_else(|| panic!("{who}: no {k} in {line}")) as u64;
    assert_eq!(get("failures"), 0, "{who}");
    assert_eq!(get("seconds"), SECONDS, "{who}");
    assert_eq!(get("pushed_good"), SECONDS * 1000, "{who}");
    let kinds = [
        "good",
        "nan",
        "negative",
        "absurd",
        "out_of_order",
        "conflict",
        "duplicate",
        "bad_version",
    ];
    let pushed: u64 = kinds.iter().map(|k| get(&format!("pushed_{k}"))).sum::<u64>() + get("burst");
    assert_eq!(get("pushed"), pushed, "{who}: accelerometer records are not gyro samples");
    assert_eq!(get("burst"), BURST, "{who}");
    assert_eq!(
        get("accepted") + get("duplicates") + get("rejected") + get("queue_dropped"),
        pushed,
        "{who}: a sample was lost without being counted"
    );
    assert_eq!(get("held") + get("dropped_oldest"), get("accepted"), "{who}");
    for k in [
        "nan",
        "negative",
        "absurd",
        "out_of_order",
        "conflict",
        "duplicate",
        "bad_version",
        "accel",
    ] {
        assert!(
            get(&format!("pushed_{k}")) > 0,
            "{who}: no {k} sample was pushed: the mix does not exercise it"
        );
    }
    // Before the backlog nothing can have filled the queue unless the camera thread stalled
    // for 4 s; stress.c then skips the exact per-kind checks and says so on stderr.
    if get("snapshot_queue_dropped") == 0 {
        assert_eq!(get("snapshot_accepted"), get("pushed_good"), "{who}");
        assert_eq!(get("snapshot_duplicates"), get("pushed_duplicate"), "{who}");
        assert_eq!(
            get("snapshot_rejected"),
            get("refused_at_push") + get("refused_at_drain"),
            "{who}"
        );
        assert_eq!(
            get("queue_dropped"),
            BURST - QUEUE_CAPACITY,
            "{who}: the stalled backlog overflows the queue"
        );
    }
    assert!(get("queue_full_results") > 0, "{who}");
    assert!(get("f_ok") > 0 && get("h_ok") > 0, "{who}: no pair was computed");
    assert_eq!(get("f_other") + get("h_other"), 0, "{who}");
    assert!(v["max_motion_px"] > 0.1, "{who}: the fields do not move");
    assert_eq!(get("recompute_differ"), 0, "{who}");
}

//! A wait-free single-producer single-consumer ring of gyro samples, fixed capacity, allocated
//! once. The sensor thread pushes; the compute side (under the engine's mutex, so one consumer
//! at a time) pops. It holds raw samples; validating them is the history's job.
//!
//! Memory ordering: every slot field is an atomic written and read `Relaxed`; what orders them
//! is the indices. The producer fills slot `head`, then stores `head + 1` with `Release`; the
//! consumer loads `head` with `Acquire`, so it sees the filled slot. Symmetrically the consumer
//! reads slot `tail`, then stores `tail + 1` with `Release`, and the producer's `Acquire` load
//! of `tail` keeps it from overwriting a slot still being read. Each index has one writer, so
//! no read-modify-write is needed and neither side ever waits or retries.
//!
//! Because slots are atomics this has no `unsafe`: two producers at once (a contract breach)
//! can lose or mix samples but cannot cause undefined behaviour.

use core::sync::atomic::{AtomicI64, AtomicU32, AtomicUsize, Ordering};

/// Samples the ring holds: 4 s of a 1 kHz gyroscope between two compute-side calls.
pub const QUEUE_CAPACITY: usize = 4096;
const _: () = assert!(QUEUE_CAPACITY.is_power_of_two());
const MASK: usize = QUEUE_CAPACITY - 1;

/// One queued gyro sample: ns and rad/s as the sensor gave them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSample {
    /// ns, CLOCK_BOOTTIME.
    pub t_ns: i64,
    /// rad/s, device axes.
    pub rate: [f32; 3],
}

#[derive(Debug, Default)]
struct Slot {
    t_ns: AtomicI64,
    rate: [AtomicU32; 3],
}

/// The ring. See the module documentation for the ordering argument.
#[derive(Debug)]
pub struct GyroQueue {
    slots: Box<[Slot]>,
    /// Next slot to fill; written by the producer only.
    head: AtomicUsize,
    /// Next slot to read; written by the consumer only.
    tail: AtomicUsize,
}

impl GyroQueue {
    /// An empty ring of [`QUEUE_CAPACITY`] samples (the one allocation).
    pub fn new() -> Self {
        let slots = (0..QUEUE_CAPACITY).map(|_| Slot::default()).collect();
        Self { slots, head: AtomicUsize::new(0), tail: AtomicUsize::new(0) }
    }

    /// Producer side: queues `s`, or gives it back when the ring is full. Wait-free.
    pub fn push(&self, s: RawSample) -> Result<(), RawSample> {
        let head = self.head.load(Ordering::Relaxed);
        let tail = self.tail.load(Ordering::Acquire);
        if head.wrapping_sub(tail) >= QUEUE_CAPACITY {
            return Err(s);
        }
        let Some(slot) = self.slots.get(head & MASK) else { return Err(s) };
        slot.t_ns.store(s.t_ns, Ordering::Relaxed);
        for (a, r) in slot.rate.iter().zip(s.rate) {
            a.store(r.to_bits(), Ordering::Relaxed);
        }
        self.head.store(head.wrapping_add(1), Ordering::Release);
        Ok(())
    }

    /// Consumer side: the oldest queued sample. Only one thread may pop at a time (the engine
    /// pops under its mutex).
    pub fn pop(&self) -> Option<RawSample> {
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        if tail == head {
            return None;
        }
        let slot = self.slots.get(tail & MASK)?;
        let t_ns = slot.t_ns.load(Ordering::Relaxed);
        let rate = [0, 1, 2].map(|i| slot.rate.get(i).map_or(f32::NAN, |a| f32::from_bits(a.load(Ordering::Relaxed))));
        self.tail.store(tail.wrapping_add(1), Ordering::Release);
        Some(RawSample { t_ns, rate })
    }

    /// Samples queued now (a snapshot).
    pub fn len(&self) -> usize {
        let tail = self.tail.load(Ordering::Acquire);
        self.head.load(Ordering::Acquire).wrapping_sub(tail).min(QUEUE_CAPACITY)
    }

    /// Whether nothing is queued now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Default for GyroQueue {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: i64) -> RawSample {
        RawSample { t_ns: t, rate: [t as f32, 0.5, -1.0] }
    }

    #[test]
    fn fifo_full_and_wraps() {
        let q = GyroQueue::new();
        for round in 0..3 {
            for i in 0..QUEUE_CAPACITY as i64 {
                q.push(s(i)).unwrap();
            }
            assert_eq!(q.push(s(-1)), Err(s(-1)), "round {round}: full");
            assert_eq!(q.len(), QUEUE_CAPACITY);
            for i in 0..QUEUE_CAPACITY as i64 {
                assert_eq!(q.pop(), Some(s(i)));
            }
            assert_eq!(q.pop(), None);
        }
    }

    #[test]
    fn two_threads_lose_nothing_in_order() {
        let q = std::sync::Arc::new(GyroQueue::new());
        let n = 200_000i64;
        let p = {
            let q = q.clone();
            std::thread::spawn(move || {
                for i in 0..n {
                    while q.push(s(i)).is_err() {
                        std::hint::spin_loop();
                    }
                }
            })
        };
        let mut next = 0;
        while next < n {
            if let Some(x) = q.pop() {
                assert_eq!(x, s(next));
                next += 1;
            }
        }
        p.join().unwrap();
    }
}

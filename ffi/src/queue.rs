//! A wait-free single-producer single-consumer ring of gyro samples, fixed capacity, allocated
//! once. The sensor thread pushes; the compute side (under the engine's mutex, so one consumer
//! at a time) pops. It holds raw samples; validating them is the history's job.
//!
//! One producer at a time is enforced, not assumed: pushing needs a [`Producer`], which
//! [`Ring::producer`] hands out to one thread at a time through one atomic flag taken with a
//! swap (wait-free: a second thread is refused at once, it never waits). Before that flag, two
//! producers could store `head + 1` from a stale `head`, leaving `head` behind `tail`, and the
//! consumer then drained about 2^64 slots under the engine's lock (issue 24). The consumer still
//! checks: a ring whose `head − tail` exceeds the capacity is reset (emptied) and reported as
//! [`Pop::Corrupt`], so that no state of the indices can make it loop.
//!
//! Memory ordering: every slot field is an atomic written and read `Relaxed`; what orders them
//! is the indices. The producer fills slot `head`, then stores `head + 1` with `Release`; the
//! consumer loads `head` with `Acquire`, so it sees the filled slot. Symmetrically the consumer
//! reads slot `tail`, then stores `tail + 1` with `Release`, and the producer's `Acquire` load
//! of `tail` keeps it from overwriting a slot still being read. Each index has one writer, so
//! no read-modify-write is needed on them. The producer flag is taken with an `Acquire` swap and
//! given back with a `Release` store, so a producer sees the `head` its predecessor stored.
//!
//! Because slots are atomics this has no `unsafe`. Under `--cfg loom` the atomics are loom's,
//! and the `loom_model` tests explore every interleaving of one and of two producers.

#[cfg(loom)]
use loom::sync::atomic::{AtomicBool, AtomicI64, AtomicU32, AtomicUsize, Ordering};
#[cfg(not(loom))]
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU32, AtomicUsize, Ordering};

/// Samples the engine's ring holds: 4 s of a 1 kHz gyroscope between two compute-side calls.
pub const QUEUE_CAPACITY: usize = 4096;

/// The engine's ring.
pub type GyroQueue = Ring<QUEUE_CAPACITY>;

/// One queued gyro sample: ns and rad/s as the sensor gave them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawSample {
    /// ns, CLOCK_BOOTTIME.
    pub t_ns: i64,
    /// rad/s, device axes.
    pub rate: [f32; 3],
}

/// What [`Ring::pop`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pop {
    /// The oldest queued sample.
    Sample(RawSample),
    /// Nothing is queued.
    Empty,
    /// The indices were impossible (`head − tail` above the capacity): the ring was emptied.
    Corrupt,
}

#[derive(Debug, Default)]
struct Slot {
    t_ns: AtomicI64,
    rate: [AtomicU32; 3],
}

/// A ring of `N` samples (a power of two). See the module documentation.
#[derive(Debug)]
pub struct Ring<const N: usize> {
    slots: Box<[Slot]>,
    /// Next slot to fill; written by the holder of `producing` only.
    head: AtomicUsize,
    /// Next slot to read; written by the consumer only.
    tail: AtomicUsize,
    /// Whether a [`Producer`] is out.
    producing: AtomicBool,
}

/// The right to push, held by one thread at a time; given back when dropped.
#[derive(Debug)]
pub struct Producer<'a, const N: usize> {
    ring: &'a Ring<N>,
}

impl<const N: usize> Ring<N> {
    const MASK: usize = {
        assert!(N.is_power_of_two(), "the capacity must be a power of two");
        N - 1
    };

    /// An empty ring, or `None` when its one allocation fails.
    pub fn try_new() -> Option<Self> {
        let mut slots = Vec::new();
        slots.try_reserve_exact(N).ok()?;
        slots.extend((0..N).map(|_| Slot::default()));
        let slots = slots.into_boxed_slice();
        let _ = Self::MASK;
        Some(Self {
            slots,
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
            producing: AtomicBool::new(false),
        })
    }

    /// The right to push, or `None` while another thread holds it. Wait-free.
    pub fn producer(&self) -> Option<Producer<'_, N>> {
        // Not `then_some(Producer { .. })`: that builds the guard eagerly, and dropping it on
        // refusal would give back the flag the other producer holds.
        if self.producing.swap(true, Ordering::Acquire) {
            None
        } else {
            Some(Producer { ring: self })
        }
    }

    /// Consumer side: the oldest queued sample. Only one thread may pop at a time (the engine
    /// pops under its mutex).
    pub fn pop(&self) -> Pop {
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        let queued = head.wrapping_sub(tail);
        if queued == 0 {
            return Pop::Empty;
        }
        if queued > N {
            self.tail.store(head, Ordering::Release);
            return Pop::Corrupt;
        }
        let Some(slot) = self.slots.get(tail & Self::MASK) else { return Pop::Corrupt };
        let t_ns = slot.t_ns.load(Ordering::Relaxed);
        let rate = [0, 1, 2].map(|i| {
            slot.rate.get(i).map_or(f32::NAN, |a| f32::from_bits(a.load(Ordering::Relaxed)))
        });
        self.tail.store(tail.wrapping_add(1), Ordering::Release);
        Pop::Sample(RawSample { t_ns, rate })
    }

    /// Samples queued now (a snapshot).
    pub fn len(&self) -> usize {
        let tail = self.tail.load(Ordering::Acquire);
        self.head.load(Ordering::Acquire).wrapping_sub(tail).min(N)
    }

    /// Whether nothing is queued now.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Test hook: moves `head` as a stale second producer did before the producer flag.
    #[cfg(all(test, not(loom)))]
    fn force_head(&self, head: usize) {
        self.head.store(head, Ordering::Release);
    }
}

impl<const N: usize> Producer<'_, N> {
    /// Queues `s`, or gives it back when the ring is full. Wait-free.
    pub fn push(&self, s: RawSample) -> Result<(), RawSample> {
        let ring = self.ring;
        let head = ring.head.load(Ordering::Relaxed);
        let tail = ring.tail.load(Ordering::Acquire);
        if head.wrapping_sub(tail) >= N {
            return Err(s);
        }
        let Some(slot) = ring.slots.get(head & Ring::<N>::MASK) else { return Err(s) };
        slot.t_ns.store(s.t_ns, Ordering::Relaxed);
        for (a, r) in slot.rate.iter().zip(s.rate) {
            a.store(r.to_bits(), Ordering::Relaxed);
        }
        ring.head.store(head.wrapping_add(1), Ordering::Release);
        Ok(())
    }
}

impl<const N: usize> Drop for Producer<'_, N> {
    fn drop(&mut self) {
        self.ring.producing.store(false, Ordering::Release);
    }
}

#[cfg(all(test, not(loom)))]
mod tests {
    use super::*;

    fn s(t: i64) -> RawSample {
        RawSample { t_ns: t, rate: [t as f32, 0.5, -1.0] }
    }

    #[test]
    fn fifo_full_and_wraps() {
        let q = Ring::<64>::try_new().unwrap();
        let p = q.producer().unwrap();
        for round in 0..3 {
            for i in 0..64 {
                p.push(s(i)).unwrap();
            }
            assert_eq!(p.push(s(-1)), Err(s(-1)), "round {round}: full");
            assert_eq!(q.len(), 64);
            for i in 0..64 {
                assert_eq!(q.pop(), Pop::Sample(s(i)));
            }
            assert_eq!(q.pop(), Pop::Empty);
        }
    }

    #[test]
    fn a_second_producer_is_refused_until_the_first_is_done() {
        let q = Ring::<4>::try_new().unwrap();
        let first = q.producer().unwrap();
        assert!(q.producer().is_none(), "two producers at once");
        first.push(s(1)).unwrap();
        drop(first);
        let second = q.producer().expect("free again");
        second.push(s(2)).unwrap();
        assert_eq!((q.pop(), q.pop(), q.pop()), (Pop::Sample(s(1)), Pop::Sample(s(2)), Pop::Empty));
    }

    /// The state two unguarded producers left behind (`head` one behind `tail`): the consumer
    /// used to pop about 2^64 stale slots; it now empties the ring once and goes on.
    #[test]
    fn impossible_indices_reset_the_ring_instead_of_looping() {
        let q = Ring::<4>::try_new().unwrap();
        let p = q.producer().unwrap();
        p.push(s(1)).unwrap();
        assert_eq!(q.pop(), Pop::Sample(s(1)));
        q.force_head(0); // tail is 1
        assert_eq!(q.len(), 4, "len saturates");
        assert_eq!(q.pop(), Pop::Corrupt);
        assert_eq!(q.pop(), Pop::Empty);
        p.push(s(2)).unwrap();
        assert_eq!((q.pop(), q.pop()), (Pop::Sample(s(2)), Pop::Empty), "working again");
    }

    #[test]
    fn two_threads_lose_nothing_in_order() {
        let q = std::sync::Arc::new(Ring::<256>::try_new().unwrap());
        // Miri runs this too, so fewer samples there.
        let n = if cfg!(miri) { 600i64 } else { 200_000 };
        let p = {
            let q = q.clone();
            std::thread::spawn(move || {
                let p = q.producer().unwrap();
                for i in 0..n {
                    while p.push(s(i)).is_err() {
                        std::thread::yield_now();
                    }
                }
            })
        };
        let mut next = 0;
        while next < n {
            match q.pop() {
                Pop::Sample(x) => {
                    assert_eq!(x, s(next));
                    next += 1;
                }
                Pop::Empty => std::thread::yield_now(),
                Pop::Corrupt => panic!("corrupt with one producer"),
            }
        }
        p.join().unwrap();
    }
}

/// Every interleaving of one and of two producers against one consumer, explored by loom
/// (`RUSTFLAGS="--cfg loom" cargo test -p gyrofuse-ffi --lib --release queue::loom_model`).
#[cfg(all(test, loom))]
mod loom_model {
    use super::*;
    use loom::sync::Arc;

    fn s(t: i64) -> RawSample {
        RawSample { t_ns: t, rate: [t as f32, 0.0, 0.0] }
    }

    /// Pops until empty, checking that nothing is ever corrupt.
    fn pop_all(q: &Ring<2>, into: &mut Vec<i64>) {
        loop {
            match q.pop() {
                Pop::Sample(x) => into.push(x.t_ns),
                Pop::Empty => return,
                Pop::Corrupt => panic!("the indices went wrong"),
            }
        }
    }

    #[test]
    fn one_producer_is_fifo_and_loses_only_what_did_not_fit() {
        loom::model(|| {
            let q = Arc::new(Ring::<2>::try_new().unwrap());
            let producer = {
                let q = q.clone();
                loom::thread::spawn(move || {
                    let p = q.producer().expect("the only producer");
                    (1..=3).filter(|t| p.push(s(*t)).is_ok()).collect::<Vec<_>>()
                })
            };
            let mut got = Vec::new();
            pop_all(&q, &mut got);
            let pushed = producer.join().unwrap();
            pop_all(&q, &mut got);
            assert_eq!(got, pushed, "in order, nothing lost that was queued");
        });
    }

    #[test]
    fn two_producers_never_corrupt_the_ring() {
        loom::model(|| {
            let q = Arc::new(Ring::<2>::try_new().unwrap());
            // Two tries each, so that a refused producer tries again while the other may still
            // be in (a refusal that gave back the other's flag would let both in at once).
            let spawn = |base: i64| {
                let q = q.clone();
                loom::thread::spawn(move || {
                    (base..base + 2)
                        .filter(|t| match q.producer() {
                            // Refused: another producer is in, nothing was queued.
                            None => false,
                            Some(p) => p.push(s(*t)).is_ok(),
                        })
                        .collect::<Vec<_>>()
                })
            };
            let (a, b) = (spawn(10), spawn(20));
            let mut got = Vec::new();
            pop_all(&q, &mut got);
            let (a, b) = (a.join().unwrap(), b.join().unwrap());
            pop_all(&q, &mut got);
            assert!(q.len() == 0);
            // Each producer's samples in its own order, and exactly those that were queued.
            let mine = |base: i64| {
                got.iter().copied().filter(|t| (base..base + 2).contains(t)).collect::<Vec<_>>()
            };
            assert_eq!((mine(10), mine(20)), (a.clone(), b.clone()));
            assert_eq!(got.len(), a.len() + b.len());
        });
    }
}

//! A fixed team of threads stepping together through the phases of value iteration.
//!
//! A Gauss-Seidel sweep has two phases, and the paper MDP takes 20 sweeps of about 0.4 ms:
//! 40 phase boundaries in under 10 ms. Through rayon each boundary hands work to the pool,
//! whose idle threads may have gone to sleep and must be woken by the kernel (tens of
//! microseconds on a small VM, sometimes much more). The team instead keeps one thread per
//! core for the whole solve and meets at a [`SpinBarrier`]: a thread that arrives first spins
//! briefly, then yields its core to whatever else wants it (a loaded machine loses time, never
//! correctness). [`on_pool`] is rayon's side of the same problem, for the model build and the
//! Jacobi reference.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Spins before a waiting thread starts yielding its core.
const SPINS_BEFORE_YIELD: u32 = 1 << 12;

/// A reusable barrier for `n` threads that spins, then yields, instead of sleeping.
///
/// If a member panics, [`PoisonOnPanic`] poisons the barrier, and every other member's
/// [`SpinBarrier::wait`] panics too instead of waiting forever for it.
#[derive(Debug)]
pub struct SpinBarrier {
    n: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
}

impl SpinBarrier {
    pub fn new(n: usize) -> Self {
        assert!(n >= 1, "a barrier for no thread");
        SpinBarrier {
            n,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// Wait until all `n` members have called `wait` (for this generation). Everything a
    /// member wrote before its call is visible to every member after theirs.
    ///
    /// # Panics
    /// If the barrier is poisoned (another member panicked).
    pub fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            assert!(
                !self.poisoned.load(Ordering::Relaxed),
                "another member of the team panicked"
            );
            if spins < SPINS_BEFORE_YIELD {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Poisons a barrier when dropped during a panic: hold one in every member.
pub struct PoisonOnPanic<'a>(pub &'a SpinBarrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::Relaxed);
        }
    }
}

/// Run `f` on a thread of rayon's current pool (the calling thread when it is one).
///
/// From outside the pool every parallel section hands its work to the pool and sleeps until
/// the pool's threads, woken, have done it: a wake-up per section, tens of microseconds each
/// on a small VM, and a sweep has two sections. From inside, the calling thread works on the
/// section too and finishes alone whatever no other thread took.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let mut out = None;
    rayon::scope(|_| out = Some(f()));
    out.expect("rayon::scope runs its closure")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn members_never_pass_a_phase_before_all_arrive() {
        // Each member adds to the phase's counter, waits, and checks that every member's
        // addition is there; a barrier that let one through early would see a short count.
        let n = 3;
        let phases = 2000;
        let barrier = SpinBarrier::new(n);
        let counts: Vec<AtomicU64> = (0..phases).map(|_| AtomicU64::new(0)).collect();
        std::thread::scope(|s| {
            for _ in 0..n {
                s.spawn(|| {
                    let _guard = PoisonOnPanic(&barrier);
                    for c in &counts {
                        c.fetch_add(1, Ordering::Relaxed);
                        barrier.wait();
                        assert_eq!(c.load(Ordering::Relaxed), n as u64);
                    }
                });
            }
        });
    }

    #[test]
    fn a_panicking_member_releases_the_others() {
        let barrier = SpinBarrier::new(2);
        let joined = std::thread::scope(|s| {
            let a = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                panic!("member a fails before the barrier");
            });
            let b = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                barrier.wait();
            });
            (a.join().is_err(), b.join().is_err())
        });
        assert_eq!(joined, (true, true));
    }

    #[test]
    fn one_member_never_waits() {
        let b = SpinBarrier::new(1);
        for _ in 0..10 {
            b.wait();
        }
    }
}

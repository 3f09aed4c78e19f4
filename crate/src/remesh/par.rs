//! Deterministic data parallelism (issue 4: natively parallel with the same result as one
//! thread, the same code path in wasm). Every element is computed from read-only inputs and
//! written to its own slot, so the result never depends on the number of threads or their
//! scheduling; wasm runs the same closure sequentially.

/// Smallest number of elements a parallel task takes, so that small loops stay cheap.
#[cfg(not(target_arch = "wasm32"))]
const MIN_LEN: usize = 512;

/// `f(0), ..., f(n - 1)` collected in order, in parallel natively.
#[cfg(not(target_arch = "wasm32"))]
pub fn map<T: Send, F: Fn(usize) -> T + Sync + Send>(n: usize, f: F) -> Vec<T> {
    use rayon::prelude::*;
    (0..n)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .map(f)
        .collect()
}

/// `f(0), ..., f(n - 1)` collected in order (wasm: one thread).
#[cfg(target_arch = "wasm32")]
pub fn map<T, F: Fn(usize) -> T>(n: usize, f: F) -> Vec<T> {
    (0..n).map(f).collect()
}

/// `f(0), ..., f(n - 1)` collected in order, one task per element natively: for a few
/// expensive elements (independent linear solves).
#[cfg(not(target_arch = "wasm32"))]
pub fn map_each<T: Send, F: Fn(usize) -> T + Sync + Send>(n: usize, f: F) -> Vec<T> {
    use rayon::prelude::*;
    (0..n).into_par_iter().with_max_len(1).map(f).collect()
}

/// `f(0), ..., f(n - 1)` collected in order (wasm: one thread).
#[cfg(target_arch = "wasm32")]
pub fn map_each<T, F: Fn(usize) -> T>(n: usize, f: F) -> Vec<T> {
    (0..n).map(f).collect()
}

/// `v` sorted by `order`, natively in parallel: the result of the sequential sort wherever
/// no two elements compare equal (an unstable sort's order of equal ones is not fixed).
#[cfg(not(target_arch = "wasm32"))]
pub fn sort_unstable_by<T: Send, F: Fn(&T, &T) -> std::cmp::Ordering + Sync>(
    v: &mut [T],
    order: F,
) {
    use rayon::prelude::*;
    v.par_sort_unstable_by(order)
}

/// `v` sorted by `order` (wasm: one thread).
#[cfg(target_arch = "wasm32")]
pub fn sort_unstable_by<T, F: Fn(&T, &T) -> std::cmp::Ordering>(v: &mut [T], order: F) {
    v.sort_unstable_by(order)
}

/// `(a(), b())`, natively side by side on two threads; in wasm one after the other.
#[cfg(not(target_arch = "wasm32"))]
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    rayon::join(a, b)
}

/// `(a(), b())` (wasm: one thread).
#[cfg(target_arch = "wasm32")]
pub fn join<A, B>(a: impl FnOnce() -> A, b: impl FnOnce() -> B) -> (A, B) {
    (a(), b())
}

/// `first()` and, where `needed` says its result calls for it, `second()`: natively both at
/// once (the second speculatively, on another thread), in wasm the second only when needed.
/// The results are the same either way.
#[cfg(not(target_arch = "wasm32"))]
pub fn speculate<A: Send, B: Send>(
    first: impl FnOnce() -> A + Send,
    needed: impl FnOnce(&A) -> bool,
    second: impl FnOnce() -> B + Send,
) -> (A, Option<B>) {
    let (a, b) = rayon::join(first, second);
    let needed = needed(&a);
    (a, needed.then_some(b))
}

/// `first()` and, where `needed` says its result calls for it, `second()` (wasm: one
/// thread, so the second runs only when needed).
#[cfg(target_arch = "wasm32")]
pub fn speculate<A, B>(
    first: impl FnOnce() -> A,
    needed: impl FnOnce(&A) -> bool,
    second: impl FnOnce() -> B,
) -> (A, Option<B>) {
    let a = first();
    let b = needed(&a).then(second);
    (a, b)
}

/// `main()`, and natively `spare()` beside it on another thread where one takes it up
/// before `main` is done (it is skipped otherwise, so it never runs after `main` on the
/// same thread); in wasm only `main()`. For work whose results go to a shared store that
/// later steps read, so the results are the same either way.
#[cfg(not(target_arch = "wasm32"))]
pub fn alongside<A: Send>(main: impl FnOnce() -> A + Send, spare: impl FnOnce() + Send) -> A {
    use std::sync::atomic::{AtomicBool, Ordering};
    let done = AtomicBool::new(false);
    let (a, ()) = rayon::join(
        || {
            let a = main();
            done.store(true, Ordering::Relaxed);
            a
        },
        || {
            if !done.load(Ordering::Relaxed) {
                spare()
            }
        },
    );
    a
}

/// `main()` (wasm: one thread, so the spare work is left out).
#[cfg(target_arch = "wasm32")]
pub fn alongside<A>(main: impl FnOnce() -> A, _spare: impl FnOnce()) -> A {
    main()
}

/// How many tasks run at once: rayon's threads natively.
#[cfg(not(target_arch = "wasm32"))]
pub fn threads() -> usize {
    rayon::current_num_threads()
}

/// How many tasks run at once (wasm: one).
#[cfg(target_arch = "wasm32")]
pub fn threads() -> usize {
    1
}

/// Stack of each [`in_order`] worker thread: the main thread's 8 MiB, as the tasks ran there
/// before they ran side by side.
#[cfg(not(target_arch = "wasm32"))]
const WORKER_STACK: usize = 8 << 20;

/// What the tasks of one [`in_order`] call share: their results so far and whether one
/// panicked, and the signal that one more is done (or panicked).
struct Shared<T> {
    state: std::sync::Mutex<State<T>>,
    done: std::sync::Condvar,
}

/// [`Shared`]'s state under its lock.
struct State<T> {
    results: Vec<Option<T>>,
    panicked: bool,
}

impl<T> Shared<T> {
    /// The state (a task that panicked leaves it as it was).
    fn state(&self) -> std::sync::MutexGuard<'_, State<T>> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// Marks the tasks' state as panicked when the task holding it unwinds, so that the tasks
/// waiting for it stop (and the panic reaches the caller) instead of waiting forever.
struct Unwinding<'a, T>(&'a Shared<T>);

impl<T> Drop for Unwinding<'_, T> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.state().panicked = true;
            self.0.done.notify_all();
        }
    }
}

/// The tasks before one task of [`in_order`]: it can wait for their results.
pub struct Earlier<'a, T> {
    index: usize,
    shared: &'a Shared<T>,
}

impl<T> Earlier<'_, T> {
    /// `f` of the results of every task before this one, in order, once they are all done
    /// (this waits for them; the earlier tasks never wait for a later one).
    pub fn wait<R>(
        &self,
        f: impl FnOnce(std::iter::Flatten<std::slice::Iter<'_, Option<T>>>) -> R,
    ) -> R {
        let mut state = self.shared.state();
        while !state.panicked && state.results[..self.index].iter().any(Option::is_none) {
            state = self
                .shared
                .done
                .wait(state)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        assert!(!state.panicked, "an earlier task panicked");
        f(state.results[..self.index].iter().flatten())
    }
}

/// `f(0, ·), ..., f(n - 1, ·)` collected in order, where a task may wait for the results of
/// the tasks before it ([`Earlier::wait`]) and otherwise depends on none: natively the tasks
/// are taken in order by up to [`threads`] worker threads of their own (each task's own
/// parallel work still goes to rayon's threads), in wasm, or where the caller is itself on
/// one of rayon's threads, one after another. The lowest unfinished task never waits, so
/// the tasks always finish, and each result is what it would be one after another.
pub fn in_order<T: Send, F: Fn(usize, &Earlier<'_, T>) -> T + Sync>(n: usize, f: F) -> Vec<T> {
    let shared = Shared {
        state: std::sync::Mutex::new(State {
            results: (0..n).map(|_| None).collect(),
            panicked: false,
        }),
        done: std::sync::Condvar::new(),
    };
    let run = |k: usize| {
        let _unwinding = Unwinding(&shared);
        let result = f(
            k,
            &Earlier {
                index: k,
                shared: &shared,
            },
        );
        shared.state().results[k] = Some(result);
        shared.done.notify_all();
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        // A task on one of rayon's threads would hold that thread while it waits, and its
        // own parallel work could then find no thread: there the tasks run in turn.
        let workers = if rayon::current_thread_index().is_some() {
            1
        } else {
            threads().min(n)
        };
        if workers > 1 {
            let next = std::sync::atomic::AtomicUsize::new(0);
            let work = || loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if k >= n {
                    break;
                }
                run(k);
            };
            std::thread::scope(|scope| {
                for _ in 0..workers {
                    // A worker that cannot start leaves its tasks to the others, or to this
                    // thread below.
                    std::thread::Builder::new()
                        .stack_size(WORKER_STACK)
                        .spawn_scoped(scope, work)
                        .ok();
                }
            });
        }
    }
    (0..n).for_each(|k| {
        let pending = shared.state().results[k].is_none();
        if pending {
            run(k);
        }
    });
    shared
        .state
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .results
        .into_iter()
        .flatten()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_keeps_the_order() {
        assert_eq!(map(2000, |i| i * 2)[1999], 3998);
        assert_eq!(map(3, |i| i * 2), vec![0, 2, 4]);
        assert_eq!(map_each(3, |i| i * 2), vec![0, 2, 4]);
    }

    #[test]
    fn alongside_gives_the_main_result_and_runs_the_spare_at_most_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let spare_runs = AtomicUsize::new(0);
        let a = alongside(
            || (0..10_000u64).sum::<u64>(),
            || {
                spare_runs.fetch_add(1, Ordering::Relaxed);
            },
        );
        assert_eq!(a, 49_995_000);
        assert!(spare_runs.load(Ordering::Relaxed) <= 1);
    }

    #[test]
    fn in_order_gives_each_task_the_results_before_it() {
        // Each task waits for the earlier ones and adds its index to their sum: the running
        // sums whatever the threads, and the tasks that never wait finish too.
        let sums = in_order(40, |k, earlier| {
            if k % 3 == 0 {
                k as u64
            } else {
                earlier.wait(|done| done.copied().sum::<u64>()) + k as u64
            }
        });
        let mut want = Vec::new();
        for k in 0..40u64 {
            let sum: u64 = want.iter().sum();
            want.push(if k % 3 == 0 { k } else { sum + k });
        }
        assert_eq!(sums, want);
        assert!(in_order(0, |k, _: &Earlier<'_, usize>| k).is_empty());
    }

    /// A task that panics stops the tasks waiting for it: the panic reaches the caller
    /// instead of a hang.
    #[test]
    fn a_panicking_task_reaches_the_caller() {
        let run = std::panic::catch_unwind(|| {
            in_order(6, |k, earlier: &Earlier<'_, usize>| {
                if k == 1 {
                    panic!("task 1 fails");
                }
                earlier.wait(|done| done.count())
            })
        });
        assert!(run.is_err());
    }

    #[test]
    fn speculate_gives_the_second_result_only_where_needed() {
        assert_eq!(speculate(|| 3, |a| *a > 2, || 7), (3, Some(7)));
        assert_eq!(speculate(|| 1, |a| *a > 2, || 7), (1, None));
    }
}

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
    fn speculate_gives_the_second_result_only_where_needed() {
        assert_eq!(speculate(|| 3, |a| *a > 2, || 7), (3, Some(7)));
        assert_eq!(speculate(|| 1, |a| *a > 2, || 7), (1, None));
    }
}

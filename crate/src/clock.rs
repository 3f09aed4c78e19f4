//! Wall-clock milliseconds for stage timings, on every target: `std::time::Instant` is not
//! available on wasm32-unknown-unknown, where the JS clock is used instead.

/// Milliseconds since an arbitrary fixed origin (monotonic natively).
#[cfg(not(target_arch = "wasm32"))]
pub fn now_ms() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static ORIGIN: OnceLock<Instant> = OnceLock::new();
    ORIGIN.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e3
}

/// Milliseconds since the Unix epoch, from the JS `Date` clock.
#[cfg(target_arch = "wasm32")]
pub fn now_ms() -> f64 {
    js_sys::Date::now()
}

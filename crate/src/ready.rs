//! Completing a future on the calling thread when it never has to wait. Only WebGPU in the
//! browser reads the network's results back asynchronously (TOOLCHAIN.md); the CPU backend
//! and native wgpu are ready at once, so one async code path serves the synchronous API too.

use std::future::Future;
use std::pin::pin;
use std::task::{Context, Poll, Waker};

/// The output of `future` when it completes on its first poll, else `None` (it would have
/// to wait, e.g. for a WebGPU readback: use the async API there).
pub fn poll_once<F: Future>(future: F) -> Option<F::Output> {
    let mut future = pin!(future);
    match future
        .as_mut()
        .poll(&mut Context::from_waker(Waker::noop()))
    {
        Poll::Ready(out) => Some(out),
        Poll::Pending => None,
    }
}

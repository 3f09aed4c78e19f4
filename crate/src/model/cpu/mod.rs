//! Inference kernels for the CPU backend (burn-flex) where flex's own ops are slow: the
//! attention over a shared context and GELU of the network (Sections 4.1-4.2). They compute
//! the same functions as burn's ops (to float rounding, ~1e-7) on host slices, and run only
//! for inference on the CPU: on an autodiff device (training needs burn's gradients) or on
//! wgpu the layers use burn's ops.

pub(crate) mod attention;
mod math;

use burn::tensor::activation;
use burn::tensor::{Device, Tensor};

/// Whether the CPU kernels run for tensors on `device`: flex, without autodiff.
fn runs_here(device: &Device) -> bool {
    !device.is_autodiff() && *device == Device::flex()
}

/// burn's `gelu` of `x`, element-wise on the host on the CPU backend (a vectorised erf in
/// place of flex's scalar libm call per element).
pub(crate) fn gelu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let device = x.device();
    if !runs_here(&device) {
        return activation::gelu(x);
    }
    let mut data = x.into_data();
    if let Ok(values) = data.as_mut_slice::<f32>() {
        for v in values.iter_mut() {
            *v = math::gelu(*v);
        }
    } else {
        return activation::gelu(Tensor::from_data(data, &device));
    }
    Tensor::from_data(data, &device)
}

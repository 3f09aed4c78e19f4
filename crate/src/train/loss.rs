//! The training losses of TopGen (Section 4.2 and 5.1): binary cross-entropy on the edge
//! logits (W_prior is already part of the logit, added by the decoder for edges in Γ) and
//! the D_p-weighted squared error of the face head's polyvector (c0, c1) (eq. 11), combined
//! as `w_struct · L_struct + w_crossfield · L_crossfield`. The forward pass is the network's
//! own (`Encoder::forward`, `Decoder::edge_logits`, `Decoder::face_coeffs`), the one
//! inference runs.

use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};

use super::example::Draw;
use crate::model::{points, Network, QueryTokens};
use crate::Result;

/// The loss of one step, as tensors (for backward) of shape `[1]`.
pub(crate) struct LossTensors {
    /// `w_struct · L_struct + w_crossfield · L_crossfield`.
    pub total: Tensor<1>,
    /// Mean BCE over the drawn edges.
    pub edge: Tensor<1>,
    /// Mean D_p-weighted squared error over the drawn faces.
    pub field: Tensor<1>,
}

/// Loss values read back from the device.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Losses {
    /// The weighted total that is minimised.
    pub total: f32,
    /// The structure-line BCE (L_struct).
    pub edge: f32,
    /// The cross-field loss (L_crossfield).
    pub field: f32,
}

impl Losses {
    /// The mean of several losses (zero for none).
    pub fn mean(all: &[Losses]) -> Losses {
        let n = all.len().max(1) as f32;
        Losses {
            total: all.iter().map(|l| l.total).sum::<f32>() / n,
            edge: all.iter().map(|l| l.edge).sum::<f32>() / n,
            field: all.iter().map(|l| l.field).sum::<f32>() / n,
        }
    }
}

/// Runs the network on one draw and returns its losses, weighted by `w_struct` and
/// `w_crossfield`. A draw without edge (face) queries contributes 0 to that term. Errors
/// when the face queries have no candidate crosses.
pub(crate) fn losses(
    net: &Network,
    draw: &Draw,
    w_struct: f32,
    w_crossfield: f32,
    device: &Device,
) -> Result<LossTensors> {
    let z = net.encoder.forward(
        points(&draw.uniform, device),
        points(&draw.salient, device),
        points(&draw.anchors, device),
    );
    let latent = net.decoder.latent(z);
    let zero = || Tensor::<1>::zeros([1], device);
    let edge = if draw.edges.count > 0 {
        let b = draw.edges.count;
        let chunk = QueryTokens::plain(&draw.edges, 0, b, device);
        let gamma = Tensor::<1>::from_data(TensorData::new(draw.gamma.clone(), [b]), device);
        let y = Tensor::<1>::from_data(TensorData::new(draw.edge_labels.clone(), [b]), device);
        bce_with_logits(net.decoder.edge_logits(&chunk, gamma, &latent), y)
    } else {
        zero()
    };
    let field = if draw.faces.count > 0 {
        let b = draw.faces.count;
        let chunk = QueryTokens::plain(&draw.faces, 0, b, device);
        let target =
            Tensor::<2>::from_data(TensorData::new(draw.face_targets.clone(), [b, 4]), device);
        let weight =
            Tensor::<2>::from_data(TensorData::new(draw.face_weights.clone(), [b, 1]), device);
        let c = net.decoder.face_coeffs(&chunk, &latent)?;
        ((c - target).square().sum_dim(1) * weight).mean()
    } else {
        zero()
    };
    Ok(LossTensors {
        total: edge.clone() * w_struct + field.clone() * w_crossfield,
        edge,
        field,
    })
}

/// Mean binary cross-entropy of logits `x` against labels `y` in {0, 1}, in the stable
/// form max(x, 0) − x·y + ln(1 + e^{−|x|}).
fn bce_with_logits(x: Tensor<1>, y: Tensor<1>) -> Tensor<1> {
    let soft = x.clone().abs().neg().exp().log1p();
    (relu(x.clone()) - x * y + soft).mean()
}

/// The value of a `[1]` tensor.
pub(crate) fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

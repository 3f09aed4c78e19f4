//! The compact payload of shipped weight files: every matrix in 8-bit integers with one f32
//! scale per output column, every vector (biases, LayerNorm) in f16. A quarter of the f32
//! size, so the trained `small()` network fits the page's download budget (issue 7) inside
//! the wasm. Training checkpoints keep burn's exact f32 record; this is for inference only.
//!
//! Layout after [`MAGIC`]: the tensor count (u32), then per float parameter, in the
//! module's visiting order: rank (u8), dims (u32 each), then for rank 1 the f16 values, for
//! higher ranks the f32 absolute maximum of each column of the last dimension followed by
//! the row-major i8 values (value = q · max / 127). All little-endian.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor, TensorData};
use half::f16;

use super::net::Network;
use crate::{Error, Result};

/// First bytes of a compact payload (a burn record starts otherwise).
pub const MAGIC: &[u8; 4] = b"TGQ8";

/// The compact payload of `network`'s parameters. Errors when a parameter cannot be read.
pub(crate) fn encode(network: &Network) -> Result<Vec<u8>> {
    let mut writer = Writer {
        out: Vec::new(),
        count: 0,
        error: None,
    };
    writer.out.extend_from_slice(MAGIC);
    writer.out.extend_from_slice(&[0; 4]);
    network.visit(&mut writer);
    if let Some(e) = writer.error {
        return Err(e);
    }
    let count = writer.count.to_le_bytes();
    writer.out[4..8].copy_from_slice(&count);
    Ok(writer.out)
}

/// Whether `payload` is a compact payload.
pub(crate) fn is_compact(payload: &[u8]) -> bool {
    payload.starts_with(MAGIC)
}

/// Loads a compact payload into `network` (built from the same config), on `device`.
/// Errors on truncated bytes or a parameter whose shape differs.
pub(crate) fn decode(payload: &[u8], network: Network, device: &Device) -> Result<Network> {
    let mut reader = Reader {
        bytes: payload,
        at: MAGIC.len(),
        device: device.clone(),
        error: None,
    };
    let count = reader.u32()?;
    let mut loaded = Reader::counted(reader, count);
    let network = network.map(&mut loaded);
    if let Some(e) = loaded.reader.error {
        return Err(e);
    }
    if loaded.left != 0 || loaded.reader.at != payload.len() {
        return Err(Error::Model(
            "compact weights do not match their config (parameter count or size)".into(),
        ));
    }
    Ok(network)
}

struct Writer {
    out: Vec<u8>,
    count: u32,
    error: Option<Error>,
}

impl ModuleVisitor for Writer {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if self.error.is_some() {
            return;
        }
        let tensor = param.val();
        let dims = tensor.dims();
        let values = match tensor.into_data().convert::<f32>().try_into_vec::<f32>() {
            Ok(v) => v,
            Err(e) => {
                self.error = Some(Error::Model(format!("cannot read a parameter: {e:?}")));
                return;
            }
        };
        self.count += 1;
        self.out.push(D as u8);
        for d in dims {
            self.out.extend_from_slice(&(d as u32).to_le_bytes());
        }
        if D == 1 {
            for v in values {
                self.out.extend_from_slice(&f16::from_f32(v).to_le_bytes());
            }
            return;
        }
        let columns = dims[D - 1].max(1);
        let mut max = vec![0f32; columns];
        for (i, v) in values.iter().enumerate() {
            let m = &mut max[i % columns];
            *m = m.max(v.abs());
        }
        for m in &max {
            self.out.extend_from_slice(&m.to_le_bytes());
        }
        for (i, v) in values.iter().enumerate() {
            let m = max[i % columns];
            let q = if m > 0.0 {
                (v / m * 127.0).round()
            } else {
                0.0
            };
            self.out.push(q.clamp(-127.0, 127.0) as i8 as u8);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    device: Device,
    error: Option<Error>,
}

impl<'a> Reader<'a> {
    fn counted(reader: Reader<'a>, count: u32) -> Loader<'a> {
        Loader {
            reader,
            left: count,
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| Error::Model("compact weights are truncated".into()))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// The next tensor, which must have `dims`.
    fn tensor<const D: usize>(&mut self, dims: [usize; D]) -> Result<Tensor<D>> {
        let rank = self.take(1)?[0] as usize;
        let stored = (0..rank)
            .map(|_| self.u32().map(|d| d as usize))
            .collect::<Result<Vec<_>>>()?;
        if stored != dims {
            return Err(Error::Model(format!(
                "compact weights do not match their config: a parameter of shape {stored:?} where {dims:?} is expected"
            )));
        }
        let n: usize = dims.iter().product();
        let values = if D == 1 {
            self.take(2 * n)?
                .chunks_exact(2)
                .map(|b| f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect()
        } else {
            let columns = dims[D - 1].max(1);
            let max: Vec<f32> = self
                .take(4 * columns)?
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if !max.iter().all(|m| m.is_finite()) {
                return Err(Error::Model(
                    "compact weights have a non-finite scale".into(),
                ));
            }
            self.take(n)?
                .iter()
                .enumerate()
                .map(|(i, &q)| q as i8 as f32 / 127.0 * max[i % columns])
                .collect::<Vec<f32>>()
        };
        Ok(Tensor::from_data(
            TensorData::new(values, dims),
            &self.device,
        ))
    }
}

/// Replaces each float parameter, in visiting order, by the next stored tensor.
struct Loader<'a> {
    reader: Reader<'a>,
    left: u32,
}

impl ModuleMapper for Loader<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        if self.reader.error.is_some() {
            return param;
        }
        if self.left == 0 {
            self.reader.error = Some(Error::Model(
                "compact weights hold fewer parameters than their config needs".into(),
            ));
            return param;
        }
        self.left -= 1;
        let dims = param.val().dims();
        match self.reader.tensor(dims) {
            // The loaded value keeps the parameter's gradient tracking, so a compact file
            // can also start a fine-tuning run (`topgen train --init`).
            Ok(t) => param.map(|old| {
                let tracked = old.is_require_grad();
                t.set_require_grad(tracked)
            }),
            Err(e) => {
                self.reader.error = Some(e);
                param
            }
        }
    }
}

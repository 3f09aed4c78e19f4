//! Weight files of the TopGen network (Sections 4.1-4.2): a small header with the format
//! version and the [`ModelConfig`], then the parameters, either as burn's exact f32 record
//! (burnpack; training checkpoints) or in the [`compact`] form (8-bit; shipped weights).
//!
//! Layout, all integers little-endian:
//! `b"TOPGENW\0"` · format version u32 · config length u32 · FNV-1a 64 hash of the
//! payload u64 · config JSON · payload. The hash catches corruption that the record itself
//! would load silently (flipped bits inside a tensor).

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};

use super::compact;
use super::config::ModelConfig;
use super::net::Network;
use crate::{Error, Result};

/// First bytes of every weight file.
pub const MAGIC: &[u8; 8] = b"TOPGENW\0";

/// Version of the weight file layout this build reads and writes. Bump it when the layout
/// or the meaning of a parameter changes. 3: the face head weighs candidate crosses
/// (version 2's head gave two world vectors; same shapes, another meaning).
pub const FORMAT_VERSION: u32 = 3;

/// The last format version whose face head gave world vectors: fine-tuning reads it with
/// a fresh face head ([`decode_for_fine_tuning`]).
#[cfg(feature = "train")]
const WORLD_VECTOR_FACE_HEAD: u32 = 2;

/// Trained weights of [`ModelConfig::small`] built into the crate, used when a caller gives
/// none, so the CLI, node and the page take the learned path out of the box (issues 5-6).
/// `crate/assets/small.topgenw` is the compact form (`topgen pack`) of the `topgen train`
/// run the README describes, with 64 + 64 anchors. A `static`, not a `const`: a constant's
/// bytes may be copied into every codegen unit that uses them (it was twice in the wasm).
pub static EMBEDDED: Option<&[u8]> = Some(include_bytes!("../../assets/small.topgenw"));

/// The weight file a run uses: `given` (a file, fetched bytes), else [`EMBEDDED`], else
/// none (the classical path).
pub fn or_embedded(given: Option<&[u8]>) -> Option<&[u8]> {
    given.or(EMBEDDED)
}

/// The bytes of a weight file for `network` of shape `config` (Section 4's parameters),
/// with burn's exact f32 record as payload (training checkpoints).
pub(crate) fn encode(config: &ModelConfig, network: Network) -> Result<Vec<u8>> {
    let pack = network
        .into_record()
        .into_bytes()
        .map_err(|e| Error::Model(format!("cannot write the weights: {e}")))?;
    with_header(config, &pack)
}

/// The bytes of a weight file with the [`compact`] payload (8-bit matrices, f16
/// vectors): the form shipped in the build.
pub(crate) fn encode_compact(config: &ModelConfig, network: &Network) -> Result<Vec<u8>> {
    with_header(config, &compact::encode(network)?)
}

fn with_header(config: &ModelConfig, pack: &[u8]) -> Result<Vec<u8>> {
    let json = serde_json::to_vec(config)
        .map_err(|e| Error::Model(format!("cannot write the model config: {e}")))?;
    let mut out = Vec::with_capacity(HEADER + json.len() + pack.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&fnv1a(pack).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(pack);
    Ok(out)
}

/// Bytes before the config JSON.
pub(crate) const HEADER: usize = 24;

/// FNV-1a, 64 bits: a cheap, dependency-free checksum of the payload.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Reads the header of a weight file: its config, and where the burnpack payload starts.
pub(crate) fn header(bytes: &[u8]) -> Result<(ModelConfig, usize)> {
    header_of_versions(bytes, &[FORMAT_VERSION]).map(|(config, end, _)| (config, end))
}

/// [`header`] for a file of any of the format versions `accepted`, with its version.
fn header_of_versions(bytes: &[u8], accepted: &[u32]) -> Result<(ModelConfig, usize, u32)> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(Error::Model(
            "not a TopGen weight file (too short, or bad magic bytes)".into(),
        ));
    }
    let word =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let version = word(8);
    if !accepted.contains(&version) {
        return Err(Error::Model(format!(
            "weight file format version {version}, this build reads version {FORMAT_VERSION}"
        )));
    }
    let len = word(12) as usize;
    let end = HEADER
        .checked_add(len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| Error::Model("weight file truncated inside its config".into()))?;
    let config: ModelConfig = serde_json::from_slice(&bytes[HEADER..end])
        .map_err(|e| Error::Model(format!("weight file has an unreadable config: {e}")))?;
    config.validate()?;
    let mut hash = [0u8; 8];
    hash.copy_from_slice(&bytes[16..24]);
    if fnv1a(&bytes[end..]) != u64::from_le_bytes(hash) {
        return Err(Error::Model(
            "corrupt weights: the checksum of the parameters does not match (truncated or damaged file)".into(),
        ));
    }
    Ok((config, end, version))
}

/// The network stored in `bytes`, on `device`; errors when the bytes are not a weight file,
/// are of another format version, are corrupt, or do not match their own config.
pub(crate) fn decode(bytes: &[u8], device: &Device) -> Result<(ModelConfig, Network)> {
    let (config, start) = header(bytes)?;
    decode_payload(config, &bytes[start..], device)
}

/// [`decode`] for the start of a fine-tuning run: also reads format version 2, whose face
/// head is then drawn afresh (its outputs meant world vectors; the encoder and the edge
/// branch keep their trained weights).
#[cfg(feature = "train")]
pub(crate) fn decode_for_fine_tuning(
    bytes: &[u8],
    device: &Device,
) -> Result<(ModelConfig, Network)> {
    let (config, start, version) =
        header_of_versions(bytes, &[WORLD_VECTOR_FACE_HEAD, FORMAT_VERSION])?;
    let (config, network) = decode_payload(config, &bytes[start..], device)?;
    let network = if version == WORLD_VECTOR_FACE_HEAD {
        network.with_fresh_face_head(&config, 0, device)
    } else {
        network
    };
    Ok((config, network))
}

/// The network of shape `config` stored in `payload` (compact or burnpack).
fn decode_payload(
    config: ModelConfig,
    payload: &[u8],
    device: &Device,
) -> Result<(ModelConfig, Network)> {
    if compact::is_compact(payload) {
        let network = compact::decode(payload, Network::random(&config, 0, device), device)?;
        return Ok((config, network));
    }
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(payload.to_vec()))
        .map_err(|e| Error::Model(format!("corrupt weights: {e}")))?;
    let network = Network::random(&config, 0, device)
        .try_load_record(record)
        .map_err(|e| Error::Model(format!("weights do not match their config: {e}")))?;
    Ok((config, network))
}

//! Model files in the safetensors format, through the `safetensors` crate (Hugging Face's reference
//! implementation): named `F32` tensors and the `__metadata__` string map, as the networks and
//! checkpoints of this library need them.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};

use safetensors::tensor::{Dtype, SafeTensorError, TensorInfo, View};

use crate::error::NnError;

/// A named `f32` tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// The tensor's name, e.g. `dense0.w`.
    pub name: String,
    /// Its shape, outermost first.
    pub shape: Vec<usize>,
    /// Its elements, row-major.
    pub data: Vec<f32>,
}

impl Tensor {
    /// A tensor from its parts.
    #[must_use]
    pub fn new(name: impl Into<String>, shape: Vec<usize>, data: Vec<f32>) -> Self {
        Self { name: name.into(), shape, data }
    }
}

/// The contents of a safetensors file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SafeTensors {
    /// The tensors, in the order of their data in the file (the crate writes them by name).
    pub tensors: Vec<Tensor>,
    /// The `__metadata__` map (empty if absent).
    pub metadata: BTreeMap<String, String>,
}

impl SafeTensors {
    /// The tensor called `name`, if present.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.tensors.iter().find(|t| t.name == name)
    }
}

/// The tensor called `name` or [`NnError::MissingTensor`].
pub(crate) fn find<'a>(tensors: &'a [Tensor], name: &str) -> Result<&'a Tensor, NnError> {
    tensors.iter().find(|t| t.name == name).ok_or_else(|| NnError::MissingTensor { name: name.to_owned() })
}

/// [`NnError::ShapeMismatch`] unless `t` has shape `shape`.
pub(crate) fn expect_shape(t: &Tensor, shape: &[usize]) -> Result<(), NnError> {
    if t.shape == shape {
        Ok(())
    } else {
        Err(NnError::ShapeMismatch { name: t.name.clone(), expected: shape.to_vec(), actual: t.shape.clone() })
    }
}

/// An `f32` tensor as the crate's writer sees it: little-endian bytes.
struct F32View<'a>(&'a Tensor);

impl View for F32View<'_> {
    fn dtype(&self) -> Dtype {
        Dtype::F32
    }
    fn shape(&self) -> &[usize] {
        &self.0.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Owned(self.0.data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
    fn data_len(&self) -> usize {
        self.0.data.len() * 4
    }
}

/// Serialises `tensors` (unique names) and `metadata`. The crate orders the data by name and pads
/// the header to a multiple of 8 bytes; a tensor whose data does not fill its shape is an error.
pub fn save_safetensors(tensors: &[Tensor], metadata: &BTreeMap<String, String>) -> Result<Vec<u8>, NnError> {
    for t in tensors {
        let count = t.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        if count != Some(t.data.len()) {
            return Err(bad(&t.name, format!("{} values do not fill shape {:?}", t.data.len(), t.shape)));
        }
    }
    let info: Option<HashMap<String, String>> =
        (!metadata.is_empty()).then(|| metadata.iter().map(|(k, v)| (k.clone(), v.clone())).collect());
    let bytes = safetensors::serialize(tensors.iter().map(|t| (t.name.as_str(), F32View(t))), info)
        .map_err(|e| NnError::BadHeader(format!("cannot write: {e}")))?;
    canonical_header(&bytes)
}

/// The same file with its header's keys sorted. The crate keeps the metadata in a `HashMap`, so
/// its key order (and the file's bytes) would change from run to run; every file this project
/// writes is byte-identical for the same inputs, so the header is written again in key order (the
/// same length, padded with spaces to a multiple of 8 as the crate does; the data is untouched).
fn canonical_header(bytes: &[u8]) -> Result<Vec<u8>, NnError> {
    let broken = |why: String| NnError::BadHeader(format!("cannot write: {why}"));
    let n = bytes.first_chunk::<8>().map(|b| u64::from_le_bytes(*b)).ok_or_else(|| broken("no header".into()))?;
    let n = usize::try_from(n).map_err(|e| broken(e.to_string()))?;
    let (header, data) = bytes[8..].split_at_checked(n).ok_or_else(|| broken("short header".into()))?;
    let mut entries: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| broken(e.to_string()))?;
    if let Some(meta) = entries.get_mut("__metadata__") {
        // Sorted whatever serde_json's map type is (`preserve_order` keeps insertion order).
        let sorted: BTreeMap<String, String> =
            serde_json::from_value(meta.take()).map_err(|e| broken(e.to_string()))?;
        *meta = serde_json::to_value(sorted).map_err(|e| broken(e.to_string()))?;
    }
    let mut text = serde_json::to_vec(&entries).map_err(|e| broken(e.to_string()))?;
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + data.len());
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(data);
    Ok(out)
}

fn bad(name: &str, reason: impl Into<String>) -> NnError {
    NnError::BadTensor { name: name.to_owned(), reason: reason.into() }
}

/// The crate's error in this library's words, naming the tensor where the crate does.
fn from_crate(e: SafeTensorError) -> NnError {
    match e {
        SafeTensorError::InvalidOffset(name) => bad(&name, "data_offsets do not follow the previous tensor's"),
        SafeTensorError::MetadataIncompleteBuffer => {
            NnError::BadHeader("the tensors' data does not cover the file's data section exactly".into())
        }
        SafeTensorError::InvalidHeaderDeserialization(e) => {
            NnError::BadHeader(format!("not a safetensors header: {e}"))
        }
        other => NnError::BadHeader(other.to_string()),
    }
}

/// Parses safetensors bytes; every error names the tensor or the part of the file at fault.
/// Length checks come first, so a short file says how many bytes it lacks.
pub fn load_safetensors(bytes: &[u8]) -> Result<SafeTensors, NnError> {
    let avail = |n: usize| n as u64;
    let Some(len_bytes) = bytes.first_chunk::<8>() else {
        return Err(NnError::Truncated { what: "the header length".into(), needed: 8, available: avail(bytes.len()) });
    };
    let header_len = u64::from_le_bytes(*len_bytes);
    let rest = avail(bytes.len() - 8);
    if header_len > rest {
        return Err(NnError::Truncated { what: "the header".into(), needed: header_len, available: rest });
    }
    let header_len = usize::try_from(header_len).unwrap_or(usize::MAX);
    let (text, data) = bytes[8..].split_at(header_len);
    // Each entry as the crate's own `TensorInfo`, read before the crate validates the whole
    // header, so that an error can name the tensor at fault and say how many bytes a short file lacks.
    let raw: BTreeMap<String, serde_json::Value> = serde_json::from_slice(text).map_err(|e| match e.classify() {
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof => {
            NnError::BadHeader(format!("not json: {e}"))
        }
        _ => NnError::BadHeader(format!("not a json object of tensors: {e}")),
    })?;
    let mut entries = Vec::with_capacity(raw.len());
    for (name, entry) in raw {
        if name == "__metadata__" {
            continue;
        }
        let info: TensorInfo = serde_json::from_value(entry).map_err(|e| bad(&name, e.to_string()))?;
        entries.push((info.data_offsets.0, name, info));
    }
    entries.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    for (_, name, info) in &entries {
        if info.dtype != Dtype::F32 {
            return Err(bad(name, format!("dtype {:?} is not supported (only F32)", info.dtype)));
        }
        let (start, end) = info.data_offsets;
        let count =
            info.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| bad(name, "shape overflows"))?;
        if end < start || end - start != count.saturating_mul(4) {
            return Err(bad(
                name,
                format!("data_offsets [{start}, {end}] do not hold {count} f32 values of shape {:?}", info.shape),
            ));
        }
        if end > data.len() {
            return Err(NnError::Truncated {
                what: format!("tensor `{name}`"),
                needed: avail(end),
                available: avail(data.len()),
            });
        }
    }
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes).map_err(from_crate)?;
    let file = safetensors::SafeTensors::deserialize(bytes).map_err(from_crate)?;
    let mut out = SafeTensors {
        metadata: header
            .metadata()
            .as_ref()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default(),
        ..SafeTensors::default()
    };
    for (_, name, _) in entries {
        let view = file.tensor(&name).map_err(from_crate)?;
        let data = view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        out.tensors.push(Tensor { shape: view.shape().to_vec(), name, data });
    }
    Ok(out)
}

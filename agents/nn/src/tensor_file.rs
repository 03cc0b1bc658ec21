//! The safetensors format, written and read by hand: an 8-byte little-endian header length, a
//! JSON header (`dtype`, `shape`, `data_offsets` per tensor, an optional `__metadata__` string
//! map), then the raw little-endian data. Only `F32` tensors are supported.

use std::collections::BTreeMap;

use serde_json::{Map, Value, json};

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
    /// The tensors, in the order of their data in the file.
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

/// Serialises `tensors` (unique names; data written in the given order) and `metadata`.
/// The header is padded with spaces to a multiple of 8 bytes, as the reference writer does.
#[must_use]
pub fn save_safetensors(tensors: &[Tensor], metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let mut header = Map::new();
    if !metadata.is_empty() {
        header.insert("__metadata__".into(), json!(metadata));
    }
    let mut offset = 0usize;
    for t in tensors {
        let bytes = t.data.len() * 4;
        header.insert(
            t.name.clone(),
            json!({ "dtype": "F32", "shape": t.shape, "data_offsets": [offset, offset + bytes] }),
        );
        offset += bytes;
    }
    let mut text = Value::Object(header).to_string().into_bytes();
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + offset);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    for t in tensors {
        for v in &t.data {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

fn bad(name: &str, reason: impl Into<String>) -> NnError {
    NnError::BadTensor { name: name.to_owned(), reason: reason.into() }
}

fn usize_list(name: &str, field: &str, v: Option<&Value>) -> Result<Vec<usize>, NnError> {
    let arr = v.and_then(Value::as_array).ok_or_else(|| bad(name, format!("`{field}` is missing or not an array")))?;
    arr.iter()
        .map(|x| {
            x.as_u64()
                .and_then(|u| usize::try_from(u).ok())
                .ok_or_else(|| bad(name, format!("`{field}` holds {x}, not a non-negative integer")))
        })
        .collect()
}

/// Parses safetensors bytes; every error names the tensor or the part of the file at fault.
pub fn load_safetensors(bytes: &[u8]) -> Result<SafeTensors, NnError> {
    let avail = |n: usize| n as u64;
    let Some(len_bytes) = bytes.first_chunk::<8>() else {
        return Err(NnError::Truncated { what: "the header length".into(), needed: 8, available: avail(bytes.len()) });
    };
    let header_len = u64::from_le_bytes(*len_bytes);
    let rest = &bytes[8..];
    if header_len > avail(rest.len()) {
        return Err(NnError::Truncated { what: "the header".into(), needed: header_len, available: avail(rest.len()) });
    }
    let header_len = usize::try_from(header_len).unwrap_or(usize::MAX);
    let (header, data) = rest.split_at(header_len);
    let header = std::str::from_utf8(header).map_err(|e| NnError::BadHeader(format!("not utf-8: {e}")))?;
    let header: Value = serde_json::from_str(header).map_err(|e| NnError::BadHeader(format!("not json: {e}")))?;
    let Value::Object(header) = header else {
        return Err(NnError::BadHeader("the header is not a json object".into()));
    };
    let mut out = SafeTensors::default();
    let mut entries = Vec::new();
    for (name, entry) in &header {
        if name == "__metadata__" {
            let Value::Object(m) = entry else {
                return Err(NnError::BadHeader("`__metadata__` is not an object".into()));
            };
            for (k, v) in m {
                let Value::String(s) = v else {
                    return Err(NnError::BadHeader(format!("metadata `{k}` is not a string")));
                };
                out.metadata.insert(k.clone(), s.clone());
            }
            continue;
        }
        let Value::Object(entry) = entry else { return Err(bad(name, "the entry is not an object")) };
        match entry.get("dtype").and_then(Value::as_str) {
            Some("F32") => {}
            Some(other) => return Err(bad(name, format!("dtype {other} is not supported (only F32)"))),
            None => return Err(bad(name, "`dtype` is missing")),
        }
        let shape = usize_list(name, "shape", entry.get("shape"))?;
        let offs = usize_list(name, "data_offsets", entry.get("data_offsets"))?;
        let &[start, end] = offs.as_slice() else { return Err(bad(name, "`data_offsets` needs two numbers")) };
        let count =
            shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| bad(name, "shape overflows"))?;
        if end < start || end - start != count.saturating_mul(4) {
            return Err(bad(
                name,
                format!("data_offsets [{start}, {end}] do not hold {count} f32 values of shape {shape:?}"),
            ));
        }
        if end > data.len() {
            return Err(NnError::Truncated {
                what: format!("tensor `{name}`"),
                needed: avail(end),
                available: avail(data.len()),
            });
        }
        entries.push((start, name.clone(), shape, end));
    }
    entries.sort();
    for (start, name, shape, end) in entries {
        let data =
            data[start..end].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4]))).collect();
        out.tensors.push(Tensor { name, shape, data });
    }
    Ok(out)
}

//! The library's error type: what is wrong with a checkpoint, naming the tensor.

/// An error reading a checkpoint or loading tensors into a model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NnError {
    /// The bytes end before the header or a tensor's data does.
    #[error("safetensors data is truncated: {what} needs {needed} bytes but {available} are left")]
    Truncated {
        /// What was being read (the header length, the header, or a tensor name).
        what: String,
        /// Bytes needed.
        needed: u64,
        /// Bytes available.
        available: u64,
    },
    /// The JSON header is malformed.
    #[error("bad safetensors header: {0}")]
    BadHeader(String),
    /// A tensor's header entry is malformed (dtype, shape or offsets).
    #[error("bad tensor `{name}`: {reason}")]
    BadTensor {
        /// The tensor's name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A model needs a tensor that the checkpoint lacks.
    #[error("missing tensor `{name}`")]
    MissingTensor {
        /// The tensor's name.
        name: String,
    },
    /// A tensor has a different shape than the model needs.
    #[error("tensor `{name}` has shape {actual:?}, expected {expected:?}")]
    ShapeMismatch {
        /// The tensor's name.
        name: String,
        /// The shape the model needs.
        expected: Vec<usize>,
        /// The shape in the checkpoint.
        actual: Vec<usize>,
    },
}

//! A small, deterministic neural-network library for sds agents: dense layers, GRU layers, Adam,
//! losses and safetensors serialisation, in pure Rust over `f32`.
//!
//! Why not candle (or burn, tch, ort): bit-identical results on any thread count are a project
//! invariant, and a general framework's kernels pick their blocking and threading at run time;
//! build time on the project's 2-core machine matters, and a framework brings hundreds of
//! crates; and we need only dense and GRU layers with their gradients. So this crate is a few
//! hundred lines with four small dependencies (`libm`, `safetensors`, `serde_json`, `thiserror`).
//!
//! Properties the rest of the project relies on:
//! - Determinism: every kernel sums in a fixed order, no threads, no SIMD intrinsics, no
//!   `unsafe`, no fused multiply-add; transcendental functions come from `libm`, so native and
//!   `wasm32-wasip2` builds give bit-identical outputs for the same weights and inputs.
//! - Speed from layout: weights are `outputs × inputs` row-major (PyTorch's convention), and the
//!   kernels walk contiguous rows (an eight-lane dot product in the forward pass, `i-k-j` axpy
//!   loops in the backward pass) which LLVM auto-vectorises.
//! - No IO: models and checkpoints go to and from bytes ([`save_safetensors`],
//!   [`load_safetensors`]); the caller reads and writes files.
//!
//! Training is explicit: `forward_train` returns the output and a tape, `backward` accumulates
//! parameter gradients into a [`Grads`] and returns the gradient with respect to the input, and
//! [`Adam::step`] updates any model that implements [`Params`].

mod adam;
mod dense;
mod error;
mod gru;
mod linalg;
mod loss;
mod params;
mod rng;
mod tensor_file;

pub use adam::Adam;
pub use dense::{Activation, Dense, Mlp, MlpTape};
pub use error::NnError;
pub use gru::{Gru, GruNet, GruNetConfig, GruNetTape, GruTape};
pub use loss::{huber, masked_huber, masked_mse, mse};
pub use params::{Grads, Params};
pub use rng::Rng;
pub use tensor_file::{SafeTensors, Tensor, load_safetensors, save_safetensors};

//! Gradient checks, parameter counts of the paper's tables, training, determinism and the
//! safetensors format.
#![expect(clippy::unwrap_used, reason = "tests")]

use std::collections::BTreeMap;

use sds_nn::{
    Activation, Adam, Dense, Grads, Gru, GruNet, GruNetConfig, Mlp, NnError, Params, Rng, Tensor, huber,
    load_safetensors, masked_huber, masked_mse, mse, save_safetensors,
};

/// Compares analytic gradients (of `loss = Σ c ⊙ f(model)`) with central differences for
/// every parameter and the input.
fn check_gradients<M: Params + Clone>(
    model: &M,
    x: &[f32],
    forward: impl Fn(&M, &[f32]) -> Vec<f32>,
    backward: impl Fn(&M, &[f32], &[f32], &mut Grads) -> Vec<f32>,
) {
    let mut rng = Rng::new(99);
    let out = forward(model, x);
    let c: Vec<f32> = out.iter().map(|_| rng.uniform(-1.0, 1.0)).collect();
    let loss = |m: &M, x: &[f32]| -> f64 { forward(m, x).iter().zip(&c).map(|(o, c)| f64::from(o * c)).sum() };
    let mut grads = Grads::zeros(model);
    let gx = backward(model, x, &c, &mut grads);
    let eps = 1e-3f32;
    let close = |a: f32, n: f64, what: &str| {
        #[expect(clippy::cast_possible_truncation, reason = "comparison in f32")]
        let n = n as f32;
        assert!((a - n).abs() <= 1e-2 * a.abs().max(n.abs()) + 2e-3, "{what}: analytic {a} vs numeric {n}");
    };
    for (ti, g) in grads.tensors.iter().enumerate() {
        for (i, &gi) in g.iter().enumerate() {
            let mut plus = model.clone();
            plus.params_mut()[ti][i] += eps;
            let mut minus = model.clone();
            minus.params_mut()[ti][i] -= eps;
            let num = (loss(&plus, x) - loss(&minus, x)) / (2.0 * f64::from(eps));
            close(gi, num, &format!("param tensor {ti} [{i}]"));
        }
    }
    for i in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[i] += eps;
        xm[i] -= eps;
        let num = (loss(model, &xp) - loss(model, &xm)) / (2.0 * f64::from(eps));
        close(gx[i], num, &format!("input [{i}]"));
    }
}

fn randn(rng: &mut Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.normal()).collect()
}

#[test]
fn dense_gradients_match_finite_differences() {
    let mut rng = Rng::new(1);
    let mut d = Dense::new(4, 3, &mut rng);
    d.b = randn(&mut rng, 3);
    let x = randn(&mut rng, 2 * 4);
    check_gradients(
        &d,
        &x,
        |m, x| m.forward(x, 2),
        |m, x, g, gr| {
            let (gw, gb) = gr.tensors.split_at_mut(1);
            m.backward(x, 2, g, &mut gw[0], &mut gb[0])
        },
    );
}

#[test]
fn mlp_gradients_match_finite_differences() {
    for (seed, hidden) in [(2, Activation::Relu), (3, Activation::Identity)] {
        let mut rng = Rng::new(seed);
        let mlp = Mlp::new(&[3, 6, 5, 2], hidden, Activation::Identity, &mut rng);
        let x = randn(&mut rng, 3 * 3);
        check_gradients(
            &mlp,
            &x,
            |m, x| m.forward(x, 3),
            |m, x, g, gr| {
                let (_, tape) = m.forward_train(x, 3);
                m.backward(&tape, g, gr)
            },
        );
    }
}

#[test]
fn gru_gradients_match_finite_differences() {
    let mut rng = Rng::new(4);
    let mut gru = Gru::new(3, 4, &mut rng);
    gru.b_ih = randn(&mut rng, 12);
    gru.b_hh = randn(&mut rng, 12);
    let (batch, steps) = (2, 5);
    let x = randn(&mut rng, batch * steps * 3);
    check_gradients(
        &gru,
        &x,
        |m, x| m.forward(x, batch, steps),
        |m, x, g, gr| {
            let (_, tape) = m.forward_train(x, batch, steps);
            m.backward(&tape, g, gr)
        },
    );
}

#[test]
fn grunet_gradients_match_finite_differences() {
    let mut rng = Rng::new(5);
    let cfg = GruNetConfig { inputs: 3, hidden0: 4, hidden1: 3, dense: 5, outputs: 2 };
    let net = GruNet::with_config(&cfg, &mut rng);
    let (batch, steps) = (2, 4);
    let x = randn(&mut rng, batch * steps * 3);
    check_gradients(
        &net,
        &x,
        |m, x| m.forward(x, batch, steps),
        |m, x, g, gr| {
            let (_, tape) = m.forward_train(x, batch, steps);
            m.backward(&tape, g, gr)
        },
    );
}

#[test]
fn inference_equals_training_forward() {
    let mut rng = Rng::new(6);
    let net = GruNet::new(28, 20, &mut rng);
    let x = randn(&mut rng, 3 * 7 * 28);
    assert_eq!(net.forward(&x, 3, 7), net.forward_train(&x, 3, 7).0);
    let mlp = Mlp::new(&[3, 600, 600, 800, 4], Activation::Relu, Activation::Identity, &mut rng);
    let x = randn(&mut rng, 5 * 3);
    assert_eq!(mlp.forward(&x, 5), mlp.forward_train(&x, 5).0);
    // A batch row gives the same answer as that row alone.
    assert_eq!(mlp.forward(&x[3..6], 1), mlp.forward(&x, 5)[4..8]);
}

#[test]
fn parameter_counts_match_the_paper() {
    let mut rng = Rng::new(7);
    // Table A.1: 3 → 600 → 600 → 800 → 4.
    let dqn = Mlp::new(&[3, 600, 600, 800, 4], Activation::Relu, Activation::Identity, &mut rng);
    assert_eq!(dqn.param_count(), (3 * 600 + 600) + (600 * 600 + 600) + (600 * 800 + 800) + (800 * 4 + 4));
    assert_eq!(dqn.param_count(), 847_004);
    // Table A.2: 18,048, 24,960, 2,600 and 820 for 30 × 28 inputs and 20 outputs.
    assert_eq!(Gru::new(28, 64, &mut rng).param_count(), 18_048);
    assert_eq!(Gru::new(64, 64, &mut rng).param_count(), 24_960);
    let net = GruNet::new(28, 20, &mut rng);
    assert_eq!(net.head.layers[0].0.param_count(), 2_600);
    assert_eq!(net.head.layers[1].0.param_count(), 820);
    assert_eq!(net.param_count(), 46_428);
    assert_eq!(Params::param_count(&net), 46_428);
}

#[test]
fn recurrent_kernels_are_orthogonal() {
    let gru = Gru::new(5, 8, &mut Rng::new(8));
    let w = &gru.w_hh[8 * 8..2 * 8 * 8];
    for i in 0..8 {
        for j in 0..8 {
            let d: f32 = (0..8).map(|k| w[i * 8 + k] * w[j * 8 + k]).sum();
            assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
        }
    }
}

/// Fits `y = sin(x0) + x1²` with an MLP; returns the initial and final loss and the weights.
fn toy_regression(seed: u64, steps: usize) -> (f32, f32, Mlp) {
    let mut rng = Rng::new(seed);
    let mut mlp = Mlp::new(&[2, 16, 16, 1], Activation::Relu, Activation::Identity, &mut rng);
    let x: Vec<f32> = (0..64 * 2).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let y: Vec<f32> = x.chunks(2).map(|p| p[0].sin() + p[1] * p[1]).collect();
    let mut adam = Adam::new(1e-2).with_clip_norm(5.0);
    let mut grads = Grads::zeros(&mlp);
    let first = mse(&mlp.forward(&x, 64), &y).0;
    for _ in 0..steps {
        let (p, tape) = mlp.forward_train(&x, 64);
        let (_, g) = mse(&p, &y);
        grads.zero();
        mlp.backward(&tape, &g, &mut grads);
        adam.step(&mut mlp, &grads);
    }
    (first, mse(&mlp.forward(&x, 64), &y).0, mlp)
}

#[test]
fn adam_lowers_a_toy_regression_loss() {
    let (first, last, _) = toy_regression(9, 300);
    assert!(last < 0.1 * first, "loss {first} → {last}");
}

#[test]
fn training_twice_with_one_seed_gives_identical_weights() {
    let (_, _, a) = toy_regression(10, 50);
    let (_, _, b) = toy_regression(10, 50);
    let bits = |m: &Mlp| m.params().iter().flat_map(|p| p.iter().map(|v| v.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    let (_, _, c) = toy_regression(11, 50);
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn grunet_trains_deterministically() {
    let run = || {
        let mut rng = Rng::new(12);
        let mut net =
            GruNet::with_config(&GruNetConfig { inputs: 4, hidden0: 8, hidden1: 8, dense: 6, outputs: 2 }, &mut rng);
        let x = randn(&mut rng, 4 * 6 * 4);
        let y = randn(&mut rng, 4 * 2);
        let mut adam = Adam::new(1e-2);
        let mut grads = Grads::zeros(&net);
        let first = mse(&net.forward(&x, 4, 6), &y).0;
        for _ in 0..100 {
            let (p, tape) = net.forward_train(&x, 4, 6);
            grads.zero();
            net.backward(&tape, &mse(&p, &y).1, &mut grads);
            adam.step(&mut net, &grads);
        }
        (first, mse(&net.forward(&x, 4, 6), &y).0, net)
    };
    let (first, last, a) = run();
    assert!(last < 0.5 * first, "loss {first} → {last}");
    assert_eq!(a, run().2);
}

#[test]
fn losses_and_masks() {
    let (l, g) = mse(&[1.0, 3.0], &[0.0, 1.0]);
    assert_eq!((l, g), (2.5, vec![1.0, 2.0]));
    let (l, g) = huber(&[0.5, 3.0], &[0.0, 0.0], 1.0);
    assert_eq!((l, g), ((0.125 + 2.5) / 2.0, vec![0.25, 0.5]));
    let (l, g) = masked_mse(&[1.0, 3.0, 5.0], &[0.0, 0.0, 9.0], &[true, false, false]);
    assert_eq!((l, g), (1.0, vec![2.0, 0.0, 0.0]));
    let (l, g) = masked_huber(&[1.0, -3.0], &[0.0, 0.0], &[false, true], 1.0);
    assert_eq!((l, g), (2.5, vec![0.0, -1.0]));
}

#[test]
fn gradient_clipping_bounds_the_norm() {
    let mut g = Grads { tensors: vec![vec![3.0, 0.0], vec![4.0]] };
    assert!((g.clip_global_norm(1.0) - 5.0).abs() < 1e-6);
    assert!((g.global_norm() - 1.0).abs() < 1e-6);
}

fn meta() -> BTreeMap<String, String> {
    BTreeMap::from([("variant".to_owned(), "test".to_owned()), ("seed".to_owned(), "3".to_owned())])
}

#[test]
fn safetensors_round_trip_is_bit_exact() {
    let mut rng = Rng::new(13);
    let net = GruNet::new(28, 20, &mut rng);
    let mut tensors = net.to_tensors();
    tensors.push(Tensor::new("odd", vec![2], vec![f32::MIN_POSITIVE, -0.0]));
    let bytes = save_safetensors(&tensors, &meta()).unwrap();
    // Byte-identical every time, whatever order the crate's metadata map iterates in.
    for _ in 0..8 {
        assert_eq!(save_safetensors(&tensors, &meta()).unwrap(), bytes);
    }
    let header_len = usize::try_from(u64::from_le_bytes(bytes[..8].try_into().unwrap())).unwrap();
    assert_eq!(header_len % 8, 0);
    let st = load_safetensors(&bytes).unwrap();
    assert_eq!(st.metadata, meta());
    let bits = |ts: &[Tensor]| {
        ts.iter()
            .map(|t| (t.name.clone(), t.shape.clone(), t.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
    };
    // The crate writes (and so the reader returns) the tensors in name order.
    let mut by_name = tensors.clone();
    by_name.sort_by(|a, b| a.name.cmp(&b.name));
    assert_eq!(bits(&st.tensors), bits(&by_name));
    assert_eq!(GruNet::from_tensors(&st.tensors).unwrap(), net);
    let mlp = Mlp::new(&[3, 5, 4], Activation::Relu, Activation::Identity, &mut rng);
    let back = Mlp::from_tensors(
        &load_safetensors(&save_safetensors(&mlp.to_tensors(), &BTreeMap::new()).unwrap()).unwrap().tensors,
        Activation::Relu,
        Activation::Identity,
    )
    .unwrap();
    assert_eq!(back, mlp);
    let mut other = Mlp::new(&[3, 5, 4], Activation::Relu, Activation::Identity, &mut rng);
    other.load_tensors(&mlp.to_tensors()).unwrap();
    assert_eq!(other, mlp);
}

/// The safetensors writer this crate had before it used the `safetensors` crate, kept to prove
/// that files it wrote (the shipped weights among them) still load: tensors in the given order,
/// the header padded with spaces.
fn old_writer(tensors: &[Tensor], metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let mut header = serde_json::Map::new();
    if !metadata.is_empty() {
        header.insert("__metadata__".into(), serde_json::json!(metadata));
    }
    let mut offset = 0usize;
    for t in tensors {
        let bytes = t.data.len() * 4;
        header.insert(
            t.name.clone(),
            serde_json::json!({ "dtype": "F32", "shape": t.shape, "data_offsets": [offset, offset + bytes] }),
        );
        offset += bytes;
    }
    let mut text = serde_json::Value::Object(header).to_string().into_bytes();
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&text);
    for t in tensors {
        out.extend(t.data.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}

#[test]
fn files_written_by_the_old_writer_still_load() {
    let mut rng = Rng::new(21);
    let net = GruNet::new(28, 20, &mut rng);
    // Data in the network's own order (gru0.*, then dense.*), not by name: the old layout.
    let old = old_writer(&net.to_tensors(), &meta());
    let st = load_safetensors(&old).unwrap();
    assert_eq!(st.metadata, meta());
    assert_eq!(GruNet::from_tensors(&st.tensors).unwrap(), net);
    // The tensors come back in the order of their data, as the old reader returned them.
    let names: Vec<_> = st.tensors.iter().map(|t| t.name.clone()).collect();
    let written: Vec<_> = net.to_tensors().iter().map(|t| t.name.clone()).collect();
    assert_eq!(names, written);
    // And the shipped DQN weights, written by the old code, load into a network.
    let shipped =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/weights/dqn_fig5.safetensors")).unwrap();
    let st = load_safetensors(&shipped).unwrap();
    assert_eq!(st.metadata.get("format").map(String::as_str), Some("sds-dqn"));
    assert!(st.tensors.iter().any(|t| t.name == "dense0.w"));
}

#[test]
fn a_tensor_that_does_not_fill_its_shape_is_not_written() {
    let err = save_safetensors(&[Tensor::new("w", vec![2, 3], vec![0.0; 5])], &BTreeMap::new()).unwrap_err();
    assert_eq!(err.to_string(), "bad tensor `w`: 5 values do not fill shape [2, 3]");
}

/// A file whose header is `json` followed by `data`.
fn raw(json: &str, data: &[u8]) -> Vec<u8> {
    let mut b = (json.len() as u64).to_le_bytes().to_vec();
    b.extend_from_slice(json.as_bytes());
    b.extend_from_slice(data);
    b
}

fn check_load_error(bytes: &[u8], want: &str) {
    let err = load_safetensors(bytes).unwrap_err().to_string();
    assert!(err.contains(want), "{err:?} should contain {want:?}");
}

#[test]
fn bad_bytes_give_each_error() {
    check_load_error(&[1, 2, 3], "truncated: the header length");
    check_load_error(&raw("{}", &[])[..9], "truncated: the header needs 2");
    check_load_error(&raw("{not json", &[]), "bad safetensors header: not json");
    check_load_error(&raw("[1]", &[]), "not a json object of tensors: invalid type: sequence");
    check_load_error(&raw(r#"{"__metadata__":{"a":1}}"#, &[]), "invalid type: integer `1`, expected a string");
    check_load_error(
        &raw(r#"{"w":{"dtype":"F16","shape":[1],"data_offsets":[0,2]}}"#, &[0; 2]),
        "bad tensor `w`: dtype F16",
    );
    check_load_error(
        &raw(r#"{"w":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}}"#, &[0; 4]),
        "bad tensor `w`: data_offsets",
    );
    check_load_error(
        &raw(r#"{"w":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}}"#, &[0; 4]),
        "bad tensor `w`: invalid value: integer `-1`, expected usize",
    );
    check_load_error(
        &raw(r#"{"w":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}}"#, &[0; 4]),
        "truncated: tensor `w` needs 8",
    );
    // Data that does not follow on from the tensor before it: the crate's own check, named.
    check_load_error(
        &raw(
            r#"{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"v":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}}"#,
            &[0; 12],
        ),
        "bad tensor `v`: data_offsets do not follow",
    );
    let mlp = Mlp::new(&[3, 5, 4], Activation::Relu, Activation::Identity, &mut Rng::new(14));
    let mut ts = mlp.to_tensors();
    let mut wrong = Mlp::new(&[3, 6, 4], Activation::Relu, Activation::Identity, &mut Rng::new(14));
    assert_eq!(
        wrong.load_tensors(&ts).unwrap_err(),
        NnError::ShapeMismatch { name: "dense0.w".into(), expected: vec![6, 3], actual: vec![5, 3] }
    );
    ts.retain(|t| t.name != "dense1.b");
    assert_eq!(
        Mlp::from_tensors(&ts, Activation::Relu, Activation::Identity).unwrap_err(),
        NnError::MissingTensor { name: "dense1.b".into() }
    );
    assert_eq!(GruNet::from_tensors(&ts).unwrap_err(), NnError::MissingTensor { name: "gru0.w_ih".into() });
}

#[test]
fn rng_is_seeded_and_in_range() {
    let (mut a, mut b) = (Rng::new(5), Rng::new(5));
    for _ in 0..1000 {
        let v = a.next_f32();
        assert!((0.0..1.0).contains(&v));
        assert_eq!(v.to_bits(), b.next_f32().to_bits());
        assert!(a.below(7) < 7);
        b.below(7);
    }
    let m: f32 = (0..10_000).map(|_| a.normal()).sum::<f32>() / 10_000.0;
    assert!(m.abs() < 0.05);
}

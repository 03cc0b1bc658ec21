//! Criterion benchmarks: the paper's DQN network (inference and a train step) and its GRU
//! predictor (inference for 11 sequences, a train step).

use criterion::{Criterion, criterion_group, criterion_main};
use sds_nn::{Activation, Adam, Grads, GruNet, Mlp, Rng, masked_mse, mse};

fn dqn_net(rng: &mut Rng) -> Mlp {
    Mlp::new(&[3, 600, 600, 800, 4], Activation::Relu, Activation::Identity, rng)
}

fn dqn(c: &mut Criterion) {
    let mut rng = Rng::new(1);
    let mut net = dqn_net(&mut rng);
    let x = [0.4f32, 0.2, 0.01];
    c.bench_function("dqn_3_600_600_800_4_infer_b1", |b| b.iter(|| net.forward(std::hint::black_box(&x), 1)));

    let batch = 32;
    let xs: Vec<f32> = (0..batch * 3).map(|_| rng.next_f32()).collect();
    let ts: Vec<f32> = (0..batch * 4).map(|_| rng.next_f32()).collect();
    let mask: Vec<bool> = (0..batch * 4).map(|i| i % 4 == (i / 4) % 4).collect();
    let mut adam = Adam::new(1e-3);
    let mut grads = Grads::zeros(&net);
    c.bench_function("dqn_train_step_b32", |b| {
        b.iter(|| {
            let (q, tape) = net.forward_train(&xs, batch);
            let (_, g) = masked_mse(&q, &ts, &mask);
            grads.zero();
            net.backward(&tape, &g, &mut grads);
            adam.step(&mut net, &grads);
        })
    });
}

fn gru(c: &mut Criterion) {
    let mut rng = Rng::new(2);
    let mut net = GruNet::new(28, 20, &mut rng);
    let (steps, inputs) = (30, 28);
    let seq11: Vec<f32> = (0..11 * steps * inputs).map(|_| rng.normal()).collect();
    c.bench_function("grunet_infer_11x30x28", |b| b.iter(|| net.forward(std::hint::black_box(&seq11), 11, steps)));

    let batch = 32;
    let seq: Vec<f32> = (0..batch * steps * inputs).map(|_| rng.normal()).collect();
    let ts: Vec<f32> = (0..batch * 20).map(|_| rng.normal()).collect();
    let mut adam = Adam::new(1e-3);
    let mut grads = Grads::zeros(&net);
    c.bench_function("grunet_train_step_b32", |b| {
        b.iter(|| {
            let (y, tape) = net.forward_train(&seq, batch, steps);
            let (_, g) = mse(&y, &ts);
            grads.zero();
            net.backward(&tape, &g, &mut grads);
            adam.step(&mut net, &grads);
        })
    });
}

criterion_group!(benches, dqn, gru);
criterion_main!(benches);

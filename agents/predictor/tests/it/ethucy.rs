//! The ETH/UCY benchmark on the shipped data: Social-GAN's windows and the constant-velocity anchor.
#![cfg(feature = "train")]

use sds_predictor::ethucy::{SPLITS, SceneData, ade_fde, cv_prediction, sgan_samples};

fn scene(file: &str) -> SceneData {
    let path = format!("{}/../../scenarios/data/ethucy/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    SceneData::load(file, &text, 25.0).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn constant_velocity_reproduces_the_published_figures() {
    let mut sum = (0.0, 0.0);
    for (split, files) in SPLITS {
        let mut samples = Vec::new();
        for f in files {
            samples.extend(sgan_samples(&scene(f), None));
        }
        let preds: Vec<_> = samples.iter().map(cv_prediction).collect();
        let (ade, fde) = ade_fde(&samples, &preds);
        eprintln!("{split}: {} samples, ADE {ade:.3} FDE {fde:.3}", samples.len());
        sum.0 += ade / 5.0;
        sum.1 += fde / 5.0;
    }
    eprintln!("average: ADE {:.3} FDE {:.3}", sum.0, sum.1);
    assert_eq!(format!("{:.2} / {:.2}", sum.0, sum.1), "0.52 / 1.14");
}

/// Rolling the fitted targets out from the recorded pose retraces the annotated future: what the
/// model is asked to predict is the annotations, not the importer's reconstruction of them.
#[test]
fn fitted_targets_retrace_the_annotations() {
    use sds_planning::State;
    use sds_planning::predict::rollout;
    use sds_predictor::ethucy::{OBS, PRED, features, fitted_targets};
    let sd = scene("biwi_hotel.txt");
    let samples: Vec<_> = sgan_samples(&sd, None).into_iter().filter(|s| s.recording.is_some()).collect();
    assert!(samples.len() > 1000, "{}", samples.len());
    let f = features(false);
    let mut preds = Vec::new();
    for s in &samples {
        let tr = &sd.tracks[s.recording.unwrap()];
        let t = sd.scene.tick_of(s.frames[OBS - 1], sd.scene.first_frame).round() as u64;
        let p = tr[tr.partition_point(|q| q.tick <= t) - 1];
        let st = State { x: p.x, y: p.y, theta: p.theta };
        let y = fitted_targets(&sd, s, st, &f);
        let per: Vec<(f64, f64)> =
            (0..PRED).flat_map(|j| std::iter::repeat_n((f64::from(y[j]), f64::from(y[PRED + j])), 24)).collect();
        let rolled = rollout(st, &per);
        let last = s.points[OBS - 1];
        preds.push(
            (1..=PRED)
                .map(|j| {
                    let q = rolled[j * 24 - 1];
                    (last.0 + (q.x - p.x) / sd.scale, last.1 + (q.y - p.y) / sd.scale)
                })
                .collect::<Vec<_>>(),
        );
    }
    let (ade, fde) = ade_fde(&samples, &preds);
    // What is left: the ±2 clamps and people standing still (under 1 px per 0.4 s).
    assert!(ade < 0.04 && fde < 0.06, "ADE {ade} FDE {fde}");
}

/// A residual model whose corrections are all zero scores as constant velocity does: the
/// baseline is constant velocity, retraced through eq. 6 from the recorded pose.
#[test]
fn a_zero_residual_is_constant_velocity() {
    use sds_predictor::ethucy::{features, model_predictions};
    use sds_predictor::{GoalScope, PredictorModel};
    let mut m = PredictorModel::new(features(false), GoalScope::Any, 1);
    m.norm.out_mean.iter_mut().for_each(|x| *x = 0.0);
    m.norm.out_std.iter_mut().for_each(|x| *x = 0.0);
    for file in ["biwi_hotel.txt", "crowds_zara01.txt"] {
        let sd = scene(file);
        let samples = sgan_samples(&sd, None);
        let cv: Vec<_> = samples.iter().map(cv_prediction).collect();
        let (cv_ade, cv_fde) = ade_fde(&samples, &cv);
        let (ade, fde) = ade_fde(&samples, &model_predictions(&m, &sd, &samples));
        assert!(
            (ade - cv_ade).abs() < 0.005 && (fde - cv_fde).abs() < 0.01,
            "{file}: {ade} {fde} vs {cv_ade} {cv_fde}"
        );
    }
}

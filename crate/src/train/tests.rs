use glam::Vec3;

use super::eval::{compare, mean_angle_error_deg, LineScores, SampleKinds, ACCEPTANCE_KINDS};
use super::*;
use crate::mesh::{shapes, Topology, TriMesh};
use crate::model::{Model, ModelConfig, ModelDevice};

/// A network small enough to train in a test.
fn tiny() -> ModelConfig {
    ModelConfig {
        heads: 2,
        fourier: 8,
        ..ModelConfig::tiny()
    }
}

/// The cube [-1, 1]^3 with its exact labels: an edge is a structure line when it lies on
/// one of the cube's 12 edges (two coordinates of its midpoint at ±1), and each face's
/// cross follows the next axis after its side's normal axis.
fn labelled_cube(n: usize) -> (TriMesh, Vec<bool>, Vec<Vec3>) {
    let mesh = shapes::cube(n);
    let topo = Topology::new(&mesh);
    let on_side = |c: f32| (c.abs() - 1.0).abs() < 1e-4;
    let lines = topo
        .edges
        .iter()
        .map(|&[a, b]| {
            let m = (mesh.positions[a as usize] + mesh.positions[b as usize]) * 0.5;
            m.to_array().iter().filter(|&&c| on_side(c)).count() >= 2
        })
        .collect();
    let dirs = (0..mesh.triangle_count())
        .map(|f| {
            let n = mesh.face_normal(f).abs();
            let axis = if n.x > 0.5 {
                0
            } else if n.y > 0.5 {
                1
            } else {
                2
            };
            let mut d = Vec3::ZERO;
            d[(axis + 1) % 3] = 1.0;
            d
        })
        .collect();
    (mesh, lines, dirs)
}

fn cube_example() -> Example {
    let (mesh, lines, dirs) = labelled_cube(4);
    Example::new("cube", &mesh, lines, &dirs, &tiny(), 30f32.to_radians(), 7).unwrap()
}

fn config(steps: usize) -> TrainConfig {
    TrainConfig {
        steps,
        warmup_steps: 2,
        learning_rate: 3e-3,
        edge_queries: 96,
        face_queries: 64,
        ..TrainConfig::default()
    }
}

#[test]
fn cube_labels_are_its_twelve_edges() {
    let (_, lines, _) = labelled_cube(4);
    assert_eq!(lines.iter().filter(|&&l| l).count(), 12 * 4);
}

#[test]
fn training_overfits_a_single_cube() {
    let example = cube_example();
    let c = TrainConfig {
        rotate: false,
        ..config(40)
    };
    let mut trainer = Trainer::new(&tiny(), &c).unwrap();
    let before = trainer.validate(std::slice::from_ref(&example)).unwrap();
    for _ in 0..40 {
        let r = trainer.step(&[&example]).unwrap();
        assert!(r.losses.total.is_finite());
    }
    let after = trainer.validate(std::slice::from_ref(&example)).unwrap();
    assert_eq!(trainer.step_index(), 40);
    assert!(
        after.total < 0.5 * before.total,
        "loss {before:?} -> {after:?}"
    );
    assert!(after.edge < before.edge && after.field < before.field);
}

/// Fine-tuning the face branch alone, under random rotations: the field loss falls (the
/// candidate crosses turn with the mesh) and the edge branch's loss stays exactly where
/// it was (nothing it uses moved).
#[test]
fn face_branch_only_training_leaves_the_edges_alone() {
    let example = cube_example();
    let c = TrainConfig {
        face_branch_only: true,
        ..config(40)
    };
    let mut trainer = Trainer::new(&tiny(), &c).unwrap();
    let before = trainer.validate(std::slice::from_ref(&example)).unwrap();
    for _ in 0..40 {
        trainer.step(&[&example]).unwrap();
    }
    let after = trainer.validate(std::slice::from_ref(&example)).unwrap();
    assert_eq!(after.edge, before.edge);
    assert!(after.field < 0.7 * before.field, "{before:?} -> {after:?}");
}

#[test]
fn resume_takes_the_same_next_step() {
    let example = cube_example();
    let c = config(10);
    let mut first = Trainer::new(&tiny(), &c).unwrap();
    first.step(&[&example]).unwrap();
    let dir = std::env::temp_dir().join(format!("topgen-train-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ckpt.topgenw");
    first.checkpoint().unwrap().save(&path).unwrap();
    let next = first.step(&[&example]).unwrap();

    let loaded = Checkpoint::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(loaded.state.step, 1);
    let mut resumed = Trainer::resume(&loaded, &c).unwrap();
    let again = resumed.step(&[&example]).unwrap();
    assert_eq!(again.step, next.step);
    assert_eq!(again.learning_rate, next.learning_rate);
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * a.abs().max(1.0);
    assert!(
        close(again.losses.total, next.losses.total),
        "{again:?} vs {next:?}"
    );
    // The weights after the step agree too (AdamW moments were restored).
    let device = ModelDevice::cpu();
    let a = Model::from_bytes(&first.weights().unwrap(), &device).unwrap();
    let b = Model::from_bytes(&resumed.weights().unwrap(), &device).unwrap();
    assert_eq!(a.num_params(), b.num_params());
    let ex = [cube_example()];
    let (la, lb) = (first.validate(&ex).unwrap(), resumed.validate(&ex).unwrap());
    assert!(close(la.total, lb.total), "{la:?} vs {lb:?}");
    // A missing optimizer file is a clear error.
    assert!(Checkpoint::load(&dir.join("missing")).is_err());
}

#[test]
fn a_fine_tuning_run_starts_from_the_given_weights_at_step_zero() {
    let example = cube_example();
    let c = config(10);
    let mut trained = Trainer::new(&tiny(), &c).unwrap();
    trained.step(&[&example]).unwrap();
    let bytes = trained.weights().unwrap();
    let tuned = Trainer::from_weights(&bytes, Some(16), &c).unwrap();
    assert_eq!(tuned.step_index(), 0);
    assert_eq!(tuned.model_config().uniform_anchors, 16);
    assert_eq!(tuned.model_config().salient_anchors, 16);
    let ex = [cube_example()];
    let (a, b) = (trained.validate(&ex).unwrap(), tuned.validate(&ex).unwrap());
    let fresh = Trainer::new(&tiny(), &c).unwrap().validate(&ex).unwrap();
    // Same weights, same validation draws: the same losses (the anchors of `ex` were
    // sampled with the example's own config), unlike the untrained network's.
    assert_eq!(a, b);
    assert_ne!(a, fresh);
    // Unit crosses weighted by D_p in [0, 1): predicting nothing scores a loss in (0, 1).
    let nothing = tuned.field_loss_of_nothing(&ex).unwrap();
    assert!(nothing > 0.0 && nothing < 1.0, "{nothing}");
    assert!(Trainer::from_weights(&bytes, Some(0), &c).is_err());
    assert!(Trainer::from_weights(b"not weights", None, &c).is_err());
}

/// The compact file that ships (`topgen pack`) can start a fine-tuning run too: its
/// loaded weights keep their gradient tracking, so a step trains them.
#[test]
fn a_compact_file_starts_a_fine_tuning_run() {
    let example = cube_example();
    let c = config(10);
    let trained = Trainer::new(&tiny(), &c).unwrap();
    let device = ModelDevice::cpu();
    let compact = Model::from_bytes(&trained.weights().unwrap(), &device)
        .unwrap()
        .to_compact_bytes()
        .unwrap();
    let mut tuned = Trainer::from_weights(&compact, None, &c).unwrap();
    let ex = [cube_example()];
    let before = tuned.validate(&ex).unwrap();
    for _ in 0..5 {
        assert!(tuned.step(&[&example]).unwrap().losses.total.is_finite());
    }
    assert_ne!(tuned.validate(&ex).unwrap(), before);
}

#[test]
fn sample_kinds_name_families_tessellations_and_noise() {
    use crate::synth::{generate_as, Family, SynthOptions, Tessellation};
    let small = SynthOptions {
        max_faces: 900,
        min_faces: 300,
    };
    let mc = generate_as(0, 5, Family::Box, Tessellation::MarchingCubes, &small).unwrap();
    let clean = generate_as(0, 5, Family::Cylinder, Tessellation::Clean, &small).unwrap();
    let owned = |k: &[&str]| k.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let acceptance = SampleKinds::parse(&owned(&ACCEPTANCE_KINDS)).unwrap();
    assert!(acceptance.admits(&mc));
    assert_eq!(acceptance.admits(&clean), clean.noise > 0.0);
    let cylinders = SampleKinds::parse(&owned(&["cylinder"])).unwrap();
    assert!(cylinders.admits(&clean) && !cylinders.admits(&mc));
    assert!(SampleKinds::default().admits(&mc));
    assert!(SampleKinds::parse(&owned(&["teapot"])).is_err());
}

#[test]
fn line_scores_of_a_known_case() {
    let predicted = [true, true, false, false, true, false];
    let truth = [true, false, true, false, true, false];
    let s = LineScores::of(&predicted, &truth).unwrap();
    assert_eq!(
        (s.true_positives, s.false_positives, s.false_negatives),
        (2, 1, 1)
    );
    assert!((s.precision() - 2.0 / 3.0).abs() < 1e-12);
    assert!((s.recall() - 2.0 / 3.0).abs() < 1e-12);
    assert!((s.f1() - 2.0 / 3.0).abs() < 1e-12);
    let perfect = LineScores::of(&truth, &truth).unwrap();
    assert_eq!(perfect.f1(), 1.0);
    let none = LineScores::of(&[false; 6], &truth).unwrap();
    assert_eq!(
        (none.precision(), none.recall(), none.f1()),
        (1.0, 0.0, 0.0)
    );
    assert_eq!((s + perfect).true_positives, 5);
    assert!(LineScores::of(&[true], &truth).is_err());
}

#[test]
fn angle_error_is_modulo_ninety_degrees() {
    let mesh = shapes::plane(2);
    let n = mesh.triangle_count();
    let frames: Vec<_> = (0..n)
        .map(|f| crate::field::Frame::of_face(&mesh, f))
        .collect();
    let truth: Vec<Vec3> = frames.iter().map(|fr| fr.direction(0.2)).collect();
    let at = |deg: f32| vec![0.2 + deg.to_radians(); n];
    for (shift, error) in [
        (0.0, 0.0),
        (90.0, 0.0),
        (30.0, 30.0),
        (60.0, 30.0),
        (-100.0, 10.0),
    ] {
        let e = mean_angle_error_deg(&mesh, &at(shift), &truth).unwrap();
        assert!((e - error).abs() < 1e-3, "shift {shift}: {e}");
    }
    assert!(mean_angle_error_deg(&mesh, &[0.0], &truth).is_err());
}

#[test]
fn compare_scores_both_paths() {
    let (mesh, lines, dirs) = labelled_cube(6);
    let model = Model::random(&tiny(), 3, &ModelDevice::cpu()).unwrap();
    let options = crate::pipeline::Options {
        target_faces: 300,
        ..Default::default()
    };
    let c = compare(&mesh, &lines, &dirs, &model, &options).unwrap();
    // Γ of a cube is exactly its edges: the classical path is perfect there.
    assert_eq!(c.classical.lines.f1(), 1.0);
    assert!(
        c.classical.field_error_deg < 1.0,
        "{}",
        c.classical.field_error_deg
    );
    assert!(!c.classical.quality.corrupted);
    assert!((0.0..=45.0).contains(&c.learned_raw_field_error_deg));
    assert!(c.learned.quality.faces > 0);
}

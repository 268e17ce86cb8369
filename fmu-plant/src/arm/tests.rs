use super::*;
use fmi_export::Values;

fn arm_at(q0: [f64; 2]) -> (TwoLinkArm, Values) {
    let mut values = Values::start(&DESCRIPTION);
    values.set_reals(vr::Q0, q0);
    (
        TwoLinkArm::new(&values, &fmi_export::Setup::at(0.0)).unwrap(),
        values,
    )
}

fn energy(arm: &TwoLinkArm) -> f64 {
    let (q, qd) = arm.state();
    arm.arm().kinetic_energy(&q, &qd) + arm.arm().potential_energy(&q)
}

#[test]
fn the_free_arm_conserves_its_energy() {
    let (mut arm, values) = arm_at([0.5, -0.3]);
    let e0 = energy(&arm);
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        arm.integrate(1e-3, &values);
        worst = worst.max(((energy(&arm) - e0) / e0).abs());
    }
    assert!(worst < 1e-9, "relative energy drift {worst:e} over 10 s");
}

#[test]
fn parameters_are_checked_by_name() {
    let mut values = Values::start(&DESCRIPTION);
    values.set_real(vr::M2, 0.0);
    let err = TwoLinkArm::new(&values, &fmi_export::Setup::at(0.0)).unwrap_err();
    assert_eq!((err.name, err.value.as_str()), ("m2", "0"));
    let mut values = Values::start(&DESCRIPTION);
    values.set_real(vr::NOISE, -1e-4);
    assert_eq!(
        TwoLinkArm::new(&values, &fmi_export::Setup::at(0.0))
            .unwrap_err()
            .name,
        "noise"
    );
}

#[test]
fn tau_ext_is_reported_at_the_start_of_the_step() {
    let (mut arm, mut values) = arm_at([0.4, 0.3]);
    values.set_reals(vr::F, [1.0, 2.0]);
    let (q_start, _) = arm.state();
    let expected = arm.arm().jacobian(&arm_dynamics::Pose::of(&q_start)).transpose() * Vector2::new(1.0, 2.0);
    arm.step(&mut values, 0.0, 0.1).unwrap();
    assert_eq!(values.reals(vr::TAU_EXT), <[f64; 2]>::from(expected));
    assert_ne!(arm.state().0, q_start);
}

#[test]
fn noise_is_bounded_seeded_and_only_on_q() {
    let run = |seed: i32| {
        let mut values = Values::start(&DESCRIPTION);
        values.set_real(vr::NOISE, 1e-4);
        values.set_real(vr::SEED, f64::from(seed));
        let mut arm = TwoLinkArm::new(&values, &fmi_export::Setup::at(0.0)).unwrap();
        let mut seen = Vec::new();
        for k in 0..200 {
            arm.step(&mut values, k as f64 * 1e-3, 1e-3).unwrap();
            let (q, _) = arm.state();
            let noise = Vector2::from(values.reals(vr::Q)) - q;
            assert!(noise.amax() <= 1e-4, "{noise:?}");
            assert_eq!(values.reals(vr::QD), <[f64; 2]>::from(arm.state().1));
            seen.push(noise);
        }
        seen
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    assert!(run(7).iter().any(|n| n.amax() > 5e-5));
}

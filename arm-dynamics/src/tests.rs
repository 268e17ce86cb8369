use super::*;

const ARM: Arm = Arm {
    m1: 1.3,
    m2: 0.7,
    l1: 1.1,
    l2: 0.8,
    g: 9.81,
};

/// A reproducible spread of configurations (a Weyl sequence: no RNG dependency needed).
fn configurations() -> impl Iterator<Item = Vector2<f64>> {
    (1..200).map(|k| {
        let k = k as f64;
        Vector2::new(
            (k * 0.754_877_666).fract() * 8.0 - 4.0,
            (k * 0.569_840_291).fract() * 8.0 - 4.0,
        )
    })
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for q in configurations() {
        let m = ARM.mass_matrix(&Pose::of(&q));
        assert_eq!(m[(0, 1)], m[(1, 0)]);
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        assert!(m[(0, 0)] > 0.0 && det > 0.0, "q = {q:?}: M = {m:?}");
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    let step = 1e-6;
    for q in configurations() {
        let g = ARM.gravity(&Pose::of(&q));
        for i in 0..2 {
            let mut e = Vector2::zeros();
            e[i] = step;
            let numeric = (ARM.potential_energy(&(q + e)) - ARM.potential_energy(&(q - e))) / (2.0 * step);
            assert!(
                (numeric - g[i]).abs() < 1e-7,
                "q = {q:?}, i = {i}: {numeric} vs {}",
                g[i]
            );
        }
    }
}

#[test]
fn jacobian_is_the_derivative_of_the_forward_kinematics() {
    let step = 1e-6;
    for q in configurations() {
        let j = ARM.jacobian(&Pose::of(&q));
        for col in 0..2 {
            let mut e = Vector2::zeros();
            e[col] = step;
            let numeric = (ARM.end_effector(&Pose::of(&(q + e))) - ARM.end_effector(&Pose::of(&(q - e))))
                / (2.0 * step);
            for row in 0..2 {
                assert!(
                    (numeric[row] - j[(row, col)]).abs() < 1e-8,
                    "q = {q:?}: J = {j:?}, numeric column {numeric:?}"
                );
            }
        }
    }
}

#[test]
fn hanging_straight_down_is_an_equilibrium_with_a_singular_jacobian() {
    let zero = Vector2::zeros();
    assert_eq!(ARM.gravity(&Pose::of(&zero)), zero);
    assert_eq!(
        ARM.jacobian(&Pose::of(&zero)).transpose() * Vector2::new(5.0, 0.0),
        zero
    );
}

#[test]
fn coriolis_matches_the_lagrangian_equations() {
    // d/dt(dT/dqd) - dT/dq with qdd = 0 is C qd; computed by finite differences of T.
    let step = 1e-5;
    for (q, qd) in configurations().zip(configurations().skip(7)) {
        let kinetic = |q: &Vector2<f64>, qd: &Vector2<f64>| ARM.kinetic_energy(q, qd);
        let mut lagrange = Vector2::zeros();
        for i in 0..2 {
            let mut e = Vector2::zeros();
            e[i] = step;
            // dT/dq_i
            let dt_dq = (kinetic(&(q + e), &qd) - kinetic(&(q - e), &qd)) / (2.0 * step);
            // d/dt (M qd)_i along qd with qdd = 0: (M(q + qd dt) - M(q - qd dt)) qd / (2 dt)
            let dm = (ARM.mass_matrix(&Pose::of(&(q + qd * step)))
                - ARM.mass_matrix(&Pose::of(&(q - qd * step))))
                / (2.0 * step);
            lagrange[i] = (dm * qd)[i] - dt_dq;
        }
        let c = ARM.coriolis(&Pose::of(&q), &qd);
        assert!(
            (lagrange - c).norm() < 1e-6 * (1.0 + c.norm()),
            "{lagrange:?} vs {c:?}"
        );
    }
}

#[test]
fn a_pose_holds_the_sines_and_cosines_of_its_angles() {
    for q in configurations() {
        let pose = Pose::of(&q);
        assert_eq!((pose.s1, pose.c1), (q[0].sin(), q[0].cos()));
        assert_eq!((pose.s2, pose.c2), (q[1].sin(), q[1].cos()));
        assert_eq!((pose.s12, pose.c12), ((q[0] + q[1]).sin(), (q[0] + q[1]).cos()));
    }
}

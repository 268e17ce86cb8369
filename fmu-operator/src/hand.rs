//! The force profiles of INTERFACE.md (the paper's Fig. 2 is `Pulses`).
#![forbid(unsafe_code)]

use std::f64::consts::PI;

use fmi_export::{Check, Description, Model, ParameterError, Setup, StepError, Values};
use serde::{Deserialize, Serialize};

use crate::variables::{DESCRIPTION, vr};

/// Which force the hand applies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Profile {
    /// No force.
    Zero,
    /// Raised-cosine pulses: `y` at 1 s and back at 11 s, `x` at 6 s and back at 16 s.
    Pulses,
    /// A rotating force of frequency `f`.
    Sine,
    /// A smooth step of `y` from 1 s to 1.2 s.
    Step,
}

/// The hand: a profile, its parameters and the current time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OperatorForce {
    profile: Profile,
    amplitude: f64,
    frequency: f64,
    time: f64,
}

/// `rc(t; t0, T) = (1 - cos(2 pi (t - t0) / T)) / 2` on `[t0, t0 + T]`, 0 elsewhere.
fn raised_cosine(t: f64, t0: f64, period: f64) -> f64 {
    if (t0..=t0 + period).contains(&t) {
        (1.0 - (2.0 * PI * (t - t0) / period).cos()) / 2.0
    } else {
        0.0
    }
}

impl OperatorForce {
    /// The force `[F1, F2]` at time `t`.
    pub fn force(&self, t: f64) -> [f64; 2] {
        let a = self.amplitude;
        match self.profile {
            Profile::Zero => [0.0, 0.0],
            Profile::Pulses => [
                a * (raised_cosine(t, 6.0, 2.0) - raised_cosine(t, 16.0, 2.0)),
                a * (raised_cosine(t, 1.0, 2.0) - raised_cosine(t, 11.0, 2.0)),
            ],
            Profile::Sine => {
                let phase = 2.0 * PI * self.frequency * t;
                [a * phase.sin(), a * phase.cos()]
            }
            Profile::Step => {
                let r = if t < 1.0 {
                    0.0
                } else if t <= 1.2 {
                    (1.0 - (PI * (t - 1.0) / 0.2).cos()) / 2.0
                } else {
                    1.0
                };
                [0.0, a * r]
            }
        }
    }
}

impl Model for OperatorForce {
    const DESCRIPTION: &'static Description = &DESCRIPTION;

    fn new(values: &Values, setup: &Setup<'_>) -> Result<Self, ParameterError> {
        let check = Check::new(values, &DESCRIPTION);
        let profile = match values.integer(vr::PROFILE) {
            0 => Profile::Zero,
            1 => Profile::Pulses,
            2 => Profile::Sine,
            3 => Profile::Step,
            _ => {
                return Err(check.refuse(vr::PROFILE, "must be 0 (zero), 1 (pulses), 2 (sine) or 3 (step)"));
            }
        };
        Ok(OperatorForce {
            profile,
            amplitude: check.finite(vr::AMPLITUDE)?,
            frequency: check.non_negative(vr::FREQUENCY)?,
            time: setup.start_time,
        })
    }

    fn validate(&self, built: &Self) -> Result<(), String> {
        let same = self.profile == built.profile
            && self.amplitude == built.amplitude
            && self.frequency == built.frequency;
        if !same {
            return Err("the force profile differs from its parameter values".into());
        }
        if !self.time.is_finite() {
            return Err("the hand's time is not finite".into());
        }
        Ok(())
    }

    fn outputs(&self, values: &mut Values) {
        values.set_reals(vr::F, self.force(self.time));
    }

    fn step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), StepError> {
        self.time = t + h;
        self.outputs(values);
        Ok(())
    }
}

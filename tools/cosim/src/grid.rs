//! The time grid of a run: `t_k = start + k h` up to and including the stop time, a last
//! shorter step when the stop time is not on the grid, and each point printed as the shortest
//! decimal of the intended grid point (`0.009`, not `0.009000000000000001`).

use crate::error::{Error, Result};
use crate::setup::OptionNames;

/// Most communication points a run may have: beyond 2^53 an f64 step counter is not exact.
pub const MAX_POINTS: f64 = 9_007_199_254_740_992.0;

/// The smallest step relative to the largest time of the run: finer steps cannot be told apart
/// on an f64 time axis with any accuracy.
pub const MIN_RELATIVE_STEP: f64 = 1e-12;

/// A number as `mantissa * 10^-scale`, from its shortest round-trip spelling.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Decimal {
    mantissa: i128,
    scale: u32,
}

impl Decimal {
    fn of(x: f64) -> Option<Decimal> {
        let text = format!("{x:?}");
        let (number, exponent) = match text.split_once('e') {
            Some((n, e)) => (n, e.parse::<i32>().ok()?),
            None => (text.as_str(), 0),
        };
        let (int, frac) = number.split_once('.').unwrap_or((number, ""));
        let mantissa: i128 = format!("{int}{frac}").parse().ok()?;
        let power = exponent - frac.len() as i32;
        if power >= 0 {
            let factor = 10i128.checked_pow(power as u32)?;
            Some(Decimal {
                mantissa: mantissa.checked_mul(factor)?,
                scale: 0,
            })
        } else {
            let scale = (-power) as u32;
            (scale <= 36).then_some(Decimal { mantissa, scale })
        }
    }

    fn rescaled(self, scale: u32) -> Option<i128> {
        self.mantissa.checked_mul(10i128.checked_pow(scale - self.scale)?)
    }

    /// Appends the decimal, without trailing fractional zeros (`0.25`, `-1`, `20`); digits are
    /// laid out on the stack, as this runs for every row.
    fn write(self, out: &mut String) {
        // u128::MAX has 39 digits; a scale of up to 36 pads to at most 37.
        let mut digits = [b'0'; 40];
        let mut start = digits.len();
        let mut rest = self.mantissa.unsigned_abs();
        // Dividing a u128 is a library call per digit; the digits of a time label fit a u64.
        while rest > u128::from(u64::MAX) {
            start -= 1;
            digits[start] = b'0' + (rest % 10) as u8;
            rest /= 10;
        }
        let mut rest = rest as u64;
        while rest > 0 {
            start -= 1;
            digits[start] = b'0' + (rest % 10) as u8;
            rest /= 10;
        }
        let scale = self.scale as usize;
        // At least one digit before the point.
        start = start.min(digits.len() - scale - 1);
        let point = digits.len() - scale;
        let mut end = digits.len();
        while end > point && digits[end - 1] == b'0' {
            end -= 1;
        }
        if self.mantissa < 0 {
            out.push('-');
        }
        out.extend(digits[start..point].iter().map(|&d| char::from(d)));
        if end > point {
            out.push('.');
            out.extend(digits[point..end].iter().map(|&d| char::from(d)));
        }
    }
}

/// How long each communication step is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepSizes {
    /// The step itself (a last shorter one onto an off-grid stop time).
    #[default]
    Constant,
    /// The difference of consecutive points `start + (k + 1) h - (start + k h)`, which varies
    /// by an ulp from step to step: what FMPy's `simulate_fmu` passes.
    GridDifferences,
}

/// The communication points of a run.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Start time, s.
    pub start: f64,
    /// Communication step, s.
    pub step: f64,
    /// Stop time, s: the last point.
    pub stop: f64,
    /// Full steps of `step`.
    full_steps: u64,
    /// Whether a shorter step from the last full one ends on `stop`.
    partial: bool,
    /// The start's and the step's digits at one scale (`start + k step` is then exact).
    decimals: Option<(i128, i128, u32)>,
    stop_decimal: Option<Decimal>,
    sizes: StepSizes,
}

fn finite(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::Invalid(format!("{name} {x}: must be finite")))
    }
}

impl Grid {
    /// The grid from `start` to `stop` by `step`; refuses what cannot be run or counted exactly.
    pub fn new(start: f64, step: f64, stop: f64) -> Result<Grid> {
        Grid::named(start, step, stop, &OptionNames::FIELDS)
    }

    /// [`Grid::new`], with the step and stop named in messages as the caller's options are.
    pub fn named(start: f64, step: f64, stop: f64, names: &OptionNames) -> Result<Grid> {
        let (start, step, stop) = (
            finite("start time", start)?,
            finite(names.step, step)?,
            finite(names.stop, stop)?,
        );
        let (step_name, stop_name) = (names.step, names.stop);
        if step <= 0.0 {
            return Err(Error::Invalid(format!(
                "{step_name} {step}: the communication step must be > 0"
            )));
        }
        if stop <= start {
            return Err(Error::Invalid(format!(
                "{stop_name} {stop}: the stop time must be after the start time {start}"
            )));
        }
        let span = stop - start;
        if step > span * (1.0 + 1e-12) {
            return Err(Error::Invalid(format!(
                "{step_name} {step}: longer than the run ({start} to {stop} s); choose a step of at most {span}"
            )));
        }
        let ratio = span / step;
        let largest = start.abs().max(stop.abs());
        if ratio + 1.0 > MAX_POINTS || step < largest * MIN_RELATIVE_STEP {
            return Err(Error::Invalid(format!(
                "{step_name} {step}: {ratio:.3e} steps from {start} to {stop} s cannot be counted exactly on an f64 time axis; use a step of at least {:.3e}",
                (span / MAX_POINTS).max(largest * MIN_RELATIVE_STEP)
            )));
        }
        let nearest = ratio.round();
        let (full_steps, partial) = if (start + nearest * step - stop).abs() <= 1e-9 * step {
            (nearest as u64, false)
        } else {
            (ratio.floor() as u64, true)
        };
        let decimals = Decimal::of(start)
            .zip(Decimal::of(step))
            .and_then(|(start, step)| {
                let scale = start.scale.max(step.scale);
                Some((start.rescaled(scale)?, step.rescaled(scale)?, scale))
            });
        Ok(Grid {
            start,
            step,
            stop,
            full_steps,
            partial,
            decimals,
            stop_decimal: Decimal::of(stop),
            sizes: StepSizes::Constant,
        })
    }

    /// The same points, stepped with `sizes`.
    pub fn with_step_sizes(mut self, sizes: StepSizes) -> Grid {
        self.sizes = sizes;
        self
    }

    /// The number of communication points, start and stop included.
    pub fn points(&self) -> u64 {
        self.full_steps + 1 + u64::from(self.partial)
    }

    /// The number of steps.
    pub fn steps(&self) -> u64 {
        self.points() - 1
    }

    /// Whether the last step is shorter than the others (the stop time is off the grid).
    pub fn has_partial_step(&self) -> bool {
        self.partial
    }

    /// The time of point `k` (the last point is the stop time itself).
    #[inline]
    pub fn time(&self, k: u64) -> f64 {
        if k + 1 >= self.points() {
            self.stop
        } else {
            self.start + k as f64 * self.step
        }
    }

    /// The length of the step from point `k`.
    #[inline]
    pub fn step_from(&self, k: u64) -> f64 {
        match self.sizes {
            StepSizes::Constant if k < self.full_steps => self.step,
            StepSizes::Constant => self.stop - self.time(k),
            // The regular point after k (FMPy's `start + (k + 1) h`, the stop time only after a
            // partial step), less point k.
            StepSizes::GridDifferences if k < self.full_steps => {
                self.start + (k + 1) as f64 * self.step - self.time(k)
            }
            StepSizes::GridDifferences => self.stop - self.time(k),
        }
    }

    /// Appends the time of point `k` as the shortest decimal of the intended grid point.
    pub fn write_label(&self, k: u64, out: &mut String) {
        let last = k + 1 >= self.points();
        let exact = if last {
            self.stop_decimal
        } else {
            self.decimals.and_then(|(start, step, scale)| {
                let mantissa = start.checked_add(step.checked_mul(i128::from(k))?)?;
                Some(Decimal { mantissa, scale })
            })
        };
        match exact {
            Some(decimal) => decimal.write(out),
            None => crate::shortest::push_f64_text(out, self.time(k)),
        }
    }

    /// The time of point `k` as text.
    pub fn label_of(&self, k: u64) -> String {
        let mut out = String::new();
        self.write_label(k, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_end_on_the_stop_time_and_print_as_intended() {
        let grid = Grid::new(0.0, 0.001, 20.0).unwrap();
        assert_eq!(grid.points(), 20_001);
        assert!(!grid.has_partial_step());
        assert_eq!(grid.label_of(9), "0.009");
        assert_eq!(grid.label_of(20_000), "20");
        assert_eq!(grid.label_of(19_999), "19.999");
        assert_eq!(grid.time(20_000), 20.0);
    }

    #[test]
    fn a_stop_off_the_grid_ends_with_one_shorter_step() {
        let grid = Grid::new(0.0, 0.0007, 1.0).unwrap();
        assert_eq!(grid.points(), 1430);
        assert!(grid.has_partial_step());
        assert_eq!(grid.label_of(1428), "0.9996");
        assert_eq!(grid.label_of(1429), "1");
        assert!((grid.step_from(1428) - 0.0004).abs() < 1e-12);
        assert_eq!(grid.time(1429), 1.0);
    }

    /// The decimal's text by string operations, as it was printed before `write` laid the
    /// digits out on the stack.
    fn by_strings(mantissa: i128, scale: usize) -> String {
        let digits = mantissa.unsigned_abs().to_string();
        let sign = if mantissa < 0 { "-" } else { "" };
        if scale == 0 {
            return format!("{sign}{digits}");
        }
        let padded = format!("{digits:0>width$}", width = scale + 1);
        let (int, frac) = padded.split_at(padded.len() - scale);
        let frac = frac.trim_end_matches('0');
        match frac {
            "" => format!("{sign}{int}"),
            _ => format!("{sign}{int}.{frac}"),
        }
    }

    #[test]
    fn decimals_print_as_their_digits_say() {
        let mantissas = [
            0,
            1,
            -1,
            7,
            10,
            -250,
            1000,
            123_456_789,
            -98_765_432_100,
            i128::MAX,
            -i128::MAX,
        ];
        for mantissa in mantissas {
            for scale in 0..=36 {
                let mut text = String::new();
                Decimal { mantissa, scale }.write(&mut text);
                assert_eq!(
                    text,
                    by_strings(mantissa, scale as usize),
                    "{mantissa} scale {scale}"
                );
            }
        }
    }

    #[test]
    fn negative_starts_and_exponents_print_exactly() {
        let grid = Grid::new(-1.0, 0.25, 1.0).unwrap();
        let labels: Vec<String> = (0..grid.points()).map(|k| grid.label_of(k)).collect();
        assert_eq!(
            labels,
            ["-1", "-0.75", "-0.5", "-0.25", "0", "0.25", "0.5", "0.75", "1"]
        );
        assert_eq!(Grid::new(0.0, 1e-5, 1e-4).unwrap().label_of(3), "0.00003");
    }

    #[test]
    fn impossible_grids_are_refused_in_words() {
        let message = |r: Result<Grid>| r.unwrap_err().to_string();
        assert!(message(Grid::new(0.0, -0.001, 1.0)).contains("must be > 0"));
        assert!(message(Grid::new(0.0, 0.001, f64::INFINITY)).contains("must be finite"));
        assert!(message(Grid::new(0.0, f64::NAN, 1.0)).contains("must be finite"));
        assert!(message(Grid::new(0.0, 30.0, 20.0)).contains("longer than the run"));
        assert!(message(Grid::new(0.0, 1e-300, 1.0)).contains("cannot be counted exactly"));
        assert!(message(Grid::new(-1e10, 1e-3, 20.0)).contains("cannot be counted exactly"));
        assert!(message(Grid::new(1.0, 0.1, 1.0)).contains("after the start time"));
    }
}

//! The master's storage: per kind of value, a bank of two halves that swap roles each step,
//! and per component the ports that read its inputs from a bank and write its outputs into one.

use crate::isolate::Link;
use crate::plan::{ComponentPlan, Input, Kind, Transform};
use crate::slave::Slave;
use crate::stepping::Stepping;

/// A type of value the FMI calls move: its getter and setter on a slave.
pub(super) trait FmiType: Clone + Default {
    /// Applies the connections' transforms `(input, transform)` to `values` (Strings have
    /// none).
    fn transform(_values: &mut [Self], _transforms: &[(usize, Transform)]) {}
    fn get(instance: &mut Slave, vrs: &[u32], out: &mut [Self]) -> fmi_import::Result<()>;
    fn set(instance: &mut Slave, vrs: &[u32], values: &[Self]) -> fmi_import::Result<()>;
}

impl FmiType for f64 {
    fn transform(values: &mut [f64], transforms: &[(usize, Transform)]) {
        for (i, t) in transforms {
            if let Some(value) = values.get_mut(*i) {
                *value = t.real(*value);
            }
        }
    }
    #[inline(always)]
    fn get(instance: &mut Slave, vrs: &[u32], out: &mut [f64]) -> fmi_import::Result<()> {
        instance.get_real(vrs, out).map(drop)
    }
    #[inline(always)]
    fn set(instance: &mut Slave, vrs: &[u32], values: &[f64]) -> fmi_import::Result<()> {
        instance.set_real(vrs, values).map(drop)
    }
}

impl FmiType for i32 {
    fn transform(values: &mut [i32], transforms: &[(usize, Transform)]) {
        for (i, t) in transforms {
            if let Some(value) = values.get_mut(*i) {
                *value = t.integer(*value);
            }
        }
    }
    fn get(instance: &mut Slave, vrs: &[u32], out: &mut [i32]) -> fmi_import::Result<()> {
        instance.get_integer(vrs, out).map(drop)
    }
    fn set(instance: &mut Slave, vrs: &[u32], values: &[i32]) -> fmi_import::Result<()> {
        instance.set_integer(vrs, values).map(drop)
    }
}

impl FmiType for bool {
    fn transform(values: &mut [bool], transforms: &[(usize, Transform)]) {
        for (i, t) in transforms {
            if let Some(value) = values.get_mut(*i) {
                *value = t.boolean(*value);
            }
        }
    }
    fn get(instance: &mut Slave, vrs: &[u32], out: &mut [bool]) -> fmi_import::Result<()> {
        instance.get_boolean(vrs, out).map(drop)
    }
    fn set(instance: &mut Slave, vrs: &[u32], values: &[bool]) -> fmi_import::Result<()> {
        instance.set_boolean(vrs, values).map(drop)
    }
}

impl FmiType for String {
    fn get(instance: &mut Slave, vrs: &[u32], out: &mut [String]) -> fmi_import::Result<()> {
        for (slot, text) in out.iter_mut().zip(instance.get_string(vrs)?) {
            *slot = text;
        }
        Ok(())
    }
    fn set(instance: &mut Slave, vrs: &[u32], values: &[String]) -> fmi_import::Result<()> {
        let texts: Vec<&str> = values.iter().map(String::as_str).collect();
        instance.set_string(vrs, &texts).map(drop)
    }
}

/// `slots`, sorted, as runs of neighbours (`[3, 4, 5, 9]` is `3..6, 9..10`).
pub(super) fn runs(slots: &[usize]) -> Vec<std::ops::Range<usize>> {
    let mut sorted = slots.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    for slot in sorted {
        match runs.last_mut() {
            Some(run) if run.end == slot => run.end += 1,
            _ => runs.push(slot..slot + 1),
        }
    }
    runs
}

/// The values of one kind: two halves of `slots` values and a default, `[A | B | default]`.
/// One half holds this step's values, the other the previous step's end; they swap roles at
/// each step instead of being copied, and a row is one of them, not a copy.
pub(super) struct Bank<T> {
    pub(super) values: Vec<T>,
    pub(super) slots: usize,
    /// The half holding this step's values (0 or 1).
    pub(super) current: usize,
    /// The slots of the outputs reported at the sample instant, as runs of neighbours.
    pub(super) sampled: Vec<std::ops::Range<usize>>,
}

impl<T: FmiType> Bank<T> {
    pub(super) fn new(slots: usize, sampled: &[usize]) -> Bank<T> {
        Bank {
            values: vec![T::default(); 2 * slots + 1],
            slots,
            current: 0,
            sampled: runs(sampled),
        }
    }

    pub(super) fn half(&self, which: usize) -> std::ops::Range<usize> {
        which * self.slots..(which + 1) * self.slots
    }

    pub(super) fn previous(&self) -> usize {
        1 - self.current
    }

    /// The row at the step's start: the previous step's end, but the sample-instant outputs
    /// from this step. It is laid out in the previous half, which nothing reads any more: the
    /// next step overwrites it before reading it.
    #[inline(always)]
    pub(super) fn row_at_start(&mut self) -> &[T] {
        let (low, high) = self.values.split_at_mut(self.slots);
        let (previous, current) = match self.current {
            0 => (&mut high[..self.slots], &*low),
            _ => (low, &high[..self.slots]),
        };
        for run in &self.sampled {
            previous[run.clone()].clone_from_slice(&current[run.clone()]);
        }
        previous
    }

    /// The row of this step's values.
    pub(super) fn row_current(&self) -> &[T] {
        &self.values[self.half(self.current)]
    }

    /// Where this step's values (or the previous step's) start.
    pub(super) fn start_of(&self, current: bool) -> usize {
        if current == (self.current == 0) {
            0
        } else {
            self.slots
        }
    }

    /// The previous step's values become this step's too (before the first step).
    pub(super) fn seed(&mut self) {
        let (previous, current) = (self.half(self.previous()), self.half(self.current));
        for (to, from) in current.zip(previous) {
            self.values[to] = self.values[from].clone();
        }
    }

    /// This step's values become the previous step's.
    pub(super) fn advance(&mut self) {
        self.current = self.previous();
    }
}

/// One component's values of one kind: which outputs it reports, where its inputs come from.
pub(super) struct Port<T> {
    pub(super) output_vrs: Vec<u32>,
    pub(super) first_slot: usize,
    pub(super) input_vrs: Vec<u32>,
    /// Where each input reads its value in the bank, for either half being the current one.
    pub(super) input_index: [Vec<usize>; 2],
    /// Where each input reads its value in the first step, when that is not from the initial
    /// outputs (the default slot: FMPy's connectors start at 0).
    pub(super) first_index: Option<Vec<usize>>,
    /// The inputs whose connection transforms the value: (input, transform).
    pub(super) transforms: Vec<(usize, Transform)>,
    pub(super) inputs: Vec<T>,
    /// The outputs read by a step whose outputs are written later (one on another thread, or
    /// one of a group's batch), until they are written into the bank.
    pub(super) staged: Vec<T>,
}

impl<T: FmiType> Port<T> {
    pub(super) fn new(plan: &ComponentPlan, kind: Kind, stepping: Stepping, slots: usize) -> Port<T> {
        let mut input_vrs = Vec::new();
        let mut input_index = [Vec::new(), Vec::new()];
        for input in plan.inputs.get(kind) {
            input_vrs.push(input.vr);
            for (current, index) in input_index.iter_mut().enumerate() {
                let half = if stepping.reads_current(input) {
                    current
                } else {
                    1 - current
                };
                index.push(half * slots + input.slot);
            }
        }
        if stepping.zeroes_open_inputs() {
            for &vr in plan.open_inputs.get(kind) {
                input_vrs.push(vr);
                input_index.iter_mut().for_each(|index| index.push(2 * slots));
            }
        }
        let transforms = plan
            .inputs
            .get(kind)
            .iter()
            .enumerate()
            .filter_map(|(i, input)| Some((i, input.transform.clone()?)))
            .collect();
        Port {
            output_vrs: plan.outputs.get(kind).clone(),
            first_slot: *plan.first_slot.get(kind),
            transforms,
            first_index: (!stepping.passes_initial_values()).then(|| vec![2 * slots; input_vrs.len()]),
            inputs: vec![T::default(); input_vrs.len()],
            staged: vec![T::default(); plan.outputs.get(kind).len()],
            input_vrs,
            input_index,
        }
    }

    /// Sets the inputs from `bank` read at their resolved sources (in the `first` step, from
    /// the defaults if the stepping says so).
    #[inline(always)]
    pub(super) fn set_inputs(
        &mut self,
        instance: &mut Slave,
        bank: &Bank<T>,
        first: bool,
    ) -> fmi_import::Result<()> {
        if self.input_vrs.is_empty() {
            return Ok(());
        }
        self.gather(bank, first);
        T::set(instance, &self.input_vrs, &self.inputs)
    }

    /// The inputs' values from `bank` at their resolved sources, through their transforms.
    #[inline(always)]
    fn gather(&mut self, bank: &Bank<T>, first: bool) {
        let values = &bank.values;
        let indices = match &self.first_index {
            Some(defaults) if first => defaults,
            _ => &self.input_index[bank.current],
        };
        for (value, &index) in self.inputs.iter_mut().zip(indices) {
            *value = values[index].clone();
        }
        if !self.transforms.is_empty() {
            T::transform(&mut self.inputs, &self.transforms);
        }
    }

    /// Sets the inputs from the current values (Initialization Mode passes values this way).
    pub(super) fn set_initial_inputs(
        &mut self,
        instance: &mut Slave,
        inputs: &[Input],
        bank: &Bank<T>,
    ) -> fmi_import::Result<()> {
        if inputs.is_empty() {
            return Ok(());
        }
        let current = bank.current * bank.slots;
        let mut values: Vec<T> = inputs
            .iter()
            .map(|i| bank.values[current + i.slot].clone())
            .collect();
        T::transform(&mut values, &self.transforms);
        let vrs: Vec<u32> = inputs.iter().map(|i| i.vr).collect();
        T::set(instance, &vrs, &values)
    }

    /// Reads the outputs into the bank's current (or previous) slots.
    #[inline(always)]
    pub(super) fn get_outputs(
        &self,
        instance: &mut Slave,
        bank: &mut Bank<T>,
        current: bool,
    ) -> fmi_import::Result<()> {
        if self.output_vrs.is_empty() {
            return Ok(());
        }
        let first = bank.start_of(current) + self.first_slot;
        T::get(
            instance,
            &self.output_vrs,
            &mut bank.values[first..first + self.output_vrs.len()],
        )
    }

    /// Reads the outputs into `staged`.
    pub(super) fn stage_outputs(&mut self, instance: &mut Slave) -> fmi_import::Result<()> {
        if self.output_vrs.is_empty() {
            return Ok(());
        }
        T::get(instance, &self.output_vrs, &mut self.staged)
    }

    /// Writes the staged outputs into the bank's current slots.
    pub(super) fn commit(&self, bank: &mut Bank<T>) {
        let first = bank.start_of(true) + self.first_slot;
        bank.values[first..first + self.staged.len()].clone_from_slice(&self.staged);
    }
}

impl Port<f64> {
    /// [`Port::set_inputs`] of an isolated member whose inputs `links` names are outputs of
    /// this step of members in its worker, posted before those are known: the worker reads
    /// them when the setter comes (the bank's value there is a stale placeholder). In a first
    /// step that reads the defaults, nothing is linked.
    pub(super) fn set_inputs_linked(
        &mut self,
        instance: &mut Slave,
        bank: &Bank<f64>,
        first: bool,
        links: &[Link],
    ) -> fmi_import::Result<()> {
        if links.is_empty() || (first && self.first_index.is_some()) {
            return self.set_inputs(instance, bank, first);
        }
        self.gather(bank, first);
        instance.set_real_linked(&self.input_vrs, &self.inputs, links)
    }
}

/// Whether every value is finite: summed four at a time rather than tested one by one (a
/// non-finite value makes the sum NaN, finite ones add zeros).
pub(super) fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0; 4];
    let chunks = values.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, x) in lanes.iter_mut().zip(chunk) {
            *lane += x * 0.0;
        }
    }
    for (lane, x) in lanes.iter_mut().zip(rest) {
        *lane += x * 0.0;
    }
    lanes.iter().sum::<f64>() == 0.0
}

/// All values of a run, by kind.
pub(super) struct Banks {
    pub(super) real: Bank<f64>,
    pub(super) integer: Bank<i32>,
    pub(super) boolean: Bank<bool>,
    pub(super) string: Bank<String>,
}

impl Banks {
    /// The values at the start are both "previous" and "current" before the first step.
    pub(super) fn seed(&mut self) {
        self.real.seed();
        self.integer.seed();
        self.boolean.seed();
        self.string.seed();
    }

    /// This step's values, compared bit for bit (a NaN equals itself).
    pub(super) fn snapshot(&self) -> (Vec<u64>, Vec<i32>, Vec<bool>, Vec<String>) {
        (
            self.real.row_current().iter().map(|x| x.to_bits()).collect(),
            self.integer.row_current().to_vec(),
            self.boolean.row_current().to_vec(),
            self.string.row_current().to_vec(),
        )
    }

    pub(super) fn advance(&mut self) {
        self.real.advance();
        self.integer.advance();
        self.boolean.advance();
        self.string.advance();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn slots_become_runs_of_neighbours_whatever_their_order() {
        assert_eq!(super::runs(&[9, 3, 5, 4, 4]), [3..6, 9..10]);
        assert!(super::runs(&[]).is_empty());
    }
}

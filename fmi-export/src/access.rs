//! What each variable allows, one byte per value reference, worked out once from the
//! description: `fmi2Get*` and `fmi2Set*` then check a value with one load instead of reading
//! the variable's table entry (its type, causality and variability) for every value.
#![forbid(unsafe_code)]

use crate::model::{Description, Type, ValueReference};

/// May be set before initialization ends.
const SET_BEFORE_START: u8 = 1 << 6;
/// May be set while stepping.
const SET_WHILE_STEPPING: u8 = 1 << 7;

/// The type's bit (five types fit below the two setting bits).
fn type_bit(kind: Type) -> u8 {
    1 << (kind as u8)
}

/// The access bits of every variable, indexed by value reference.
#[derive(Debug)]
pub(crate) struct Access(Vec<u8>);

impl Access {
    /// The table of `description`.
    pub(crate) fn of(description: &Description) -> Access {
        Access(
            description
                .variables
                .iter()
                .map(|v| {
                    let mut bits = type_bit(v.kind);
                    if v.settable_before_start() {
                        bits |= SET_BEFORE_START;
                    }
                    if v.settable_while_stepping() {
                        bits |= SET_WHILE_STEPPING;
                    }
                    bits
                })
                .collect(),
        )
    }

    /// Whether `vr` exists and is of `kind`.
    #[inline]
    pub(crate) fn is(&self, vr: ValueReference, kind: Type) -> bool {
        self.0
            .get(vr as usize)
            .is_some_and(|bits| bits & type_bit(kind) != 0)
    }

    /// Whether `vr` exists, is of `kind` and may be set now (`stepping`: in Step Mode).
    #[inline]
    pub(crate) fn settable(&self, vr: ValueReference, kind: Type, stepping: bool) -> bool {
        let when = if stepping {
            SET_WHILE_STEPPING
        } else {
            SET_BEFORE_START
        };
        let needed = type_bit(kind) | when;
        self.0
            .get(vr as usize)
            .is_some_and(|bits| bits & needed == needed)
    }
}

//! What the master and an isolated FMU's worker say to each other: batches of length-prefixed
//! postcard frames, each request tagged with the index of the instance it is for (a worker may
//! hold a group's), one reply per request, in order (a step's followed by one per read it
//! carries). Values keep their bits (arrays cross as their bytes), so an isolated run equals
//! the in-process one exactly.

use std::borrow::Cow;
use std::io;
use std::marker::PhantomData;

use fmi_import::{ErrorKind, Status};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The largest message either side accepts (a garbled length prefix allocates nothing huge).
const MAX_MESSAGE: u32 = 256 << 20;

/// A call for the worker to make; borrowed when sent, owned when received.
#[derive(Debug, Serialize, Deserialize)]
pub enum Request<'a> {
    /// Opens the FMU unpacked at `root` (named `shown` in messages) through Model Exchange
    /// or Co-Simulation, and instantiates it as `name` at the next index.
    Instantiate {
        name: Cow<'a, str>,
        root: Cow<'a, [u8]>,
        shown: Cow<'a, str>,
        model_exchange: bool,
    },
    SetupExperiment {
        start: f64,
        stop: Option<f64>,
    },
    EnterInitializationMode,
    ExitInitializationMode,
    GetReal(#[serde(borrow)] Array<'a, u32>),
    GetInteger(#[serde(borrow)] Array<'a, u32>),
    GetBoolean(#[serde(borrow)] Array<'a, u32>),
    GetString(#[serde(borrow)] Array<'a, u32>),
    SetReal(#[serde(borrow)] Array<'a, u32>, #[serde(borrow)] Array<'a, f64>),
    SetInteger(#[serde(borrow)] Array<'a, u32>, #[serde(borrow)] Array<'a, i32>),
    SetBoolean(#[serde(borrow)] Array<'a, u32>, Cow<'a, [bool]>),
    SetString(#[serde(borrow)] Array<'a, u32>, Vec<Cow<'a, str>>),
    /// `fmi2SetReal` of values some of which the worker reads first from its other instances'
    /// outputs ([`Link`]): a group's members whose inputs are fed by each other within a step
    /// then step in one round trip.
    SetRealLinked(
        #[serde(borrow)] Array<'a, u32>,
        #[serde(borrow)] Array<'a, f64>,
        Cow<'a, [Link]>,
    ),
    /// `fmi2DoStep`, then, if it succeeds, the reads the master made after the previous step,
    /// answered after its [`Reply::Stepped`]: `then` when they changed, else those of the last
    /// step (the worker keeps them).
    DoStep {
        t: f64,
        h: f64,
        then: Option<Cow<'a, [Read]>>,
    },
    GetRealStatus(i32),
    GetBooleanStatus(i32),
    /// fmi2FreeInstance (unless the FMU returned Fatal).
    Free,
    /// The worker exits (after freeing what is left).
    Exit,
}

impl Request<'_> {
    /// The [`Request::code`] of `fmi2GetReal`, which a worker also notes for the reads a
    /// linked setter makes.
    pub const GET_REAL: u8 = 4;
    /// The [`Request::code`] of `fmi2DoStep`.
    const DO_STEP_CODE: u8 = 12;
    /// The name of `fmi2DoStep`, the one request whose reply brings frames after it.
    pub const DO_STEP: &'static str = FUNCTIONS[Request::DO_STEP_CODE as usize];

    /// Whether it sets, steps or reads values (not an instance's making, setting up, mode
    /// changes, status or freeing).
    pub fn moves_values(&self) -> bool {
        matches!(
            self,
            Request::GetReal(_)
                | Request::GetInteger(_)
                | Request::GetBoolean(_)
                | Request::GetString(_)
                | Request::SetReal(..)
                | Request::SetInteger(..)
                | Request::SetBoolean(..)
                | Request::SetString(..)
                | Request::SetRealLinked(..)
                | Request::DoStep { .. }
        )
    }

    /// What it reads, if it is a getter: the type and the value references.
    pub fn read(&self) -> Option<(ReadKind, &Array<'_, u32>)> {
        match self {
            Request::GetReal(vrs) => Some((ReadKind::Real, vrs)),
            Request::GetInteger(vrs) => Some((ReadKind::Integer, vrs)),
            Request::GetBoolean(vrs) => Some((ReadKind::Boolean, vrs)),
            Request::GetString(vrs) => Some((ReadKind::String, vrs)),
            _ => None,
        }
    }

    /// The FMI function it stands for, to name in messages.
    pub fn function(&self) -> &'static str {
        FUNCTIONS[self.code() as usize]
    }

    /// Its number in [`FUNCTIONS`].
    pub fn code(&self) -> u8 {
        match self {
            Request::Instantiate { .. } => 0,
            Request::SetupExperiment { .. } => 1,
            Request::EnterInitializationMode => 2,
            Request::ExitInitializationMode => 3,
            Request::GetReal(_) => Request::GET_REAL,
            Request::GetInteger(_) => 5,
            Request::GetBoolean(_) => 6,
            Request::GetString(_) => 7,
            Request::SetReal(..) => 8,
            Request::SetInteger(..) => 9,
            Request::SetBoolean(..) => 10,
            Request::SetString(..) => 11,
            Request::DoStep { .. } => Request::DO_STEP_CODE,
            Request::GetRealStatus(_) => 13,
            Request::GetBooleanStatus(_) => 14,
            Request::Free => 15,
            Request::Exit => 16,
            Request::SetRealLinked(..) => 17,
        }
    }
}

/// The FMI functions requests stand for, by [`Request::code`].
pub const FUNCTIONS: [&str; 18] = [
    "fmi2Instantiate",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2DoStep",
    "fmi2GetRealStatus",
    "fmi2GetBooleanStatus",
    "fmi2FreeInstance",
    "exit",
    "fmi2SetReal",
];

/// One value of a [`Request::SetRealLinked`]: at position `at`, the Real output `vr` of the
/// worker's instance `from`, read when the request is answered (after that instance's step of
/// the same batch), through `factor * x + offset` if the connection has a transformation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    pub at: u32,
    pub from: u32,
    pub vr: u32,
    pub linear: Option<(f64, f64)>,
}

/// What a worker notes before it calls an instance's function: the instance and the
/// function's [`Request::code`].
pub fn note(index: u32, code: u8) -> u32 {
    (index << 8) | u32::from(code)
}

/// The instance and the function a [`note`] names, if it is one.
pub fn noted(note: u32) -> (usize, Option<&'static str>) {
    (
        (note >> 8) as usize,
        FUNCTIONS.get((note & 0xff) as usize).copied(),
    )
}

/// An array of values on the wire as their bytes in this machine's order (master and worker
/// are one program on one machine): written straight from the caller's slice, and read back
/// into a buffer the reader keeps, not value by value into a new one.
#[derive(Debug, Clone)]
pub struct Array<'a, T> {
    bytes: Cow<'a, [u8]>,
    kind: PhantomData<T>,
}

impl<'a, T: bytemuck::Pod> Array<'a, T> {
    /// The array of `values`, borrowed.
    pub fn of(values: &'a [T]) -> Array<'a, T> {
        Array {
            bytes: Cow::Borrowed(bytemuck::cast_slice(values)),
            kind: PhantomData,
        }
    }

    /// How many values it holds; `None` if its bytes are not a whole number of them (it came
    /// from the other side, which may be anything).
    pub fn len(&self) -> Option<usize> {
        let size = std::mem::size_of::<T>();
        self.bytes
            .len()
            .is_multiple_of(size)
            .then(|| self.bytes.len() / size)
    }

    /// Its values in `out` (all `out` holds); `false` if its bytes are no whole number of them.
    #[must_use]
    pub fn read_into(&self, out: &mut Vec<T>) -> bool {
        let Some(n) = self.len() else {
            return false;
        };
        out.clear();
        out.resize(n, T::zeroed());
        bytemuck::cast_slice_mut::<T, u8>(out).copy_from_slice(&self.bytes);
        true
    }

    /// Its values copied into `out`; `false` if they are not exactly as many.
    #[must_use]
    pub fn copy_to(&self, out: &mut [T]) -> bool {
        let out: &mut [u8] = bytemuck::cast_slice_mut(out);
        if out.len() != self.bytes.len() {
            return false;
        }
        out.copy_from_slice(&self.bytes);
        true
    }

    /// The same array, owning its bytes.
    pub fn into_owned(self) -> Array<'static, T> {
        Array {
            bytes: Cow::Owned(self.bytes.into_owned()),
            kind: PhantomData,
        }
    }
}

impl<T> Serialize for Array<'_, T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_bytes(&self.bytes)
    }
}

impl<'de: 'a, 'a, T> Deserialize<'de> for Array<'a, T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Bytes<'a>(PhantomData<&'a ()>);
        impl<'de: 'a, 'a> serde::de::Visitor<'de> for Bytes<'a> {
            type Value = Cow<'a, [u8]>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("the bytes of an array")
            }
            fn visit_borrowed_bytes<E>(self, bytes: &'de [u8]) -> std::result::Result<Self::Value, E> {
                Ok(Cow::Borrowed(bytes))
            }
            fn visit_bytes<E>(self, bytes: &[u8]) -> std::result::Result<Self::Value, E> {
                Ok(Cow::Owned(bytes.to_vec()))
            }
        }
        let bytes = deserializer.deserialize_bytes(Bytes(PhantomData))?;
        Ok(Array {
            bytes,
            kind: PhantomData,
        })
    }
}

/// A read of outputs, as the master asks it after a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Read {
    Real(Vec<u32>),
    Integer(Vec<u32>),
    Boolean(Vec<u32>),
    String(Vec<u32>),
}

/// The type a [`Read`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadKind {
    Real,
    Integer,
    Boolean,
    String,
}

impl ReadKind {
    /// The request that reads `vrs` of this type.
    pub fn request(self, vrs: Array<'_, u32>) -> Request<'_> {
        match self {
            ReadKind::Real => Request::GetReal(vrs),
            ReadKind::Integer => Request::GetInteger(vrs),
            ReadKind::Boolean => Request::GetBoolean(vrs),
            ReadKind::String => Request::GetString(vrs),
        }
    }

    /// The FMI function that reads it.
    pub fn function(self) -> &'static str {
        self.request(Array::of(&[])).function()
    }
}

impl Read {
    /// The read of `vrs` of type `kind`.
    pub fn new(kind: ReadKind, vrs: &[u32]) -> Read {
        let vrs = vrs.to_vec();
        match kind {
            ReadKind::Real => Read::Real(vrs),
            ReadKind::Integer => Read::Integer(vrs),
            ReadKind::Boolean => Read::Boolean(vrs),
            ReadKind::String => Read::String(vrs),
        }
    }

    /// What it reads: the type and the value references.
    pub fn parts(&self) -> (ReadKind, &[u32]) {
        match self {
            Read::Real(v) => (ReadKind::Real, v),
            Read::Integer(v) => (ReadKind::Integer, v),
            Read::Boolean(v) => (ReadKind::Boolean, v),
            Read::String(v) => (ReadKind::String, v),
        }
    }

    /// Whether it reads `vrs` of type `kind`.
    pub fn is(&self, kind: ReadKind, vrs: &[u32]) -> bool {
        self.parts() == (kind, vrs)
    }

    /// The request that makes it alone.
    pub fn request(&self) -> Request<'_> {
        let (kind, vrs) = self.parts();
        kind.request(Array::of(vrs))
    }
}

/// What the call gave back; borrowed when received.
#[derive(Debug, Serialize, Deserialize)]
pub enum Reply<'a> {
    Done,
    Reals(#[serde(borrow)] Array<'a, f64>),
    Integers(#[serde(borrow)] Array<'a, i32>),
    Booleans(Vec<bool>),
    Strings(Vec<String>),
    Real(f64),
    Boolean(bool),
    /// A step done; the replies to its reads follow, as many frames as it says, in order.
    Stepped(u32),
    Failed(WireError),
}

impl Reply<'_> {
    /// The same reply, owning its values.
    pub fn into_owned(self) -> Reply<'static> {
        match self {
            Reply::Done => Reply::Done,
            Reply::Reals(values) => Reply::Reals(values.into_owned()),
            Reply::Integers(values) => Reply::Integers(values.into_owned()),
            Reply::Booleans(values) => Reply::Booleans(values),
            Reply::Strings(values) => Reply::Strings(values),
            Reply::Real(value) => Reply::Real(value),
            Reply::Boolean(value) => Reply::Boolean(value),
            Reply::Stepped(reads) => Reply::Stepped(reads),
            Reply::Failed(e) => Reply::Failed(e),
        }
    }
}

/// An `fmi_import::Error` on the wire.
#[derive(Debug, Serialize, Deserialize)]
pub struct WireError {
    kind: u8,
    status: u8,
    message: String,
}

const STATUSES: [Status; 6] = [
    Status::Ok,
    Status::Warning,
    Status::Discard,
    Status::Error,
    Status::Fatal,
    Status::Pending,
];

impl From<&fmi_import::Error> for WireError {
    fn from(e: &fmi_import::Error) -> Self {
        let (kind, status) = match e.kind() {
            ErrorKind::Archive => (0, 0),
            ErrorKind::Description => (1, 0),
            ErrorKind::Library => (2, 0),
            ErrorKind::Call(status) => (3, STATUSES.iter().position(|&s| s == status).unwrap_or(3) as u8),
            ErrorKind::Usage => (4, 0),
        };
        WireError {
            kind,
            status,
            message: e.message().to_string(),
        }
    }
}

impl From<WireError> for fmi_import::Error {
    fn from(w: WireError) -> Self {
        let kind = match w.kind {
            0 => ErrorKind::Archive,
            1 => ErrorKind::Description,
            2 => ErrorKind::Library,
            3 => ErrorKind::Call(*STATUSES.get(w.status as usize).unwrap_or(&Status::Error)),
            _ => ErrorKind::Usage,
        };
        fmi_import::Error::new(kind, w.message)
    }
}

/// Appends `message` to `batch` as one frame (its length, then its postcard bytes).
pub fn send<T: Serialize>(batch: &mut Vec<u8>, message: &T) -> io::Result<()> {
    let start = batch.len();
    batch.extend_from_slice(&[0; 4]);
    let bytes = postcard::to_extend(message, std::mem::take(batch));
    let bytes = match bytes {
        Ok(bytes) => bytes,
        Err(e) => return Err(io::Error::new(io::ErrorKind::InvalidData, e)),
    };
    *batch = bytes;
    let length = (batch.len() - start - 4) as u32;
    batch[start..start + 4].copy_from_slice(&length.to_le_bytes());
    Ok(())
}

/// The length of the frame at the start of `rest`, its length prefix included (refused if
/// cut or over the limit).
pub fn frame_length(rest: &[u8]) -> io::Result<usize> {
    let garbled = |why: String| io::Error::new(io::ErrorKind::InvalidData, why);
    let (length, after) = rest
        .split_first_chunk::<4>()
        .ok_or_else(|| garbled("a cut frame".into()))?;
    let length = u32::from_le_bytes(*length);
    if length > MAX_MESSAGE || length as usize > after.len() {
        return Err(garbled(format!(
            "a message of {length} bytes is over the limit or cut"
        )));
    }
    Ok(4 + length as usize)
}

/// Decodes the frame at the start of `rest` and moves past it; `Ok(None)` at its end.
pub fn receive<'b, T: Deserialize<'b>>(rest: &mut &'b [u8]) -> io::Result<Option<T>> {
    if rest.is_empty() {
        return Ok(None);
    }
    let (frame, after) = rest.split_at(frame_length(rest)?);
    *rest = after;
    postcard::from_bytes(&frame[4..])
        .map(Some)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_cross_with_their_bits() {
        let reals = [f64::MIN_POSITIVE, -0.0, 1.0 / 3.0, f64::NAN];
        let mut wire = Vec::new();
        send(&mut wire, &Request::Free).unwrap();
        send(
            &mut wire,
            &Request::SetReal(Array::of(&[1, 2, 3, 4]), Array::of(&reals)),
        )
        .unwrap();
        let mut rest = wire.as_slice();
        assert!(matches!(receive(&mut rest).unwrap(), Some(Request::Free)));
        let back: Request = receive(&mut rest).unwrap().unwrap();
        assert!(receive::<Request>(&mut rest).unwrap().is_none());
        let Request::SetReal(vrs, values) = back else {
            panic!("{back:?}")
        };
        let (mut vrs_back, mut values_back) = (vec![9], Vec::new());
        assert!(vrs.read_into(&mut vrs_back) && values.read_into(&mut values_back));
        assert_eq!(vrs_back, [1, 2, 3, 4]);
        assert!(
            values_back
                .iter()
                .zip(&reals)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let mut four = [0.0; 4];
        assert!(values.copy_to(&mut four) && !values.copy_to(&mut [0.0; 3]));
    }

    #[test]
    fn an_array_of_a_broken_number_of_bytes_is_refused() {
        let mut wire = Vec::new();
        send(&mut wire, &Reply::Integers(Array::of(&[1, 2]))).unwrap();
        // The bytes' length (8) is the first byte after the frame's prefix and the variant.
        wire[5] = 7;
        wire.truncate(wire.len() - 1);
        let length = (wire.len() - 4) as u32;
        wire[..4].copy_from_slice(&length.to_le_bytes());
        let Some(Reply::Integers(cut)) = receive(&mut wire.as_slice()).unwrap() else {
            panic!("not an array")
        };
        assert_eq!(cut.len(), None);
        assert!(!cut.read_into(&mut Vec::new()) && !cut.copy_to(&mut [0; 2]));
    }

    #[test]
    fn errors_keep_their_kind() {
        let e = fmi_import::Error::new(ErrorKind::Call(Status::Discard), "asked to stop");
        let back = fmi_import::Error::from(WireError::from(&e));
        assert_eq!(back, e);
    }

    #[test]
    fn a_garbled_length_is_refused() {
        let wire = [0xff, 0xff, 0xff, 0x7f, 1, 2];
        assert!(receive::<Reply>(&mut wire.as_slice()).is_err());
        assert!(receive::<Reply>(&mut [5, 0, 0, 0, 1].as_slice()).is_err());
        assert!(receive::<Reply>(&mut [5, 0].as_slice()).is_err());
        assert!(receive::<Reply>(&mut [].as_slice()).unwrap().is_none());
    }
}

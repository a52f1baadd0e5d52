//! Field tables: every field of [`Inputs`](crate::signals::Inputs),
//! [`Outputs`] and [`Params`](crate::params::Params) with
//! its name, unit, description and type, read and written by index as `f64`.
//!
//! One source for the names of the controller's signals and parameters
//! outside Rust: the FMI model descriptions (`pma-fmu`), the FMU value
//! accessors and the host's output comparisons all walk these tables, so a
//! field is named once. A test in `tests/fields.rs` compares the tables with
//! the serde field sets of the structs, so a field added to a struct without
//! a table entry fails it.
//!
//! * **Names** are the struct's field names. Per-unit and per-battery array
//!   fields become one variable per element with the element index appended
//!   (`engine_power_w_0`, `engine_power_w_1`, …); battery fields carry the
//!   prefix `battery_` (`battery_soc_0`), and the commanded clutch state is
//!   `clutch_closed_request` (the measured one is `clutch_closed`), so that
//!   every name is unique over inputs, outputs and parameters together.
//! * **Values** travel as `f64`: an `f32` field converts exactly; booleans
//!   are 0/1; integers and enums are their numbers (enums by declaration
//!   order, listed in the description). Writing a value that the field cannot
//!   hold (a fraction into an integer, an unknown enum number) is a
//!   [`SetError`]; nothing is rounded or clamped.

use core::fmt;

use crate::params::{StartStop, Topology};
use crate::signals::Outputs;

/// The type a field has outside Rust (the FMI base types).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A floating-point value (`f32` in the core).
    Real,
    /// An integer or an enum's number.
    Integer,
    /// A flag, 0 or 1.
    Boolean,
}

/// Why a value could not be written into a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SetError {
    /// An integer field was given a value with a fractional part (or a
    /// non-finite one).
    NotInteger,
    /// The value is outside the range of the field's type, or not the
    /// number of one of the enum's variants.
    OutOfRange,
}

impl fmt::Display for SetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SetError::NotInteger => "must be an integer",
            SetError::OutOfRange => "is outside the values the field can hold",
        })
    }
}

impl core::error::Error for SetError {}

/// One field of the struct `S` (an array field stands for `count` elements).
pub struct Field<S: 'static> {
    /// Variable name (array elements get `_{index}` appended).
    pub name: &'static str,
    /// The field's path in the Rust struct (`units.engine_power_w`).
    pub path: &'static str,
    /// SI unit (`W`, `rad/s`, …); empty for dimensionless values, flags,
    /// integers and fractions.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Type outside Rust.
    pub kind: Kind,
    /// Number of elements: 1 for a scalar, the array length otherwise.
    pub count: usize,
    /// Reads element `i` (`i < count`).
    pub get: fn(&S, usize) -> f64,
    /// Writes element `i` (`i < count`).
    pub set: fn(&mut S, usize, f64) -> Result<(), SetError>,
}

impl<S> fmt::Debug for Field<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Field")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .field("kind", &self.kind)
            .field("count", &self.count)
            .finish()
    }
}

/// One variable: a scalar field, or one element of an array field.
pub struct Var<S: 'static> {
    /// The field.
    pub field: &'static Field<S>,
    /// The element of an array field (`None` for a scalar).
    pub element: Option<usize>,
}

impl<S> Clone for Var<S> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<S> Copy for Var<S> {}

impl<S> fmt::Debug for Var<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Var({self})")
    }
}

impl<S> fmt::Display for Var<S> {
    /// The variable's name: the field's name, `_{index}` appended for an element.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.element {
            None => f.write_str(self.field.name),
            Some(i) => write!(f, "{}_{i}", self.field.name),
        }
    }
}

impl<S> Var<S> {
    /// The variable's value in `s`.
    pub fn get(&self, s: &S) -> f64 {
        (self.field.get)(s, self.element.unwrap_or(0))
    }
    /// Writes `v` into `s`.
    ///
    /// # Errors
    /// `v` cannot be held by the field ([`SetError`]).
    pub fn set(&self, s: &mut S, v: f64) -> Result<(), SetError> {
        (self.field.set)(s, self.element.unwrap_or(0), v)
    }
}

/// Number of variables of `table` (array fields counted per element).
pub const fn var_count<S>(table: &[Field<S>]) -> usize {
    let mut n = 0;
    let mut k = 0;
    while k < table.len() {
        n += table[k].count;
        k += 1;
    }
    n
}

/// Variable `index` of `table`, in table order (an array field's elements
/// in index order); `None` past the end.
pub fn var<S>(table: &'static [Field<S>], index: usize) -> Option<Var<S>> {
    let mut rest = index;
    for field in table {
        if rest < field.count {
            let element = if field.count == 1 && !is_array(field) {
                None
            } else {
                Some(rest)
            };
            return Some(Var { field, element });
        }
        rest -= field.count;
    }
    None
}

/// Every variable of `table`, in order.
pub fn vars<S>(table: &'static [Field<S>]) -> impl Iterator<Item = Var<S>> {
    (0..var_count(table)).filter_map(move |i| var(table, i))
}

/// Position of the variable called `name` in `table`.
pub fn find<S>(table: &'static [Field<S>], name: &str) -> Option<usize> {
    let mut base = 0;
    for field in table {
        if field.count == 1 && !is_array(field) {
            if field.name == name {
                return Some(base);
            }
        } else if let Some(i) = name
            .strip_prefix(field.name)
            .and_then(|r| r.strip_prefix('_'))
            .and_then(|r| r.parse::<usize>().ok())
        {
            if i < field.count {
                return Some(base + i);
            }
        }
        base += field.count;
    }
    None
}

/// An array field: its path names an array of the struct (per unit, per
/// battery, per gear), even when it would hold one element.
fn is_array<S>(f: &Field<S>) -> bool {
    f.path.starts_with("units.")
        || f.path.starts_with("batteries.")
        || f.path.ends_with("gear_ratios")
}

fn integer(v: f64, min: f64, max: f64) -> Result<f64, SetError> {
    if !v.is_finite() || libm::trunc(v) != v {
        Err(SetError::NotInteger)
    } else if v < min || v > max {
        Err(SetError::OutOfRange)
    } else {
        Ok(v)
    }
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// The number of an enum variant in `all` (declaration order).
fn enum_index<T: PartialEq>(all: &[T], v: &T) -> f64 {
    all.iter().position(|x| x == v).unwrap_or(0) as f64
}

fn enum_from<T: Copy>(all: &[T], v: f64) -> Result<T, SetError> {
    let i = integer(v, 0.0, (all.len() - 1) as f64)?;
    all.get(i as usize).copied().ok_or(SetError::OutOfRange)
}

/// Every topology, in declaration order (their numbers).
pub const TOPOLOGIES: [Topology; 4] = [
    Topology::Synchronous,
    Topology::SharedBattery,
    Topology::OneEngineRemoved,
    Topology::Individual,
];
/// Every start/stop variant, in declaration order (their numbers).
pub const START_STOPS: [StartStop; 3] = [StartStop::Off, StartStop::Halt, StartStop::Always];

/// A table entry: `field!(kind, name, path, unit, description, count, |s, i| place)`.
/// `real` fields are `f32`, `bool` flags, `int(T, min, max)` integers of type `T`.
macro_rules! field {
    (real, $name:expr, $path:expr, $unit:literal, $desc:literal, $count:expr, |$s:ident, $i:tt| $place:expr) => {
        Field {
            name: $name,
            path: $path,
            unit: $unit,
            description: $desc,
            kind: Kind::Real,
            count: $count,
            get: |$s, $i| f64::from($place),
            set: |$s, $i, v| {
                $place = v as f32;
                Ok(())
            },
        }
    };
    (bool, $name:expr, $path:expr, $desc:literal, $count:expr, |$s:ident, $i:tt| $place:expr) => {
        Field {
            name: $name,
            path: $path,
            unit: "",
            description: $desc,
            kind: Kind::Boolean,
            count: $count,
            get: |$s, $i| flag($place),
            set: |$s, $i, v| {
                $place = v != 0.0;
                Ok(())
            },
        }
    };
    (int($t:ty, $min:expr, $max:expr), $name:expr, $path:expr, $desc:literal, $count:expr, |$s:ident, $i:tt| $place:expr) => {
        Field {
            name: $name,
            path: $path,
            unit: "",
            description: $desc,
            kind: Kind::Integer,
            count: $count,
            get: |$s, $i| $place as f64,
            set: |$s, $i, v| {
                $place = integer(v, $min as f64, $max as f64)? as $t;
                Ok(())
            },
        }
    };
}

mod params;
mod signals;

pub use params::PARAMS;
pub use signals::{INPUTS, OUTPUTS};

/// True when the output `field` is a command to the plant (what
/// `pma-host-sim`'s mapping turns into the plant command): the per-unit
/// demands, engine on/off, clutch and gear requests, and the friction brake.
pub fn is_command(field: &Field<Outputs>) -> bool {
    field.path.starts_with("units.") || field.path == "friction_brake_power_w"
}

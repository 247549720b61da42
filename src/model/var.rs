//! The one table of variables of a model: everything the FMI layer dispatches on and everything
//! `modelDescription.xml` declares comes from a `&'static [Var<M>]`.

/// FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    /// An enumeration declared in TypeDefinitions; read and written as Integer.
    Enumeration(&'static EnumType),
}

impl VarType {
    /// "Real", "Integer", "Boolean" or "Name (item=value, …)" for an enumeration.
    pub fn describe(self) -> String {
        match self {
            VarType::Real => "Real".into(),
            VarType::Integer => "Integer".into(),
            VarType::Boolean => "Boolean".into(),
            VarType::Enumeration(e) => {
                let items: Vec<String> =
                    e.items.iter().map(|i| format!("{}={}", i.0, i.1)).collect();
                format!("{} ({})", e.name, items.join(", "))
            }
        }
    }

    /// Which fmi2Get/Set family serves the variable.
    pub fn access_type(self) -> AccessType {
        match self {
            VarType::Real => AccessType::Real,
            VarType::Integer | VarType::Enumeration(_) => AccessType::Integer,
            VarType::Boolean => AccessType::Boolean,
        }
    }
}

/// The fmi2Get/Set function families.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccessType {
    Real,
    Integer,
    Boolean,
    String,
}

impl AccessType {
    pub fn name(self) -> &'static str {
        match self {
            AccessType::Real => "Real",
            AccessType::Integer => "Integer",
            AccessType::Boolean => "Boolean",
            AccessType::String => "String",
        }
    }
}

/// An enumeration type: name and items (name, value, description).
#[derive(Debug, PartialEq, Eq)]
pub struct EnumType {
    pub name: &'static str,
    pub description: &'static str,
    pub items: &'static [(&'static str, i32, &'static str)],
}

impl EnumType {
    pub fn item_name(&self, value: i32) -> Option<&'static str> {
        self.items.iter().find(|i| i.1 == value).map(|i| i.0)
    }
    pub fn value_of(&self, name: &str) -> Option<i32> {
        self.items.iter().find(|i| i.0 == name).map(|i| i.1)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Parameter that may only change before initialization ends.
    Fixed,
    /// Parameter that may change between steps.
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// One variable. All values travel as f64 inside the table (Integer, Boolean and Enumeration are
/// exact in f64); the FMI layer converts at the boundary. The start value is not stored: it is
/// `get` applied to the model's `Default`, so the core's defaults are the single source.
pub struct Var<M> {
    pub name: &'static str,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// SI unit, declared in UnitDefinitions (None for dimensionless flags and enumerations).
    pub unit: Option<&'static str>,
    /// Display unit (rpm, deg) of the unit.
    pub display_unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
    /// Read the current value.
    pub get: fn(&M) -> f64,
    /// Write a value (parameters and inputs); None for outputs.
    pub set: Option<fn(&mut M, f64)>,
    /// Where the value lives when it is a plain `f64` field of the model, for the per-sample
    /// fmi2GetReal/fmi2SetReal (a load or a store instead of a call through `get`/`set`); None
    /// otherwise. Made only by [`f64_field!`](crate::f64_field) from the same field path as
    /// `get`, and `set` of an input with a field is the plain store to it.
    pub field: Option<Field>,
}

/// The place of an `f64` inside a model: its byte offset from the start of the model value.
///
/// Made only by [`f64_field!`](crate::f64_field), which takes the offset with `offset_of!` of a
/// field path that the compiler checks is an `f64` (or an element of a `[f64; N]`, index < N,
/// checked at compile time), so that the FMI layer may read and write an `f64` there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field(u32);

impl Field {
    /// Not for direct use: [`f64_field!`](crate::f64_field) checks what this trusts.
    #[doc(hidden)]
    pub const fn checked_offset(offset: usize) -> Self {
        assert!(offset % core::mem::align_of::<f64>() == 0 && offset <= u32::MAX as usize);
        Self(offset as u32)
    }

    /// The same place seen from a value that holds the value this offset is taken in at
    /// `outer` bytes (a field of a field).
    #[doc(hidden)]
    pub const fn within(self, outer: usize) -> Self {
        Self::checked_offset(outer + self.0 as usize)
    }

    /// Byte offset from the start of the model.
    pub const fn offset(self) -> usize {
        self.0 as usize
    }
}

/// The compile-time check of [`f64_field!`](crate::f64_field) for a scalar: the path is an `f64`.
#[doc(hidden)]
pub const fn f64_scalar<T>(_: fn(&T) -> &f64) -> usize {
    0
}

/// The compile-time check of [`f64_field!`](crate::f64_field) for an array element: the path is
/// a `[f64; N]` (not a slice or a `Vec`, whose elements are elsewhere) and `i < N`; returns the
/// element's offset in the array.
#[doc(hidden)]
pub const fn f64_element<T, const N: usize>(_: fn(&T) -> &[f64; N], i: usize) -> usize {
    assert!(i < N, "index past the array");
    i * core::mem::size_of::<f64>()
}

/// The [`Field`] of an `f64` reached from a `T` by a path of fields, optionally ending in an
/// index into a `[f64; N]`: `f64_field!(T, a.b)` or `f64_field!(T, a.c[2])`.
#[macro_export]
macro_rules! f64_field {
    ($t:ty, $($f:ident).+ [$i:literal]) => {
        $crate::model::var::Field::checked_offset(
            ::core::mem::offset_of!($t, $($f).+)
                + $crate::model::var::f64_element(|x: &$t| &x.$($f).+, $i),
        )
    };
    ($t:ty, $($f:ident).+) => {
        $crate::model::var::Field::checked_offset(
            ::core::mem::offset_of!($t, $($f).+) + $crate::model::var::f64_scalar(|x: &$t| &x.$($f).+),
        )
    };
}

impl<M> Var<M> {
    /// Is `v` an acceptable value by type and declared range? Returns the violated limit.
    pub fn check_value(&self, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("{} = {v}: not a finite number", self.name));
        }
        match self.ty {
            VarType::Enumeration(e) => {
                if e.item_name(v as i32).is_none() || v.fract() != 0.0 {
                    let items: Vec<String> =
                        e.items.iter().map(|i| format!("{}={}", i.0, i.1)).collect();
                    return Err(format!(
                        "{} = {v}: not an item of {} ({})",
                        self.name,
                        e.name,
                        items.join(", ")
                    ));
                }
            }
            _ => {
                if let Some(lo) = self.min {
                    if v < lo {
                        return Err(format!("{} = {v} is below its minimum {lo}", self.name));
                    }
                }
                if let Some(hi) = self.max {
                    if v > hi {
                        return Err(format!("{} = {v} is above its maximum {hi}", self.name));
                    }
                }
            }
        }
        Ok(())
    }
}

/// One row of a variable table: `var!(Model, Causality, vr, name, type, variability, unit,
/// display unit, min, max, description, |m| get [, |m, v| set] [; field])`. The models' own row
/// macros are thin wrappers that say where in the model a causality's values live.
#[macro_export]
macro_rules! var {
    ($model:ty, $caus:ident, $vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr,
     $min:expr, $max:expr, $desc:expr, |$m:ident| $get:expr $(, |$n:ident, $v:ident| $set:expr)?) => {
        $crate::var!($model, $caus, $vr, $name, $ty, $var, $unit, $disp, $min, $max, $desc,
            |$m| $get $(, |$n, $v| $set)?; None)
    };
    ($model:ty, $caus:ident, $vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr,
     $min:expr, $max:expr, $desc:expr, |$m:ident| $get:expr $(, |$n:ident, $v:ident| $set:expr)?;
     $field:expr) => {
        $crate::model::var::Var {
            name: $name,
            vr: $vr,
            ty: $ty,
            causality: $crate::model::var::Causality::$caus,
            variability: $crate::model::var::Variability::$var,
            unit: $unit,
            display_unit: $disp,
            min: $min,
            max: $max,
            description: $desc,
            get: |$m: &$model| $get,
            set: $crate::var!(@set $model $(, |$n, $v| $set)?),
            field: $field,
        }
    };
    (@set $model:ty) => { None };
    (@set $model:ty, |$n:ident, $v:ident| $set:expr) => { Some(|$n: &mut $model, $v: f64| $set) };
}

/// A unit with its SI base-unit exponents and optional display unit (name, factor).
pub struct UnitDef {
    pub name: &'static str,
    /// (base unit, exponent) pairs: kg, m, s, A, K, mol, cd, rad.
    pub base: &'static [(&'static str, i32)],
    pub display: Option<(&'static str, f64)>,
}

/// Every unit the models use.
pub const UNITS: &[UnitDef] = &[
    UnitDef {
        name: "A",
        base: &[("A", 1)],
        display: None,
    },
    UnitDef {
        name: "V",
        base: &[("kg", 1), ("m", 2), ("s", -3), ("A", -1)],
        display: None,
    },
    UnitDef {
        name: "Ohm",
        base: &[("kg", 1), ("m", 2), ("s", -3), ("A", -2)],
        display: None,
    },
    UnitDef {
        name: "H",
        base: &[("kg", 1), ("m", 2), ("s", -2), ("A", -2)],
        display: Some(("mH", 1e3)),
    },
    UnitDef {
        name: "Wb",
        base: &[("kg", 1), ("m", 2), ("s", -2), ("A", -1)],
        display: None,
    },
    UnitDef {
        name: "rad",
        base: &[("rad", 1)],
        display: Some(("deg", 57.295_779_513_082_32)),
    },
    UnitDef {
        name: "rad/s",
        base: &[("s", -1), ("rad", 1)],
        display: Some(("rpm", 9.549_296_585_513_72)),
    },
    UnitDef {
        name: "s",
        base: &[("s", 1)],
        display: Some(("us", 1e6)),
    },
    UnitDef {
        name: "N.m",
        base: &[("kg", 1), ("m", 2), ("s", -2)],
        display: None,
    },
    UnitDef {
        name: "kg.m2",
        base: &[("kg", 1), ("m", 2)],
        display: None,
    },
    UnitDef {
        name: "N.m.s/rad",
        base: &[("kg", 1), ("m", 2), ("s", -1), ("rad", -1)],
        display: None,
    },
    UnitDef {
        name: "V/A",
        base: &[("kg", 1), ("m", 2), ("s", -3), ("A", -2)],
        display: None,
    },
    UnitDef {
        name: "V/(A.s)",
        base: &[("kg", 1), ("m", 2), ("s", -4), ("A", -2)],
        display: None,
    },
    UnitDef {
        name: "A.s/rad",
        base: &[("s", 1), ("A", 1), ("rad", -1)],
        display: None,
    },
    UnitDef {
        name: "A/rad",
        base: &[("A", 1), ("rad", -1)],
        display: None,
    },
    UnitDef {
        name: "A.s2/rad",
        base: &[("s", 2), ("A", 1), ("rad", -1)],
        display: None,
    },
    UnitDef {
        name: "rad/s2",
        base: &[("s", -2), ("rad", 1)],
        display: None,
    },
    UnitDef {
        name: "Hz",
        base: &[("s", -1)],
        display: Some(("kHz", 1e-3)),
    },
    UnitDef {
        name: "1",
        base: &[],
        display: None,
    },
];

/// FNV-1a, 64 bit.
fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// The GUID of a model: two independent FNV-1a hashes of every field of every variable
/// (start values included, and the enumeration items and the model identifier), formatted as a UUID. Any change of the
/// table changes the GUID.
pub fn guid_of<M: Default>(model_identifier: &str, vars: &[Var<M>]) -> String {
    let defaults = M::default();
    let mut a: u64 = 0xcbf2_9ce4_8422_2325;
    let mut b: u64 = 0x6c62_272e_07bb_0142;
    let mut feed = |bytes: &[u8]| {
        fnv1a(&mut a, bytes);
        fnv1a(&mut b, bytes);
        fnv1a(&mut b, &[0x5a]);
    };
    feed(model_identifier.as_bytes());
    for v in vars {
        feed(v.name.as_bytes());
        feed(&v.vr.to_le_bytes());
        feed(v.ty.describe().as_bytes());
        feed(v.causality.name().as_bytes());
        feed(v.variability.name().as_bytes());
        feed(v.unit.unwrap_or("").as_bytes());
        feed(v.display_unit.unwrap_or("").as_bytes());
        feed(&(v.get)(&defaults).to_bits().to_le_bytes());
        feed(&v.min.map_or(0, f64::to_bits).to_le_bytes());
        feed(&v.max.map_or(0, f64::to_bits).to_le_bytes());
        feed(v.description.as_bytes());
    }
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        (a >> 32) as u32,
        (a >> 16) as u16,
        a as u16,
        (b >> 48) as u16,
        b & 0xffff_ffff_ffff
    )
}

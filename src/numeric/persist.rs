//! How a state type writes itself into a saved state and reads itself back: the writer and
//! reader of little-endian integers and finite floats (the model's byte format implements them,
//! [`crate::model::state_io`]) and [`Persist`], which each state type implements beside its
//! definition. A composite state (the drive's, [`crate::numeric::control::drive::state_io`])
//! only sequences its parts.
//!
//! A saved state holds every part's integers first and then every part's floats, so a part has
//! an integer half and a float half; both keep their fields in a fixed order.

use crate::numeric::code::Code;

/// Where a state is written: little-endian integers and floats, appended.
pub trait StateWriter {
    fn u32(&mut self, x: u32);
    fn u64(&mut self, x: u64);
    fn f64(&mut self, x: f64);
}

/// Where a state is read from; every read checks the length, every float is finite.
pub trait StateReader {
    fn u32(&mut self) -> Result<u32, String>;
    fn u64(&mut self) -> Result<u64, String>;
    fn f64(&mut self) -> Result<f64, String>;
}

/// A state type's place in a saved state.
pub trait Persist: Copy {
    /// Write the integers (counters, codes, flags) in their fixed order; none by default.
    fn put_ints(&self, _w: &mut dyn StateWriter) {}

    /// Read what [`Persist::put_ints`] wrote into `self`; every code is checked.
    fn get_ints(&mut self, _r: &mut dyn StateReader) -> Result<(), String> {
        Ok(())
    }

    /// Visit every f64 field in a fixed order (writing and reading go through this one list).
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64));
}

impl dyn StateWriter + '_ {
    /// Write the integer half of `x`.
    pub fn put_ints<T: Persist>(&mut self, x: &T) {
        x.put_ints(self)
    }

    /// Write the float half of `x`.
    pub fn put_f64s<T: Persist>(&mut self, x: &T) {
        let mut x = *x;
        x.visit_f64(&mut |v| self.f64(*v));
    }

    /// A flag as 0 or 1.
    pub fn put_bool(&mut self, x: bool) {
        self.u32(x as u32)
    }
}

impl dyn StateReader + '_ {
    /// Read the integer half of `x`.
    pub fn get_ints<T: Persist>(&mut self, x: &mut T) -> Result<(), String> {
        x.get_ints(self)
    }

    /// Read the float half of `x` (the first error is returned).
    pub fn get_f64s<T: Persist>(&mut self, x: &mut T) -> Result<(), String> {
        let mut err = None;
        x.visit_f64(&mut |v| match self.f64() {
            Ok(y) => *v = y,
            Err(e) => {
                err.get_or_insert(e);
            }
        });
        err.map_or(Ok(()), Err)
    }

    /// A flag written by [`put_bool`](StateWriter::put_bool); `what` names it in the error.
    pub fn get_bool(&mut self, what: &str) -> Result<bool, String> {
        match self.u32()? {
            0 => Ok(false),
            1 => Ok(true),
            x => Err(format!("serialized state: {what} = {x} is not a Boolean")),
        }
    }

    /// An enumeration written as its code (u32); `what` names it in the error.
    pub fn get_code<T: Code>(&mut self, what: &str) -> Result<T, String> {
        let x = self.u32()?;
        T::from_code(x).ok_or_else(|| format!("serialized state: {what} = {x} is unknown"))
    }
}

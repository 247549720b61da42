//! Pointer and array arguments from the importer: NULL accepted only with a count of 0, C
//! strings read lossily.

use super::*;

/// The refusal of a NULL array with a count above 0 (out of line).
#[cold]
#[inline(never)]
pub(super) fn null_array<T>(what: &str, n: usize) -> Result<T, Fail> {
    err(format!("{what} is NULL but nvr = {n}"))
}

/// The two arrays of an fmi2GetXXX call, `n` elements each: NULL is fine only for a count of
/// 0. (One length for both, so that a loop over the pair needs no bound of its own.)
#[inline(always)]
pub(super) fn arrays_mut<'a, A, B>(
    a: *const A,
    b: *mut B,
    n: usize,
) -> Result<(&'a [A], &'a mut [B]), Fail> {
    if n == 0 {
        return Ok((&[], &mut []));
    }
    if a.is_null() | b.is_null() {
        return null_arrays(a.is_null(), n);
    }
    // SAFETY: non-NULL, and the FMI contract says each points to n elements.
    Ok(unsafe {
        (
            core::slice::from_raw_parts(a, n),
            core::slice::from_raw_parts_mut(b, n),
        )
    })
}

/// The two arrays of an fmi2SetXXX call, as [`arrays_mut`].
#[inline(always)]
pub(super) fn arrays<'a, A, B>(
    a: *const A,
    b: *const B,
    n: usize,
) -> Result<(&'a [A], &'a [B]), Fail> {
    if n == 0 {
        return Ok((&[], &[]));
    }
    if a.is_null() | b.is_null() {
        return null_arrays(a.is_null(), n);
    }
    // SAFETY: non-NULL, and the FMI contract says each points to n elements.
    Ok(unsafe {
        (
            core::slice::from_raw_parts(a, n),
            core::slice::from_raw_parts(b, n),
        )
    })
}

/// The refusal of a NULL array with a count above 0, naming which (out of line).
#[cold]
#[inline(never)]
pub(super) fn null_arrays<T>(vr_null: bool, n: usize) -> Result<T, Fail> {
    null_array(if vr_null { "vr" } else { "value" }, n)
}

/// Check a (pointer, count) pair: NULL is fine only for a count of 0.
#[inline]
pub(super) fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], Fail> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        null_array(what, n)
    } else {
        // SAFETY: non-NULL, and the FMI contract says it points to n elements.
        Ok(unsafe { core::slice::from_raw_parts(p, n) })
    }
}

#[inline]
pub(super) fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Fail> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        null_array(what, n)
    } else {
        // SAFETY: non-NULL, and the FMI contract says it points to n writable elements.
        Ok(unsafe { core::slice::from_raw_parts_mut(p, n) })
    }
}

/// A C string argument as UTF-8 (lossy), None for NULL.
pub(super) fn opt_str(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL C strings from the importer are NUL-terminated per the FMI contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}
